// libFuzzer harness of the scenario loader: any bytes as a scenario file. The loader may refuse
// them (InputError, exit 2 in the executables); anything else - another exception, a crash, a
// sanitizer report, a hang past libFuzzer's -timeout, memory past -rss_limit_mb - is a bug.
//   scripts/fuzz.sh [SECONDS]
#include <unistd.h>

#include <cstdint>
#include <cstdio>
#include <fstream>
#include <string>

#include "imavm_sim/input_error.hpp"
#include "imavm_sim/scenario.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static const std::string dir = imavm::sim::data_dir();
  static const std::string params = dir + "/config/params/default.yaml";
  static const std::string file = "/tmp/imavm_fuzz_" + std::to_string(::getpid()) + ".yaml";
  {
    std::ofstream out(file, std::ios::binary | std::ios::trunc);
    out.write(reinterpret_cast<const char*>(data), std::streamsize(size));
  }
  try {
    (void)imavm::sim::load_scenario(file, {}, params);
  } catch (const imavm::sim::InputError&) {
    // refused, with a message: the expected outcome for most inputs
  }
  return 0;
}
