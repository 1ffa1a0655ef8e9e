find_package(GTest REQUIRED)
include(GoogleTest)

# One binary for the whole core: a test file per header (tests/<header>_test.cpp).
add_executable(imavm_core_tests
  test_main.cpp
  mecanum_test.cpp
  teleop_mapping_test.cpp
  delay_line_test.cpp
  anisotropic_field_test.cpp
  virtual_linking_test.cpp
  pocket_closing_test.cpp
  modulation_test.cpp
  early_intent_test.cpp
  half_planes_test.cpp
  safety_filter_test.cpp
  deadlock_test.cpp
  progress_test.cpp
  boundary_follow_test.cpp
  free_flux_test.cpp
  arbitration_test.cpp
  haptic_feedback_test.cpp
  smith_predictor_test.cpp
  force_lead_test.cpp
  energy_tank_test.cpp
  force_scaled_damping_test.cpp
  formation_test.cpp
  leader_side_test.cpp
  directional_gain_test.cpp
  leader_trail_test.cpp
  trail_sight_test.cpp
  give_way_test.cpp
  slew_limit_test.cpp
  obstacle_memory_test.cpp
  param_schema_test.cpp
  robot_station_test.cpp
  team_filter_test.cpp
  scan_merge_test.cpp
  visibility_memory_test.cpp
  obstacle_tracker_test.cpp
  velocity_obstacles_test.cpp
  tracking_differentiator_test.cpp
  anftsmc_test.cpp
  bounded_integral_test.cpp
  controllers_test.cpp
  strategy_test.cpp
  robustness_test.cpp
  allocation_test.cpp)
target_link_libraries(imavm_core_tests PRIVATE imavm::core GTest::gtest imavm_warnings_basic)
set_target_properties(imavm_core_tests PROPERTIES UNITY_BUILD ON UNITY_BUILD_BATCH_SIZE 8)
gtest_discover_tests(imavm_core_tests DISCOVERY_TIMEOUT 60)

# Consumer test: install imavm to a temporary prefix, build tests/consumer against it with
# find_package(imavm CONFIG REQUIRED), run it. With the DDS pair built, the installed link
# protocol (share/imavm/idl) must compile with idlc on its own.
set(consumer_idlc "")
if(TARGET imavm_link_idl)
  find_program(IMAVM_IDLC_EXECUTABLE idlc REQUIRED)
  set(consumer_idlc "${IMAVM_IDLC_EXECUTABLE}")
endif()
add_test(NAME consumer_find_package
  COMMAND ${CMAKE_COMMAND}
    -DIMAVM_BINARY_DIR=${PROJECT_BINARY_DIR}
    -DCONSUMER_SOURCE_DIR=${CMAKE_CURRENT_SOURCE_DIR}/consumer
    -DWORK_DIR=${CMAKE_CURRENT_BINARY_DIR}/consumer_work
    -DGENERATOR=${CMAKE_GENERATOR}
    -DBUILD_TYPE=$<CONFIG>
    "-DCXX_FLAGS=${CMAKE_CXX_FLAGS}"
    "-DLINKER_FLAGS=${CMAKE_EXE_LINKER_FLAGS}"
    "-DIDLC=${consumer_idlc}"
    -P ${CMAKE_CURRENT_SOURCE_DIR}/consumer/run_consumer_test.cmake)
set_tests_properties(consumer_find_package PROPERTIES TIMEOUT 300 LABELS "integration")

