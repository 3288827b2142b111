# hw/daq against the real Comedi driver: comedi_test (loaded by vm-run.sh as /dev/comedi0).
teleop_vm_gtest(daq LINK teleop::hw teleop::setup TIMEOUT 150)
