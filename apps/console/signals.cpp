#include <signal.h>

#include "console/web_dir.hpp"

namespace imavm::console {

namespace {
sigset_t stop_set() {
  sigset_t s;
  sigemptyset(&s);
  sigaddset(&s, SIGINT);
  sigaddset(&s, SIGTERM);
  return s;
}
}  // namespace

void block_stop_signals() {
  const sigset_t s = stop_set();
  pthread_sigmask(SIG_BLOCK, &s, nullptr);
}

int wait_for_stop() {
  const sigset_t s = stop_set();
  int sig = 0;
  sigwait(&s, &sig);
  return sig;
}

}  // namespace imavm::console
