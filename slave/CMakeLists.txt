if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/main.cpp)
  add_executable(teleop-slave main.cpp)
  target_link_libraries(teleop-slave PRIVATE teleop::runner CLI11::CLI11 teleop_warnings)
endif()
