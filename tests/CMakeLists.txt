include(GoogleTest)
# One GoogleTest executable per module: tests/unit/<module>/**/*_test.cpp -> test-<module> (a
# submodule's tests, tests/unit/hw/daq/, go into its module's executable).
# Unity builds (scripts/test.sh) batch the test files of one executable: a file's helpers must not
# reuse another file's names (a file that would, wraps its body in a namespace of its own).
file(GLOB _unit_dirs LIST_DIRECTORIES true ${CMAKE_CURRENT_SOURCE_DIR}/unit/*)
foreach(_dir ${_unit_dirs})
  if(IS_DIRECTORY ${_dir})
    get_filename_component(_mod ${_dir} NAME)
    file(GLOB_RECURSE _srcs CONFIGURE_DEPENDS ${_dir}/*_test.cpp)
    if(_srcs)
      add_executable(test-${_mod} ${_srcs})
      target_link_libraries(test-${_mod} PRIVATE teleop::${_mod} GTest::gtest GTest::gmock GTest::gtest_main teleop_warnings)
      target_compile_definitions(test-${_mod} PRIVATE TELEOP_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
      target_include_directories(test-${_mod} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/unit)
      gtest_discover_tests(test-${_mod} DISCOVERY_MODE PRE_TEST PROPERTIES LABELS unit TIMEOUT 120)
    endif()
  endif()
endforeach()
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/integration/CMakeLists.txt AND TELEOP_BUILD_TOOLS)
  add_subdirectory(integration)
endif()
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/system/CMakeLists.txt AND TELEOP_BUILD_VM_TESTS)
  add_subdirectory(system)
endif()

# The plotting back end of `teleop report` (matplotlib), tested on synthetic run and sweep dirs.
find_package(Python3 COMPONENTS Interpreter)
add_test(NAME report-selftest COMMAND /usr/bin/python3 ${PROJECT_SOURCE_DIR}/tools/test_teleop_report.py)
set_tests_properties(report-selftest PROPERTIES LABELS "unit;python" TIMEOUT 180)

# Module layering (docs/architecture.md): an include that points the wrong way fails this test.
add_test(NAME layering COMMAND /usr/bin/python3 ${PROJECT_SOURCE_DIR}/tests/check_layering.py ${PROJECT_SOURCE_DIR})
set_tests_properties(layering PROPERTIES LABELS "unit;python" TIMEOUT 60)
# The repository never refers to files outside it.
add_test(NAME self-contained COMMAND /bin/bash ${PROJECT_SOURCE_DIR}/tests/check_self_contained.sh ${PROJECT_SOURCE_DIR})
set_tests_properties(self-contained PROPERTIES LABELS unit TIMEOUT 60)

# The cluster and container paths (label `cluster`; root; docs/cluster.md, docs/multi-host.md,
# deploy/container/). Exit 77 = skipped for a stated reason; under CI=true a missing tool fails.
if(TELEOP_BUILD_TOOLS)
  add_test(NAME cluster-slurm COMMAND /bin/bash ${PROJECT_SOURCE_DIR}/tests/cluster/slurm_test.sh
                                      ${PROJECT_SOURCE_DIR} ${CMAKE_BINARY_DIR}/bin)
  set_tests_properties(cluster-slurm PROPERTIES LABELS cluster SKIP_RETURN_CODE 77 TIMEOUT 300 RUN_SERIAL TRUE)
  add_test(NAME cluster-container COMMAND /bin/bash ${PROJECT_SOURCE_DIR}/tests/cluster/container_test.sh
                                          ${PROJECT_SOURCE_DIR} ${CMAKE_BINARY_DIR}/bin)
  set_tests_properties(cluster-container PROPERTIES LABELS cluster SKIP_RETURN_CODE 77 TIMEOUT 600 RUN_SERIAL TRUE)
  add_test(NAME cluster-multihost COMMAND /bin/bash ${PROJECT_SOURCE_DIR}/tests/cluster/multihost_doc_test.sh
                                          ${PROJECT_SOURCE_DIR} ${CMAKE_BINARY_DIR}/bin)
  set_tests_properties(cluster-multihost PROPERTIES LABELS cluster SKIP_RETURN_CODE 77 TIMEOUT 300 RUN_SERIAL TRUE)
endif()
