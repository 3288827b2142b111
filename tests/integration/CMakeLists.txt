# Multi-process tests: the real executables over DDS on localhost (and network namespaces).
file(GLOB _srcs CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_test.cpp)
add_executable(test-integration ${_srcs})
# Unity builds batch these files too: see tests/CMakeLists.txt for file-local names.
target_link_libraries(test-integration PRIVATE teleop::runner teleop::emulator GTest::gtest GTest::gmock GTest::gtest_main teleop_warnings)
target_compile_definitions(test-integration PRIVATE TELEOP_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
                                                    TELEOP_BIN_DIR="${CMAKE_BINARY_DIR}/bin")
# view_test.cpp talks to the web view with cpp-httplib's client (flags: common/CMakeLists.txt).
set_source_files_properties(${CMAKE_CURRENT_SOURCE_DIR}/view_test.cpp PROPERTIES COMPILE_OPTIONS "${HTTPLIB_CFLAGS}")
target_link_libraries(test-integration PRIVATE ${HTTPLIB_LINK_LIBRARIES})
add_dependencies(test-integration teleop teleop-master teleop-slave teleop-netem)
if(TELEOP_BUILD_BENCH)
  add_dependencies(test-integration bench-loop bench-rtt bench-netem bench-virtual bench-piezo bench-view)  # bench_test.cpp runs them
endif()
gtest_discover_tests(test-integration DISCOVERY_MODE PRE_TEST PROPERTIES LABELS integration TIMEOUT 600 RUN_SERIAL TRUE)
