#include "session.hpp"

#include <sched.h>
#include <unistd.h>

#include <CLI/CLI.hpp>

#include <cerrno>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>

#include "cli_parse.hpp"
#include "imavm/version.hpp"
#include "imavm_sim/input_error.hpp"
#include "loop_timer.hpp"

namespace imavm::dds {

std::atomic<bool> g_stop{false};

namespace {
void on_signal(int) { g_stop.store(true); }

int usage_error(const char* program, const std::string& msg) {
  std::fprintf(stderr, "%s: %s\n(try %s --help)\n", program, msg.c_str(), program);
  return exit_bad_input;
}

/// A number in [lo, hi] (an integer when `integer`), else "'TEXT' is out of range (allowed: ...)".
CLI::Validator in_range(double lo, double hi, const std::string& allowed, bool integer = false) {
  return CLI::Validator(
      [=](std::string& s) -> std::string {
        char* end = nullptr;
        const double v = std::strtod(s.c_str(), &end);
        if (s.empty() || *end != '\0' || !(v >= lo && v <= hi) || (integer && v != std::floor(v)))
          return "'" + s + "' is out of range (allowed: " + allowed + ")";
        return std::string();
      },
      allowed);
}
}  // namespace

namespace {
void install_signal_handlers() {
  std::signal(SIGINT, on_signal);
  std::signal(SIGTERM, on_signal);
}

int parse_session(int argc, char** argv, const char* program, const char* about, bool master,
                  SessionOptions& o) {
  if (o.spin_s < 0) o.spin_s = master ? 300e-6 : 0.0;
  const int ncpu = int(sysconf(_SC_NPROCESSORS_ONLN));
  double spin_us = 1e6 * o.spin_s;
  std::string controller;
  CLI::App app{about, program};
  app.set_version_flag("--version", std::string(program) + " " + IMAVM_VERSION_STRING);
  app.add_option("scenario", o.scenario_file, "the scenario YAML (the same file and --set on both sides)");
  app.add_option("--domain", o.domain, "DDS domain id (default 0)")
      ->check(in_range(0, 230, "integer 0..230", true));
  app.add_option("--max-output", o.max_output,
                 "refuse a session whose files could exceed this many bytes (default 2e9)")
      ->check(in_range(1, 1e15, "1..1e15 bytes"));
  app.add_option("--security", o.security,
                 "DDS Security: authenticated, access-controlled, encrypted (the material of "
                 "scripts/make_security.sh DIR; the other side needs the same DIR's)")
      ->check(CLI::Validator(
          [](std::string& s) -> std::string {
            return std::filesystem::is_directory(s)
                       ? std::string()
                       : "'" + s + "' is not a directory (make one with scripts/make_security.sh)";
          },
          "DIR"));
  app.add_option("--out", o.out,
                 master ? "writes DIR/master_stats.json and DIR/master_signals.csv, one row per haptic tick "
                          "(default: out)"
                        : "output directory (default: out)");
  app.add_option("--wait", o.wait_s,
                 master ? "how long to wait for the slave [s] (default 30)"
                        : "how long to wait for the master's first command [s] (default 30)")
      ->check(in_range(0.1, 3600, "0.1..3600 s"));
  app.add_option("--watchdog", o.watchdog_s,
                 master ? "fade the force feedback out (over 0.1 s) when no feedback arrived for S s, back "
                          "in when it returns (default 0.2); after 5 s of silence: exit 3"
                        : "brake the formation when no command arrived for S s (default 0.2)")
      ->check(in_range(0.01, 10, "0.01..10 s"));
  app.add_option("--controller", controller,
                 "overrides the scenario's 'controller': BASE[-STAGE|+STAGE]..., BASE one of " +
                     strategy_names(" | ") + ", STAGE one of " + stage_names(" | "));
  app.add_option("--set", o.sets, "scenario override KEY=VALUE, as imavm_sim --set")
      ->allow_extra_args(false);  // one KEY=VALUE per --set: the scenario may follow
  app.add_option("--params", o.params, "parameter defaults (default: config/params/default.yaml)");
  app.add_option("--spin", spin_us,
                 master ? "busy-wait the last US microseconds of each period (default 300; 0: sleep only). "
                          "Timer wake-ups on virtual machines come up to a tick late; bench/dds_bench.sh "
                          "measures --spin 700 (a dedicated CPU)"
                        : "busy-wait the last US microseconds of each physics period (default 0: sleep). "
                          "Keeps this CPU out of idle, whose timer wake-ups come late on a VM; costs a CPU. "
                          "bench/dds_bench.sh measures --spin 700")
      ->check(in_range(0, 900, "0..900 us"));
  const std::string cpus = "integer -1.." + std::to_string(ncpu - 1) + " on this machine, -1 = no pinning";
  app.add_option("--cpu", o.cpu, "pin the loop to CPU N (default -1: not pinned)")
      ->check(in_range(-1, ncpu - 1, cpus, true));
  app.add_option("--dds-cpu", o.dds_cpu,
                 std::string("pin Cyclone's threads to CPU N (default -1: as --cpu). On one host, the ") +
                     (master ? "slave's" : "master's") +
                     " loop CPU: arrivals are then handled on the CPU that sent them")
      ->check(in_range(-1, ncpu - 1, cpus, true));
  bool no_realtime = false;
  app.add_flag("--no-realtime", no_realtime, "do not try SCHED_FIFO");
  app.add_flag("-q,--quiet", o.quiet, "no progress output");
  if (master)
    app.add_option("--device", o.device,
                   "virtual (default) | js (/dev/input/js0) | js:PATH  (Linux joystick API) | web (the "
                   "console's keyboard or gamepad, with --console)")
        ->check(CLI::Validator(
            [](std::string& s) -> std::string {
              return s == "virtual" || s == "js" || s.rfind("js:", 0) == 0 || s == "web"
                         ? std::string()
                         : "'" + s + "' is not allowed (allowed: virtual | js | js:PATH | web)";
            },
            "DEV"));
  else
    app.add_option("--feedback-every", o.feedback_every,
                   "send the feedback every N physics ticks (default 1: 1 kHz); it always goes out after a "
                   "control step, so N >= 50 means 20 Hz. Repeats carry the last control step's sample: a "
                   "lost datagram costs one tick")
        ->check(in_range(1, 1000, "integer 1..1000 ticks", true));
  app.add_flag("--console", o.console,
               master ? "serve the operator's browser console (docs/console.md)"
                      : "serve the browser console, view-only (docs/console.md)");
  app.add_option("--console-port", o.console_port, "its TCP port (default 8080; 0: any free port)")
      ->check(in_range(0, 65535, "integer 0..65535", true));
  app.add_option("--console-bind", o.console_bind,
                 "address to listen on (default 127.0.0.1; pages from elsewhere are view-only)");
  if (master)
    app.add_option("--console-token", o.console_token,
                   "a token with which a page from another machine may drive");
  if (const int rc = apps::parse_command_line(app, argc, argv, program); rc >= 0) return rc;
  o.realtime = !no_realtime;
  o.spin_s = 1e-6 * spin_us;
  if (!controller.empty()) o.sets.push_back("controller=" + controller);
  if (o.scenario_file.empty()) return usage_error(program, "no scenario given");
  if (o.device == "web" && !o.console) return usage_error(program, "--device web needs --console");
  if (o.params.empty()) o.params = sim::data_dir() + "/config/params/default.yaml";
  return -1;
}

bool load_session_scenario(const SessionOptions& o, const char* program, sim::RobotModelLoader load_model,
                           sim::Scenario& sc) {
  try {
    sc = sim::read_scenario(o.scenario_file, o.sets, o.params, load_model, o.console);
    return true;
  } catch (const sim::InputError& e) {
    std::fprintf(stderr, "%s: error: %s\n", program, e.what());
    return false;
  }
}
}  // namespace

int begin_session(int argc, char** argv, const char* program, const char* about, bool master,
                  sim::RobotModelLoader load_model, double (*output_bytes)(const sim::Scenario&),
                  SessionOptions& o, sim::Scenario& sc) {
  if (const int rc = parse_session(argc, argv, program, about, master, o); rc >= 0) return rc;
  if (!load_session_scenario(o, program, load_model, sc)) return exit_bad_input;
  const double bytes = output_bytes(sc);
  if (bytes > o.max_output) {
    std::fprintf(
        stderr,
        "%s: error: %s: the session could write up to %.3g bytes, more than --max-output %.3g; raise "
        "--max-output or shorten the run\n",
        program, sc.file.c_str(), bytes, o.max_output);
    return exit_bad_input;
  }
  install_signal_handlers();
  return -1;
}

namespace {
/// Pins the calling thread to `cpu`, or to `fallback` when cpu < 0 (and fallback is non-null).
void pin(int cpu, const cpu_set_t* fallback, const char* program) {
  cpu_set_t set;
  if (cpu >= 0) {
    CPU_ZERO(&set);
    CPU_SET(cpu, &set);
  } else if (fallback) {
    set = *fallback;
  } else {
    return;
  }
  if (sched_setaffinity(0, sizeof set, &set) != 0) {
    if (cpu >= 0)
      std::fprintf(stderr, "%s: warning: cannot pin to CPU %d (%s)\n", program, cpu, std::strerror(errno));
    else
      std::fprintf(stderr, "%s: warning: cannot restore the CPU mask (%s)\n", program, std::strerror(errno));
  }
}
}  // namespace

std::unique_ptr<Link> open_link(Role role, const SessionOptions& o, int loop_priority, const char* program) {
  cpu_set_t all;
  CPU_ZERO(&all);
  const bool have_mask = sched_getaffinity(0, sizeof all, &all) == 0;
  const int dds_cpu = o.dds_cpu >= 0 ? o.dds_cpu : o.cpu;
  pin(dds_cpu, nullptr, program);
  if (o.realtime) {
    std::string why;
    if (!enable_realtime(dds_priority, &why))
      std::fprintf(stderr, "%s: warning: running without real-time priority (%s)\n", program, why.c_str());
  }
  auto link = std::make_unique<Link>(role, o.domain, o.security);
  if (dds_cpu != o.cpu) pin(o.cpu, have_mask ? &all : nullptr, program);
  if (o.realtime) set_thread_priority(loop_priority);
  return link;
}

void write_file_atomic(const std::string& path, const std::string& text) {
  const std::string tmp = path + ".tmp";
  {
    std::ofstream f(tmp);
    f << text;
    if (!f) throw Error("cannot write " + tmp);
  }
  std::error_code ec;
  std::filesystem::rename(tmp, path, ec);
  if (ec) throw Error("cannot move " + tmp + " to " + path + ": " + ec.message());
}

}  // namespace imavm::dds
