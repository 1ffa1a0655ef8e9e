#pragma once
// Helpers for the tests that run real processes and write real files: a scratch directory per test
// process (removed by remove_scratch), running a shell command, reading a file whole, and reading a
// column of a CSV log.
#include <sys/wait.h>
#include <unistd.h>

#include <array>
#include <cstdio>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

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

/// A command's exit code and its stdout and stderr together.
struct Proc {
  int code;
  std::string out;
};
/// Runs `cmd` through the shell; code is -1 when it did not exit normally.
inline Proc sh(const std::string& cmd) {
  Proc p{0, ""};
  FILE* f = ::popen((cmd + " 2>&1").c_str(), "r");
  std::array<char, 512> buf{};
  while (std::fgets(buf.data(), int(buf.size()), f)) p.out += buf.data();
  const int st = ::pclose(f);
  p.code = WIFEXITED(st) ? WEXITSTATUS(st) : -1;
  return p;
}

inline std::string slurp(const std::filesystem::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

/// Every value of the column `name` of a CSV log with a header row (signals.csv); throws
/// std::runtime_error naming the file when the column is absent.
inline std::vector<double> column(const std::filesystem::path& csv, const std::string& name) {
  std::ifstream in(csv);
  std::string line;
  std::getline(in, line);
  std::vector<std::string> head;
  std::stringstream hs(line);
  for (std::string h; std::getline(hs, h, ',');) head.push_back(h);
  const auto it = std::find(head.begin(), head.end(), name);
  if (it == head.end()) throw std::runtime_error(csv.string() + ": no column '" + name + "'");
  const std::size_t c = std::size_t(it - head.begin());
  std::vector<double> v;
  while (std::getline(in, line)) {
    std::stringstream ls(line);
    std::string cell;
    for (std::size_t i = 0; i <= c; ++i) std::getline(ls, cell, ',');
    v.push_back(std::stod(cell));
  }
  return v;
}

}  // namespace imavm::test
