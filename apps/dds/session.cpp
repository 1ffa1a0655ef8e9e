#include "session.hpp"

#include "imavm_sim/runner.hpp"

#include <sched.h>
#include <unistd.h>

#include <cerrno>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>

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

bool to_number(const std::string& s, double lo, double hi, double& out) {
  char* end = nullptr;
  const double v = std::strtod(s.c_str(), &end);
  if (s.empty() || *end != '\0' || !(v >= lo && v <= hi)) return false;
  out = v;
  return true;
}
}  // namespace

namespace {
void install_signal_handlers() {
  std::signal(SIGINT, on_signal);
  std::signal(SIGTERM, on_signal);
}

int parse_session(int argc, char** argv, const char* program, const char* usage, bool master,
                  SessionOptions& o) {
  if (o.spin_s < 0) o.spin_s = master ? 300e-6 : 0.0;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto value = [&]() -> const char* { return i + 1 < argc ? argv[++i] : nullptr; };
    if (a == "--help" || a == "-h") {
      std::fputs(usage, stdout);
      return exit_ok;
    }
    if (a == "--version") {
      std::printf("%s %s\n", program, IMAVM_VERSION_STRING);
      return exit_ok;
    }
    if (a == "--quiet" || a == "-q") {
      o.quiet = true;
      continue;
    }
    if (a == "--cpu" || a == "--dds-cpu") {
      const char* v = value();
      double d = 0;
      const int ncpu = int(sysconf(_SC_NPROCESSORS_ONLN));
      if (!v || !to_number(v, -1, ncpu - 1, d) || d != double(int(d)))
        return usage_error(program, a + " '" + (v ? v : "") + "' is out of range (allowed: integer -1.." +
                                        std::to_string(ncpu - 1) + " on this machine, -1 = no pinning)");
      (a == "--cpu" ? o.cpu : o.dds_cpu) = int(d);
      continue;
    }
    if (a == "--no-realtime") {
      o.realtime = false;
      continue;
    }
    const bool takes_value = a == "--set" || a == "--params" || a == "--out" || a == "--domain" ||
                             a == "--max-output" || a == "--security" || a == "--wait" ||
                             a == "--controller" || a == "--spin" || a == "--watchdog" ||
                             (master && a == "--device") || (!master && a == "--feedback-every");
    if (takes_value) {
      const char* v = value();
      if (!v) return usage_error(program, a + " needs a value");
      const std::string s = v;
      double d = 0;
      if (a == "--set") {
        o.sets.push_back(s);
      } else if (a == "--params") {
        o.params = s;
      } else if (a == "--out") {
        o.out = s;
      } else if (a == "--max-output") {
        if (!to_number(s, 1, 1e15, d))
          return usage_error(program, "--max-output '" + s + "' is out of range (allowed: 1..1e15 bytes)");
        o.max_output = d;
      } else if (a == "--security") {
        if (!std::filesystem::is_directory(s))
          return usage_error(
              program, "--security '" + s + "' is not a directory (make one with scripts/make_security.sh)");
        o.security = s;
      } else if (a == "--controller") {
        o.sets.push_back("controller=" + s);
      } else if (a == "--device") {
        if (s != "virtual" && s.rfind("js", 0) != 0)
          return usage_error(program,
                             "--device '" + s + "' is not allowed (allowed: virtual | js | js:PATH)");
        o.device = s;
      } else if (a == "--spin") {
        if (!to_number(s, 0, 900, d))
          return usage_error(program, "--spin '" + s + "' is out of range (allowed: 0..900 us)");
        o.spin_s = 1e-6 * d;
      } else if (a == "--domain") {
        if (!to_number(s, 0, 230, d) || d != double(int(d)))
          return usage_error(program, "--domain '" + s + "' is out of range (allowed: integer 0..230)");
        o.domain = std::uint32_t(d);
      } else if (a == "--wait") {
        if (!to_number(s, 0.1, 3600, d))
          return usage_error(program, "--wait '" + s + "' is out of range (allowed: 0.1..3600 s)");
        o.wait_s = d;
      } else if (a == "--feedback-every") {
        if (!to_number(s, 1, 1000, d) || d != double(int(d)))
          return usage_error(program,
                             "--feedback-every '" + s + "' is out of range (allowed: integer 1..1000 ticks)");
        o.feedback_every = int(d);
      } else if (a == "--watchdog") {
        if (!to_number(s, 0.01, 10, d))
          return usage_error(program, "--watchdog '" + s + "' is out of range (allowed: 0.01..10 s)");
        o.watchdog_s = d;
      }
      continue;
    }
    if (!a.empty() && a[0] == '-') return usage_error(program, "unknown option '" + a + "'");
    if (!o.scenario_file.empty()) return usage_error(program, "one scenario only ('" + a + "' is a second)");
    o.scenario_file = a;
  }
  if (o.scenario_file.empty()) return usage_error(program, "no scenario given");
  if (o.params.empty()) o.params = sim::data_dir() + "/config/params/default.yaml";
  return -1;
}

bool load_session_scenario(const SessionOptions& o, const char* program, sim::Scenario& sc) {
  try {
    sc = sim::load_scenario(o.scenario_file, o.sets, o.params);
    return true;
  } catch (const sim::InputError& e) {
    std::fprintf(stderr, "%s: error: %s\n", program, e.what());
    return false;
  }
}
}  // namespace

int begin_session(int argc, char** argv, const char* program, const char* usage, bool master,
                  SessionOptions& o, sim::Scenario& sc) {
  if (const int rc = parse_session(argc, argv, program, usage, master, o); rc >= 0) return rc;
  if (!load_session_scenario(o, program, sc)) return exit_bad_input;
  // the slave writes the run's log (a row per control step), the master its 1 kHz log (a row of
  // at most 18 fields of 14 bytes per haptic tick, for the duration and its 30 s of margin)
  const double bytes =
      master ? (sc.duration + 30.0) * sc.physics_rate * 18 * 14 : sim::estimated_output_bytes(sc);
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
