find_package(benchmark REQUIRED)
add_executable(imavm_bench_core core_bench.cpp)
target_include_directories(imavm_bench_core PRIVATE ${PROJECT_SOURCE_DIR}/tests)
target_link_libraries(imavm_bench_core PRIVATE imavm::core benchmark::benchmark imavm_warnings_basic)
