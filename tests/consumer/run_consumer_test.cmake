# Installs the imavm build tree to a temporary prefix, then configures, builds and runs the
# consumer project against that prefix only. With IDLC set, the installed link protocol must
# compile with idlc on its own.
file(REMOVE_RECURSE "${WORK_DIR}")
set(prefix "${WORK_DIR}/prefix")
execute_process(COMMAND "${CMAKE_COMMAND}" --install "${IMAVM_BINARY_DIR}" --prefix "${prefix}"
                RESULT_VARIABLE rc OUTPUT_QUIET)
if(NOT rc EQUAL 0)
  message(FATAL_ERROR "install of imavm to ${prefix} failed (${rc})")
endif()
if(IDLC)
  set(idl "${prefix}/share/imavm/idl/imavm_link.idl")
  if(NOT EXISTS "${idl}")
    message(FATAL_ERROR "the link protocol was not installed: ${idl}")
  endif()
  file(MAKE_DIRECTORY "${WORK_DIR}/idl")
  execute_process(COMMAND "${IDLC}" -l c -o "${WORK_DIR}/idl" "${idl}" RESULT_VARIABLE rc)
  if(NOT rc EQUAL 0 OR NOT EXISTS "${WORK_DIR}/idl/imavm_link.h")
    message(FATAL_ERROR "idlc failed on the installed ${idl} (${rc})")
  endif()
endif()
if(NOT BUILD_TYPE)
  set(BUILD_TYPE Release)
endif()
execute_process(COMMAND "${CMAKE_COMMAND}" -S "${CONSUMER_SOURCE_DIR}" -B "${WORK_DIR}/build"
                        -G "${GENERATOR}" -DCMAKE_BUILD_TYPE=${BUILD_TYPE}
                        -DCMAKE_PREFIX_PATH=${prefix} -DCMAKE_FIND_USE_PACKAGE_REGISTRY=OFF
                        "-DCMAKE_CXX_FLAGS=${CXX_FLAGS}" "-DCMAKE_EXE_LINKER_FLAGS=${LINKER_FLAGS}"
                RESULT_VARIABLE rc)
if(NOT rc EQUAL 0)
  message(FATAL_ERROR "configuring the consumer against ${prefix} failed (${rc})")
endif()
execute_process(COMMAND "${CMAKE_COMMAND}" --build "${WORK_DIR}/build" RESULT_VARIABLE rc)
if(NOT rc EQUAL 0)
  message(FATAL_ERROR "building the consumer failed (${rc})")
endif()
execute_process(COMMAND "${WORK_DIR}/build/consumer" RESULT_VARIABLE rc)
if(NOT rc EQUAL 0)
  message(FATAL_ERROR "the consumer program failed (${rc})")
endif()
