# Real-kernel tests (label `system`): each test boots one VM through vm-run.sh (a stock Debian kernel
# under QEMU with vcan and comedi_test loaded) and runs one whole command in it — a whole GoogleTest
# binary or a script — so that boots stay few (one boot costs ~7 s idle, ~20 s on a loaded host).
# vm-run.sh exits 77 where QEMU cannot run at all, which ctest reports as skipped (not under CI=true).
set(TELEOP_VM_RUN ${CMAKE_CURRENT_SOURCE_DIR}/vm-run.sh)
set(TELEOP_VM_DIR ${CMAKE_BINARY_DIR}/vm)

# teleop_vm_test(NAME <name> COMMAND <cmd...> [TIMEOUT <s>])
# Registers ctest test <name> running <cmd...> inside the VM (cwd: the build dir). TIMEOUT (default
# 120 s) bounds the whole VM run; ctest's own timeout is 30 s longer so that vm-run's message wins.
# The console log of the run is kept at <build>/vm/<name>.console.log.
function(teleop_vm_test)
  cmake_parse_arguments(V "" "NAME;TIMEOUT" "COMMAND" ${ARGN})
  if(NOT V_NAME OR NOT V_COMMAND)
    message(FATAL_ERROR "teleop_vm_test: NAME and COMMAND are required")
  endif()
  if(NOT V_TIMEOUT)
    set(V_TIMEOUT 120)
  endif()
  math(EXPR _ctest_timeout "${V_TIMEOUT} + 30")
  add_test(NAME ${V_NAME}
           COMMAND ${TELEOP_VM_RUN} --timeout ${V_TIMEOUT} --cache-dir ${TELEOP_VM_DIR}
                   --log ${TELEOP_VM_DIR}/${V_NAME}.console.log -- ${V_COMMAND}
           WORKING_DIRECTORY ${CMAKE_BINARY_DIR})
  # One VM at a time: each wants both cores, two at once only slows both (and their timing checks).
  set_tests_properties(${V_NAME} PROPERTIES LABELS system SKIP_RETURN_CODE 77 TIMEOUT ${_ctest_timeout}
                                            RESOURCE_LOCK teleop_vm PROCESSORS 2)
endfunction()

# teleop_vm_gtest(<module> LINK <libs...> [TIMEOUT <s>] [RUNNER <script> [<args>...]])
# Builds tests/system/<module>/*_test.cpp into one GoogleTest binary test-system-<module> and runs the
# whole binary in one boot as ctest test system-<module>. With RUNNER, the boot runs
# `bash <script> <binary> <args>...` instead (more checks in the same boot).
function(teleop_vm_gtest module)
  cmake_parse_arguments(V "" "TIMEOUT" "LINK;RUNNER" ${ARGN})
  file(GLOB _srcs CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_test.cpp)
  add_executable(test-system-${module} ${_srcs})
  target_link_libraries(test-system-${module} PRIVATE ${V_LINK} GTest::gtest GTest::gmock GTest::gtest_main teleop_warnings)
  target_compile_definitions(test-system-${module} PRIVATE TELEOP_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
                                                           TELEOP_BIN_DIR="${CMAKE_BINARY_DIR}/bin")
  set(_timeout)
  if(V_TIMEOUT)
    set(_timeout TIMEOUT ${V_TIMEOUT})
  endif()
  if(V_RUNNER)
    list(POP_FRONT V_RUNNER _script)
    teleop_vm_test(NAME system-${module} COMMAND bash ${_script} $<TARGET_FILE:test-system-${module}> ${V_RUNNER} ${_timeout})
  else()
    teleop_vm_test(NAME system-${module} COMMAND $<TARGET_FILE:test-system-${module}> --gtest_brief=1 ${_timeout})
  endif()
endfunction()

# The VM itself: boots, modules loaded, vcan0 up, /dev/comedi0 present, can-utils round trip.
teleop_vm_test(NAME system-vm-smoke COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/vm_smoke.sh TIMEOUT 90)

# One folder per module (tests/system/<module>/CMakeLists.txt, usually one teleop_vm_gtest call).
file(GLOB _sys_dirs LIST_DIRECTORIES true ${CMAKE_CURRENT_SOURCE_DIR}/*)
foreach(_dir ${_sys_dirs})
  if(IS_DIRECTORY ${_dir} AND EXISTS ${_dir}/CMakeLists.txt)
    add_subdirectory(${_dir})
  endif()
endforeach()
