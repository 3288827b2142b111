if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/main.cpp)
  add_executable(teleop-netem main.cpp)
  target_link_libraries(teleop-netem PRIVATE teleop::emulator teleop::runner CLI11::CLI11 teleop_warnings)
endif()
