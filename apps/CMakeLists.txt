if(TARGET imavm_sim)
  # command lines through CLI11, JSON through nlohmann-json (Debian headers)
  find_package(CLI11 REQUIRED)
  add_executable(imavm_sim_app imavm_sim.cpp)
  set_target_properties(imavm_sim_app PROPERTIES OUTPUT_NAME imavm_sim)
  target_link_libraries(imavm_sim_app PRIVATE imavm::sim CLI11::CLI11 imavm_warnings_basic)
  install(TARGETS imavm_sim_app RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
endif()
if(TARGET imavm_sim)
  # campaigns: seeded random worlds run in parallel processes
  add_executable(imavm_campaign imavm_campaign.cpp)
  target_link_libraries(imavm_campaign PRIVATE imavm::sim CLI11::CLI11 imavm_warnings_basic)
  install(TARGETS imavm_campaign RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
endif()
if(TARGET imavm_render)
  add_executable(imavm_render_app imavm_render.cpp)
  set_target_properties(imavm_render_app PROPERTIES OUTPUT_NAME imavm_render)
  target_link_libraries(imavm_render_app PRIVATE imavm::render CLI11::CLI11 imavm_warnings_basic)
  install(TARGETS imavm_render_app RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
endif()

# ---------------------------------------------------------------- DDS master/slave pair
option(IMAVM_BUILD_DDS "Build imavm_master and imavm_slave (Cyclone DDS)" ON)
if(IMAVM_BUILD_DDS AND TARGET imavm_sim)
  find_package(CycloneDDS 0.10 REQUIRED)
  # idlc output is C; idlc_generate() gives an INTERFACE target that would inject the .c into every
  # consumer, so it is compiled once into imavm_dds.
  idlc_generate(TARGET imavm_link_idl FILES dds/imavm_link.idl DEFAULT_EXTENSIBILITY final)
  add_library(imavm_dds STATIC
    dds/link.cpp
    dds/loop_timer.cpp
    dds/joystick_device.cpp
    dds/session.cpp)
  target_include_directories(imavm_dds PUBLIC ${CMAKE_CURRENT_SOURCE_DIR} ${CMAKE_CURRENT_BINARY_DIR})
  # DDS Security's plugins: Debian ships them beside libddsc, outside the loader's search path
  find_library(IMAVM_DDS_SECURITY_AUTH dds_security_auth
    PATHS /usr/lib/${CMAKE_LIBRARY_ARCHITECTURE}/libddsc0debian ${CMAKE_INSTALL_FULL_LIBDIR})
  if(IMAVM_DDS_SECURITY_AUTH)
    get_filename_component(imavm_dds_security_libdir "${IMAVM_DDS_SECURITY_AUTH}" DIRECTORY)
  else()
    set(imavm_dds_security_libdir "${CMAKE_INSTALL_FULL_LIBDIR}")
  endif()
  target_compile_definitions(imavm_dds PRIVATE IMAVM_DDS_SECURITY_LIBDIR="${imavm_dds_security_libdir}")
  target_link_libraries(imavm_dds
    PUBLIC imavm::scenario CycloneDDS::ddsc
    PRIVATE imavm_link_idl CLI11::CLI11 imavm_warnings_basic)
  # the protocol, for a user's own slave (or master) speaking to ours
  install(FILES dds/imavm_link.idl DESTINATION ${CMAKE_INSTALL_DATADIR}/imavm/idl)
  foreach(role master slave)
    add_executable(imavm_${role} imavm_${role}.cpp)
    target_link_libraries(imavm_${role} PRIVATE imavm_dds imavm_warnings_basic)
    install(TARGETS imavm_${role} RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
  endforeach()
  # the robot side runs the simulator; the master links the core, yaml-cpp and DDS alone
  target_link_libraries(imavm_slave PRIVATE imavm::sim)
endif()
