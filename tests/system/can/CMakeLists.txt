# hw/can against the kernel's SocketCAN (vcan0, created by vm-run.sh) and teleop-candrive processes.
teleop_vm_gtest(can LINK teleop::hw TIMEOUT 240)
if(TARGET teleop-candrive)
  add_dependencies(test-system-can teleop-candrive)
endif()
# examples/scara_can.yaml end to end through `teleop run` (teleop-slave on vcan0 + teleop-candrive).
if(TARGET teleop AND TARGET teleop-candrive)
  teleop_vm_test(NAME system-can-scara COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/scara_can.sh
                 ${CMAKE_BINARY_DIR}/bin ${PROJECT_SOURCE_DIR} TIMEOUT 240)
endif()
