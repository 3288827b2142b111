# hw/daq against the real Comedi driver: comedi_test (loaded by vm-run.sh as /dev/comedi0). With the
# tools built, the same boot also runs examples/scara_daq.yaml (daq_suite.sh).
if(TELEOP_BUILD_TOOLS)
  teleop_vm_gtest(daq LINK teleop::hw teleop::setup TIMEOUT 240
                  RUNNER ${CMAKE_CURRENT_SOURCE_DIR}/daq_suite.sh $<TARGET_FILE:teleop>)
  # The run needs the node executables next to teleop.
  add_dependencies(test-system-daq teleop teleop-master teleop-slave)
else()
  teleop_vm_gtest(daq LINK teleop::hw teleop::setup TIMEOUT 150)
endif()
