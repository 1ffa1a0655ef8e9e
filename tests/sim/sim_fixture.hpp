#pragma once
// What the simulator's tests share: the source tree, the default parameter file, and a scratch
// directory per test process.
#include <filesystem>
#include <string>

#include "test_files.hpp"

namespace imavm::test {

inline const std::string kSource = IMAVM_TEST_SOURCE_DIR;
inline const std::string kParams = kSource + "/config/params/default.yaml";

/// TMP/imavm_sim_test_<pid>/<name>, emptied.
inline std::filesystem::path scratch(const std::string& name) { return scratch("imavm_sim_test", name); }

}  // namespace imavm::test
