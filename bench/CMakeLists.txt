# bench/bench_<name>.cpp -> build/bin/bench-<name>. Each prints a table and, with --json, one JSON line
# {"bench", "project", "baseline", "ratio"} with the baseline measured in the same run.
file(GLOB _benches CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/bench_*.cpp)
foreach(_src ${_benches})
  get_filename_component(_n ${_src} NAME_WE)
  string(REPLACE "bench_" "bench-" _exe ${_n})
  add_executable(${_exe} ${_src})
  target_link_libraries(${_exe} PRIVATE teleop::emulator teleop::runner CLI11::CLI11 teleop_warnings)
endforeach()
