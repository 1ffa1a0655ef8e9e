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

# ---------------------------------------------------------------- the browser console
# The page is built from console/web/ (TypeScript, esbuild, uPlot from npm) into ${CMAKE_BINARY_DIR}/web;
# the server is civetweb (Debian's libcivetweb-dev). Without npm or civetweb the console is left
# out with a message (IMAVM_BUILD_CONSOLE=OFF leaves it out on purpose).
option(IMAVM_BUILD_CONSOLE "Build the browser console (imavm_view, --console)" ON)
if(IMAVM_BUILD_CONSOLE AND TARGET imavm_sim)
  # Debian 12's civetweb-config.cmake fails unless the `civetweb` server package is installed too
  # (its targets file checks /usr/bin/civetweb), so the library is found directly.
  find_library(IMAVM_CIVETWEB_LIB civetweb)
  find_path(IMAVM_CIVETWEB_INCLUDE civetweb.h)
  find_program(IMAVM_NPM npm)
  find_program(IMAVM_NODE node)
  if(NOT IMAVM_CIVETWEB_LIB OR NOT IMAVM_CIVETWEB_INCLUDE OR NOT IMAVM_NPM OR NOT IMAVM_NODE)
    message(WARNING "imavm: the browser console needs libcivetweb-dev, node and npm "
                    "(scripts/bootstrap.sh web installs them); it is not built")
  else()
    set(IMAVM_WEB_SRC ${CMAKE_CURRENT_SOURCE_DIR}/console/web)
    set(IMAVM_WEB_OUT ${CMAKE_BINARY_DIR}/web)
    file(GLOB imavm_web_sources CONFIGURE_DEPENDS ${IMAVM_WEB_SRC}/src/*.ts ${IMAVM_WEB_SRC}/src/*.css
         ${IMAVM_WEB_SRC}/index.html)
    # node_modules from the lock file (npm ci), once per lock file
    add_custom_command(
      OUTPUT ${IMAVM_WEB_SRC}/node_modules/.imavm-stamp
      COMMAND ${IMAVM_NPM} ci --no-audit --no-fund --loglevel=error
      COMMAND ${CMAKE_COMMAND} -E touch ${IMAVM_WEB_SRC}/node_modules/.imavm-stamp
      DEPENDS ${IMAVM_WEB_SRC}/package.json ${IMAVM_WEB_SRC}/package-lock.json
      WORKING_DIRECTORY ${IMAVM_WEB_SRC}
      COMMENT "npm ci (the console's front end)")
    add_custom_command(
      OUTPUT ${IMAVM_WEB_OUT}/index.html ${IMAVM_WEB_OUT}/app.js
      COMMAND ${IMAVM_NODE} ${IMAVM_WEB_SRC}/build.mjs ${IMAVM_WEB_OUT}
      DEPENDS ${imavm_web_sources} ${IMAVM_WEB_SRC}/build.mjs ${IMAVM_WEB_SRC}/tsconfig.json
              ${IMAVM_WEB_SRC}/node_modules/.imavm-stamp
      WORKING_DIRECTORY ${IMAVM_WEB_SRC}
      COMMENT "type-checking and bundling the console (tsc, esbuild)")
    add_custom_target(imavm_web ALL DEPENDS ${IMAVM_WEB_OUT}/index.html)
    install(DIRECTORY ${IMAVM_WEB_OUT}/ DESTINATION ${CMAKE_INSTALL_DATADIR}/imavm/web)

    find_package(Threads REQUIRED)
    add_library(imavm_civetweb INTERFACE)
    target_include_directories(imavm_civetweb SYSTEM INTERFACE ${IMAVM_CIVETWEB_INCLUDE})
    target_link_libraries(imavm_civetweb INTERFACE ${IMAVM_CIVETWEB_LIB} Threads::Threads)
    add_library(imavm_console STATIC console/console_server.cpp console/scene_json.cpp console/signals.cpp)
    target_include_directories(imavm_console PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
    target_compile_definitions(imavm_console PUBLIC
      IMAVM_BUILD_WEB_DIR="${IMAVM_WEB_OUT}"
      IMAVM_INSTALL_WEB_DIR="${CMAKE_INSTALL_FULL_DATADIR}/imavm/web")
    # the server and the scene need the scenario loader only: imavm_master links it without the simulator
    target_link_libraries(imavm_console PUBLIC imavm::scenario imavm_civetweb PRIVATE imavm_warnings_basic)
    add_dependencies(imavm_console imavm_web)

    add_executable(imavm_view imavm_view.cpp)
    target_link_libraries(imavm_view PRIVATE imavm_console imavm::sim CLI11::CLI11 imavm_warnings_basic)
    install(TARGETS imavm_view RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
    target_link_libraries(imavm_sim_app PRIVATE imavm_console)
    target_compile_definitions(imavm_sim_app PRIVATE IMAVM_WITH_CONSOLE=1)
  endif()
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
  if(TARGET imavm_console)
    foreach(role master slave)
      target_link_libraries(imavm_${role} PRIVATE imavm_console)
      target_compile_definitions(imavm_${role} PRIVATE IMAVM_WITH_CONSOLE=1)
    endforeach()
  endif()
endif()
