# A separate project that uses an installed imavm exactly as a user's robot code would.
cmake_minimum_required(VERSION 3.25)
project(imavm_consumer LANGUAGES CXX)
find_package(imavm 0.1 CONFIG REQUIRED)
add_executable(consumer main.cpp)
target_link_libraries(consumer PRIVATE imavm::core)
