# One static library per module (folder = namespace), so a test of one module builds only what it needs.
# A module's subfolders (src/hw/daq/ = teleop::hw::daq) compile into the module's library.
function(teleop_module name)
  cmake_parse_arguments(M "" "" "DEPS" ${ARGN})
  file(GLOB_RECURSE _srcs CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/${name}/*.cpp)
  if(_srcs)
    add_library(teleop_${name} STATIC ${_srcs})
    target_include_directories(teleop_${name} PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
    target_link_libraries(teleop_${name} PUBLIC ${M_DEPS} PRIVATE teleop_warnings)
  else()
    add_library(teleop_${name} INTERFACE)
    target_include_directories(teleop_${name} INTERFACE ${CMAKE_CURRENT_SOURCE_DIR}/include)
    target_link_libraries(teleop_${name} INTERFACE ${M_DEPS})
  endif()
  add_library(teleop::${name} ALIAS teleop_${name})
endfunction()

# Unity builds (CMAKE_UNITY_BUILD, on in scripts/test.sh: about half the CPU time of a clean build)
# batch a module's sources into one translation unit: file-local names (anonymous namespaces) must
# therefore differ between the files of one module.
teleop_module(core    DEPS Eigen3::Eigen yaml-cpp spdlog::spdlog nlohmann_json::nlohmann_json Threads::Threads)
teleop_module(net     DEPS teleop::core)
teleop_module(plant   DEPS teleop::core)
# control: the H∞ synthesis (control/hinf.cpp) calls SLICOT's SB10FD (Fortran, libslicot-dev), which
# needs LAPACK, BLAS and the gfortran runtime (Debian ships libslicot.a only in the -dev package).
find_library(SLICOT_LIBRARY NAMES slicot REQUIRED)
find_package(LAPACK REQUIRED)
teleop_module(control DEPS teleop::core teleop::plant ${SLICOT_LIBRARY} ${LAPACK_LIBRARIES} gfortran)
# hw/daq talks to DAQ cards through libcomedi (libcomedi-dev).
find_package(PkgConfig REQUIRED)
pkg_check_modules(COMEDILIB REQUIRED IMPORTED_TARGET comedilib)
teleop_module(hw      DEPS teleop::core teleop::plant PkgConfig::COMEDILIB)
teleop_module(safety  DEPS teleop::core)
teleop_module(dds     DEPS teleop::core teleop_idl CycloneDDS::ddsc)
# The glue, one way: node <- setup <- {runner, emulator}; runner -> metrics (docs/architecture.md;
# tests/check_layering.py fails the build's tests on an include that points the wrong way).
# node: the control cycle of one node (Node), DDS-free.
teleop_module(node     DEPS teleop::core teleop::plant teleop::control teleop::hw teleop::safety)
# setup: the typed experiment config and the per-setup factories.
teleop_module(setup    DEPS teleop::node teleop::net teleop::dds)
# metrics: metrics.json, summaries and reports from a run directory.
teleop_module(metrics  DEPS teleop::setup)
# emulator: teleop-netem's relay and link modes.
teleop_module(emulator DEPS teleop::setup)
# runner: live, virtual-time and sweep runners, process launch, node main, the web view.
teleop_module(runner   DEPS teleop::setup teleop::metrics CLI11::CLI11)
# cpp-httplib (Debian libcpp-httplib-dev) is a compiled library there; its pkg-config file gives the
# -D flags the library was built with (the header's classes depend on them). Only the sources that
# include <httplib.h> get them (runner/view.cpp here; view_test, bench-view), so nothing else rebuilds.
find_package(PkgConfig REQUIRED)
pkg_check_modules(HTTPLIB REQUIRED IMPORTED_TARGET GLOBAL cpp-httplib)
set_source_files_properties(${CMAKE_CURRENT_SOURCE_DIR}/src/runner/view.cpp PROPERTIES COMPILE_OPTIONS "${HTTPLIB_CFLAGS}")
target_link_libraries(teleop_runner PRIVATE ${HTTPLIB_LINK_LIBRARIES})
