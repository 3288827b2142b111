# hw/can against the kernel's SocketCAN (vcan0, created by vm-run.sh) and teleop-candrive processes.
teleop_vm_gtest(can LINK teleop::hw TIMEOUT 240)
if(TARGET teleop-candrive)
  add_dependencies(test-system-can teleop-candrive)
endif()
