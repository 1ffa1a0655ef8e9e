#pragma once
/// @file web_dir.hpp
/// Where the console's built front end is: $IMAVM_WEB_DIR, else the installed share/imavm/web,
/// else the build tree's web/ (the `imavm_web` target builds it there).

#include <cstdlib>
#include <filesystem>
#include <string>

namespace imavm::console {

inline std::string web_dir() {
  namespace fs = std::filesystem;
  if (const char* env = std::getenv("IMAVM_WEB_DIR")) return env;
#ifdef IMAVM_INSTALL_WEB_DIR
  if (fs::exists(fs::path(IMAVM_INSTALL_WEB_DIR) / "index.html")) return IMAVM_INSTALL_WEB_DIR;
#endif
#ifdef IMAVM_BUILD_WEB_DIR
  return IMAVM_BUILD_WEB_DIR;
#else
  return "web";
#endif
}

/// Blocks SIGINT and SIGTERM in this thread and the threads it starts after (call before starting
/// the server), so that wait_for_stop() receives them.
void block_stop_signals();
/// Waits for SIGINT or SIGTERM; returns the signal.
int wait_for_stop();

}  // namespace imavm::console
