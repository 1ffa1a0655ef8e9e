# The ODE multi-Mecanum simulator (libimavm_sim) and its scenario loader.
find_package(PkgConfig REQUIRED)
pkg_check_modules(ODE REQUIRED IMPORTED_TARGET ode)
find_package(fcl 0.7 REQUIRED)
find_package(urdfdom REQUIRED)
find_package(yaml-cpp REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
find_package(PNG REQUIRED)

# The scenario and parameter loader and the simulated operator's device: yaml-cpp and the core
# only, so that a process that runs no robot (imavm_master) links neither ODE, FCL nor urdfdom.
add_library(imavm_scenario STATIC
  scenario.cpp
  occupancy_map.cpp
  sim_params.cpp
  master_station.cpp)
add_library(imavm::scenario ALIAS imavm_scenario)
target_include_directories(imavm_scenario PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(imavm_scenario
  PUBLIC imavm::core yaml-cpp nlohmann_json::nlohmann_json
  PRIVATE PNG::PNG $<BUILD_INTERFACE:imavm_warnings_basic>)
target_compile_definitions(imavm_scenario PRIVATE
  IMAVM_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
  IMAVM_INSTALL_DATA_DIR="${CMAKE_INSTALL_FULL_DATADIR}/imavm")

add_library(imavm_sim STATIC
  robot_model.cpp
  physics_world.cpp
  movers.cpp
  clearance.cpp
  haptic_loop.cpp
  run_metrics.cpp
  shortest_path.cpp
  run_log.cpp
  slave_station.cpp
  runner.cpp
  campaign.cpp)
add_library(imavm::sim ALIAS imavm_sim)
target_include_directories(imavm_sim PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(imavm_sim
  PUBLIC imavm_scenario
  PRIVATE PkgConfig::ODE fcl urdfdom::urdfdom_model $<BUILD_INTERFACE:imavm_warnings_basic>)
target_compile_definitions(imavm_sim PRIVATE
  IMAVM_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
  IMAVM_INSTALL_DATA_DIR="${CMAKE_INSTALL_FULL_DATADIR}/imavm")

# Headless renderer (OSMesa + libpng): snapshots of runs.
pkg_check_modules(OSMESA REQUIRED IMPORTED_TARGET osmesa)
add_library(imavm_render STATIC renderer.cpp)
add_library(imavm::render ALIAS imavm_render)
target_include_directories(imavm_render PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
# OSMesa exports the gl* functions itself: link it alone (never libGL before it)
target_link_libraries(imavm_render PUBLIC imavm_sim PRIVATE PkgConfig::OSMESA PNG::PNG $<BUILD_INTERFACE:imavm_warnings_basic>)
