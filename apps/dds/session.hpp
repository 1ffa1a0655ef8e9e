#pragma once
/// @file session.hpp
/// What imavm_master and imavm_slave share: the command line, the scenario they both load,
/// SIGINT/SIGTERM handling and atomic file writes.

#include <atomic>
#include <memory>
#include <string>
#include <vector>

#include "imavm_sim/scenario.hpp"
#include "link.hpp"

namespace imavm::dds {

/// Exit codes of both executables.
enum Exit : int { exit_ok = 0, exit_internal = 1, exit_bad_input = 2, exit_link = 3, exit_interrupted = 130 };

struct SessionOptions {
  std::string scenario_file;
  std::vector<std::string> sets;
  std::string params;  ///< defaults file; empty: the installed one
  std::string out = "out";
  std::uint32_t domain = 0;  ///< DDS domain id
  std::string security;      ///< DDS Security directory (scripts/make_security.sh); empty: none
  double max_output = 2e9;   ///< refuse a session whose files could exceed this [bytes]
  double wait_s = 30.0;      ///< how long to wait for the other process
  bool realtime = true;      ///< try SCHED_FIFO
  int cpu = -1;              ///< pin the loop thread to this CPU; -1: no pinning
  int dds_cpu = -1;          ///< pin Cyclone's threads (receive, timed events) to this CPU; -1: as `cpu`
  bool quiet = false;
  /// Busy-wait tail of each loop period (LoopTimer::set_spin) [s]; < 0: the role's default
  /// (master 300 us of its 1 ms haptic period, slave 0: sleep).
  double spin_s = -1;
  /// Link watchdog [s]: the slave brakes the formation after this long without a command, the
  /// master fades the force feedback out after this long without feedback.
  double watchdog_s = 0.2;
  // master
  std::string device = "virtual";  ///< virtual | js[:PATH] | web (the console's)
  // slave
  int feedback_every = 1;  ///< physics ticks between feedback samples (1: every tick)
  bool console = false;    ///< serve the browser console (docs/console.md)
  int console_port = 8080;
  std::string console_bind = "127.0.0.1";
  std::string console_token;  ///< master: a token with which a remote page may drive
};

/// The start of both executables: parses argv into `o` (CLI11; `about` heads --help), loads the scenario with
/// the options' overrides into `sc` (reading the robot's URDF with `load_model`, the slave's; the master,
/// which runs no robot, passes nullptr), refuses a session whose files could exceed --max-output
/// (`output_bytes` estimates them) and installs the SIGINT / SIGTERM handlers. Returns -1 to go on, else the
/// exit code: after --help/--version, or on a usage error or a bad scenario, printed as
/// "PROGRAM: ..." (for a scenario: file, line, key, allowed range).
int begin_session(int argc, char** argv, const char* program, const char* about, bool master,
                  sim::RobotModelLoader load_model, double (*output_bytes)(const sim::Scenario&),
                  SessionOptions& o, sim::Scenario& sc);

/// SCHED_FIFO priority of Cyclone's threads in both executables: above both loops (master 80,
/// slave 70), so a receive thread preempts whatever runs where the sample arrives.
inline constexpr int dds_priority = 90;

/// Joins the domain in `role`. Cyclone creates its threads with the participant and they inherit
/// the creating thread's CPU mask and scheduling, so: with o.dds_cpu >= 0 (else o.cpu >= 0) the
/// process is pinned there first; with o.realtime it goes SCHED_FIFO at dds_priority; then the
/// participant is created; then the calling (loop) thread is pinned to o.cpu (or given back the
/// CPUs it had) and drops to loop_priority. The DDS threads stay above both loops, so an arrival
/// is handled at once wherever it lands and is stamped when it arrives, not when a loop next
/// sleeps. Without permission: a warning naming `program` and normal priority.
///
/// On one host, o.dds_cpu = the peer's loop CPU keeps every wake-up on the CPU of the thread
/// that sent the sample (loopback delivers in the sender's system call), with no inter-processor
/// interrupt; see docs/performance.md.
std::unique_ptr<Link> open_link(Role role, const SessionOptions& o, int loop_priority, const char* program);

/// Set by SIGINT / SIGTERM (handlers installed by begin_session()).
extern std::atomic<bool> g_stop;

/// Writes `text` to `path` through a temporary file renamed into place. Throws imavm::Error.
void write_file_atomic(const std::string& path, const std::string& text);

}  // namespace imavm::dds
