#pragma once
// Helpers for the tests that run real processes and write real files: a scratch directory per test
// process (removed by ScratchCleanup) and reading a file whole.
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

namespace imavm::test {

/// TMP/<prefix>_<pid>/<name>, emptied.
inline std::filesystem::path scratch(const std::string& prefix, const std::string& name) {
  std::filesystem::path p =
      std::filesystem::temp_directory_path() / (prefix + "_" + std::to_string(::getpid())) / name;
  std::filesystem::remove_all(p);
  std::filesystem::create_directories(p);
  return p;
}

/// Removes TMP/<prefix>_<pid>.
inline void remove_scratch(const std::string& prefix) {
  std::error_code ec;
  std::filesystem::remove_all(
      std::filesystem::temp_directory_path() / (prefix + "_" + std::to_string(::getpid())), ec);
}

inline std::string slurp(const std::filesystem::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

}  // namespace imavm::test
