cmake_minimum_required(VERSION 3.25)
project(imavm
  VERSION 0.1.0
  DESCRIPTION "Unified-modulation-matrix shared control for teleoperated multi-robot formations"
  LANGUAGES C CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(IMAVM_BUILD_TESTS "Build the GoogleTest suite and register it with ctest" ON)
option(IMAVM_BUILD_SIM "Build the ODE multi-Mecanum simulator (ODE, FCL, urdfdom, yaml-cpp)" ON)
option(IMAVM_BUILD_APPS "Build the executables (imavm_sim; DDS master/slave when available)" ON)
option(IMAVM_BUILD_BENCHMARKS "Build the Google Benchmark programs" OFF)
option(IMAVM_WERROR "Treat warnings as errors (CI turns this on)" OFF)
option(IMAVM_BUILD_FUZZERS "Build the libFuzzer harnesses (clang only; the fuzz preset, scripts/fuzz.sh)" OFF)

list(APPEND CMAKE_MODULE_PATH "${CMAKE_CURRENT_SOURCE_DIR}/cmake")
include(GNUInstallDirs)
include(ImavmWarnings)

# ---------------------------------------------------------------- core: Eigen only
find_package(Eigen3 3.4 REQUIRED NO_MODULE)

add_library(imavm_core
  src/error.cpp
  src/version.cpp
  src/instantiations.cpp)
add_library(imavm::core ALIAS imavm_core)
set_target_properties(imavm_core PROPERTIES
  OUTPUT_NAME imavm
  EXPORT_NAME core
  VERSION ${PROJECT_VERSION}
  SOVERSION ${PROJECT_VERSION_MAJOR}
  POSITION_INDEPENDENT_CODE ON)
file(GLOB_RECURSE imavm_headers CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/include/imavm/*.hpp")
configure_file(cmake/version.hpp.in "${CMAKE_CURRENT_BINARY_DIR}/include/imavm/version.hpp" @ONLY)
target_sources(imavm_core PUBLIC
  FILE_SET HEADERS
  BASE_DIRS "${CMAKE_CURRENT_SOURCE_DIR}/include" "${CMAKE_CURRENT_BINARY_DIR}/include"
  FILES ${imavm_headers} "${CMAKE_CURRENT_BINARY_DIR}/include/imavm/version.hpp")
target_compile_features(imavm_core PUBLIC cxx_std_17)
target_link_libraries(imavm_core PUBLIC Eigen3::Eigen PRIVATE $<BUILD_INTERFACE:imavm_warnings>)

# ---------------------------------------------------------------- optional parts
if(IMAVM_BUILD_SIM)
  add_subdirectory(sim)
endif()
if(IMAVM_BUILD_APPS)
  add_subdirectory(apps)
endif()
if(IMAVM_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(IMAVM_BUILD_BENCHMARKS)
  add_subdirectory(bench)
endif()
if(IMAVM_BUILD_FUZZERS)
  add_subdirectory(tests/fuzz)
endif()

# ---------------------------------------------------------------- install and export
include(CMakePackageConfigHelpers)
install(TARGETS imavm_core EXPORT imavmTargets
  FILE_SET HEADERS DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
install(EXPORT imavmTargets
  NAMESPACE imavm::
  DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/imavm)
configure_package_config_file(cmake/imavmConfig.cmake.in
  "${CMAKE_CURRENT_BINARY_DIR}/imavmConfig.cmake"
  INSTALL_DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/imavm)
write_basic_package_version_file("${CMAKE_CURRENT_BINARY_DIR}/imavmConfigVersion.cmake"
  COMPATIBILITY SameMinorVersion)
install(FILES
  "${CMAKE_CURRENT_BINARY_DIR}/imavmConfig.cmake"
  "${CMAKE_CURRENT_BINARY_DIR}/imavmConfigVersion.cmake"
  DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/imavm)
configure_file(cmake/imavm.pc.in "${CMAKE_CURRENT_BINARY_DIR}/imavm.pc" @ONLY)
install(FILES "${CMAKE_CURRENT_BINARY_DIR}/imavm.pc" DESTINATION ${CMAKE_INSTALL_LIBDIR}/pkgconfig)
install(DIRECTORY config/ DESTINATION ${CMAKE_INSTALL_DATADIR}/imavm/config)
install(DIRECTORY urdf/ DESTINATION ${CMAKE_INSTALL_DATADIR}/imavm/urdf)
install(PROGRAMS scripts/campaign_report.py scripts/campaign_parallel.sh scripts/campaign_slurm.sh scripts/plot_run.py
        DESTINATION ${CMAKE_INSTALL_DATADIR}/imavm/scripts)
