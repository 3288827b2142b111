# bench/bench_<name>.cpp -> build/bin/bench-<name>. Each prints a table and, with --json, one JSON line
# {"bench", "project", "baseline", "ratio"} with the baseline measured in the same run.
file(GLOB _benches CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/bench_*.cpp)
foreach(_src ${_benches})
  get_filename_component(_n ${_src} NAME_WE)
  string(REPLACE "bench_" "bench-" _exe ${_n})
  add_executable(${_exe} ${_src})
  if(_exe STREQUAL "bench-can")
    # only the CAN adapter (no DDS), and the simulated drive it measures against
    target_link_libraries(${_exe} PRIVATE teleop::hw CLI11::CLI11 teleop_warnings)
    if(TARGET teleop-candrive)
      add_dependencies(${_exe} teleop-candrive)
    endif()
  else()
    target_link_libraries(${_exe} PRIVATE teleop::emulator teleop::runner CLI11::CLI11 teleop_warnings)
  endif()
endforeach()
# bench-view drives the web view with cpp-httplib's client (flags: common/CMakeLists.txt).
if(TARGET bench-view)
  set_source_files_properties(${CMAKE_CURRENT_SOURCE_DIR}/bench_view.cpp PROPERTIES COMPILE_OPTIONS "${HTTPLIB_CFLAGS}")
  target_link_libraries(bench-view PRIVATE ${HTTPLIB_LINK_LIBRARIES})
  add_dependencies(bench-view teleop)  # it starts `teleop view` beside the loop
endif()
