# libFuzzer harnesses (clang), built from the top level with IMAVM_BUILD_FUZZERS: the scenario loader and the link's sample checks. The fuzz preset
# instruments everything with -fsanitize=fuzzer-no-link,address,undefined; the harnesses link
# libFuzzer's main. Run them with scripts/fuzz.sh.
if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
  message(FATAL_ERROR "IMAVM_BUILD_FUZZERS needs clang (the fuzz preset sets clang++-14)")
endif()
if(TARGET imavm_sim)
  add_executable(imavm_fuzz_scenario scenario_fuzz.cpp)
  target_link_libraries(imavm_fuzz_scenario PRIVATE imavm::sim)
  target_link_options(imavm_fuzz_scenario PRIVATE -fsanitize=fuzzer)
endif()
if(TARGET imavm_dds)
  add_executable(imavm_fuzz_sample_check sample_check_fuzz.cpp)
  target_link_libraries(imavm_fuzz_sample_check PRIVATE imavm_dds)
  target_link_options(imavm_fuzz_sample_check PRIVATE -fsanitize=fuzzer)
endif()