# Simulator and imavm_sim: closed-loop scenarios, determinism, the command-line contract.
if(TARGET imavm_sim AND TARGET imavm_render AND TARGET imavm_sim_app AND TARGET imavm_campaign AND TARGET imavm_render_app)
  add_executable(imavm_sim_tests sim/sim_test.cpp sim/map_test.cpp sim/movers_test.cpp sim/params_test.cpp sim/haptic_test.cpp sim/render_test.cpp sim/campaign_test.cpp
                                 test_main.cpp)
  target_include_directories(imavm_sim_tests PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
  find_package(PNG REQUIRED)
  target_link_libraries(imavm_sim_tests PRIVATE imavm::sim imavm::render PNG::PNG GTest::gtest imavm_warnings_basic)
  set_target_properties(imavm_sim_tests PROPERTIES UNITY_BUILD ON UNITY_BUILD_BATCH_SIZE 4)
  target_compile_definitions(imavm_sim_tests PRIVATE
    IMAVM_TEST_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
    IMAVM_SIM_EXE="$<TARGET_FILE:imavm_sim_app>"
    IMAVM_CAMPAIGN_EXE="$<TARGET_FILE:imavm_campaign>"
    IMAVM_RENDER_EXE="$<TARGET_FILE:imavm_render_app>")
  add_dependencies(imavm_sim_tests imavm_sim_app imavm_campaign imavm_render_app)
  # the smoke campaign test runs about 230 campaign runs (7 min under the sanitizers on 2 cores)
  gtest_discover_tests(imavm_sim_tests DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 1500 LABELS "sim")
endif()

if(TARGET imavm_master AND TARGET imavm_slave)
  add_executable(imavm_dds_tests dds/dds_test.cpp dds/sample_check_test.cpp test_main.cpp)
  target_include_directories(imavm_dds_tests PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
  target_link_libraries(imavm_dds_tests PRIVATE imavm_dds imavm::sim GTest::gtest imavm_warnings_basic)
  target_compile_definitions(imavm_dds_tests PRIVATE
    IMAVM_TEST_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
    IMAVM_MASTER_EXE="$<TARGET_FILE:imavm_master>"
    IMAVM_SLAVE_EXE="$<TARGET_FILE:imavm_slave>")
  add_dependencies(imavm_dds_tests imavm_master imavm_slave)
  gtest_discover_tests(imavm_dds_tests DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 300 LABELS "dds")
  # the operator's side links the core, yaml-cpp and Cyclone DDS: no simulator library
  add_test(NAME master_links_no_simulator
    COMMAND sh -c "ldd \"$1\" > \"$2\" && grep -q libddsc \"$2\" && ! grep -E 'libode|libfcl|liburdfdom' \"$2\""
            sh $<TARGET_FILE:imavm_master> ${CMAKE_CURRENT_BINARY_DIR}/imavm_master.ldd)
  set_tests_properties(master_links_no_simulator PROPERTIES LABELS "dds")
endif()

# Campaigns across machines, for real: a single-node Slurm cluster and an sshd on loopback, each
# brought up in a scratch directory by the test itself (tests/cluster/). Exit 77: a service could
# not start here, said in the output.
if(TARGET imavm_campaign)
  foreach(way slurm ssh)
    add_test(NAME cluster_${way}_campaign
      COMMAND env "IMAVM_CAMPAIGN=$<TARGET_FILE:imavm_campaign>" "IMAVM_SOURCE=${PROJECT_SOURCE_DIR}"
              bash ${CMAKE_CURRENT_SOURCE_DIR}/cluster/${way}_campaign_test.sh)
    set_tests_properties(cluster_${way}_campaign PROPERTIES TIMEOUT 1200 SKIP_RETURN_CODE 77 LABELS "cluster")
  endforeach()
endif()

# The browser console in Debian's chromium, headless, driven by playwright-core from web/'s npm
# packages, against the real imavm_view and imavm_sim --console on loopback (tests/web/). Without
# chromium the tests fail and say how to install it (scripts/bootstrap.sh web).
if(TARGET imavm_view)
  set(imavm_browser_cases replay drive)
  if(TARGET imavm_slave AND TARGET imavm_master)
    list(APPEND imavm_browser_cases slave master)
  endif()
  # the 51-robot rate test needs a simulator that keeps real time: not under the sanitizers
  if(NOT CMAKE_CXX_FLAGS MATCHES "sanitize")
    list(APPEND imavm_browser_cases fifty)
  endif()
  foreach(case ${imavm_browser_cases})
    add_test(NAME console_browser_${case}
      COMMAND ${IMAVM_NODE} ${CMAKE_CURRENT_SOURCE_DIR}/web/console_test.mjs ${case}
              --bin ${PROJECT_BINARY_DIR} --src ${PROJECT_SOURCE_DIR} --tmp ${CMAKE_CURRENT_BINARY_DIR})
    set_tests_properties(console_browser_${case} PROPERTIES TIMEOUT 300 LABELS "browser")
  endforeach()
endif()
