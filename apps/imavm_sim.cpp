// imavm_sim: runs YAML scenarios headless, much faster than real time.
//   imavm_sim SCENARIO.yaml... [--out DIR] [--controller imavm|apf|modulation] [--set KEY=VALUE]...
//             [--quiet] [--help] [--version]
// Exit codes: 0 every run completed (reaching the goal or not is in summary.json), 2 bad input,
// 1 internal failure.
#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>
#include <vector>

#include "imavm/version.hpp"
#include "imavm_sim/input_error.hpp"
#include "imavm_sim/runner.hpp"
#include "imavm_sim/scenario.hpp"

namespace {

const char* kUsage =
    "usage: imavm_sim SCENARIO.yaml... [options]\n"
    "\n"
    "Runs each scenario (one after another) in the ODE simulator and writes DIR/NAME/:\n"
    "  signals.csv    every control tick: poses, velocities, operator intent, delayed command, v_L,\n"
    "                 mode, k_chi, indices, alpha, sigma, forces, follower errors and torques, clearance\n"
    "  summary.json   outcome and figures of the run\n"
    "  scenario.yaml  the resolved scenario (every key with the value used)\n"
    "\n"
    "options:\n"
    "  --out DIR            output directory (default: out)\n"
    "  --controller NAME    imavm | apf | modulation (overrides the scenario's 'controller')\n"
    "  --set KEY=VALUE      override any scenario key, e.g. --set duration=30\n"
    "                       --set operator.commands[1].t=20  --set params.field.eta=1.5\n"
    "  --params FILE        parameter defaults (default: config/params/default.yaml)\n"
    "  --max-output BYTES   refuse a scenario whose log could exceed this (default 2e9; the bound is\n"
    "                       duration x control rate rows of the scenario's columns)\n"
    "  --quiet              no progress output\n"
    "  --print-params       print every parameter with its built-in default (YAML) and exit\n"
    "  --help, --version\n"
    "\n"
    "exit codes: 0 completed, 2 bad input (nothing written), 1 internal failure\n";

int usage_error(const std::string& msg) {
  std::fprintf(stderr, "imavm_sim: %s\n(try imavm_sim --help)\n", msg.c_str());
  return 2;
}

}  // namespace

int main(int argc, char** argv) {
  std::vector<std::string> files, sets;
  std::string out = "out", controller, params;
  bool quiet = false;
  double max_output = 2e9;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto value = [&](const char* opt) -> const char* {
      if (i + 1 >= argc) return nullptr;
      (void)opt;
      return argv[++i];
    };
    if (a == "--help" || a == "-h") {
      std::fputs(kUsage, stdout);
      return 0;
    } else if (a == "--version") {
      std::printf("imavm_sim %s\n", IMAVM_VERSION_STRING);
      return 0;
    } else if (a == "--print-params") {
      std::fputs(imavm::sim::default_params_yaml().c_str(), stdout);
      return 0;
    } else if (a == "--quiet" || a == "-q") {
      quiet = true;
    } else if (a == "--out" || a == "--controller" || a == "--set" || a == "--params" ||
               a == "--max-output") {
      const char* v = value(a.c_str());
      if (!v) return usage_error(a + " needs a value");
      if (a == "--max-output") {
        char* end = nullptr;
        max_output = std::strtod(v, &end);
        if (end == v || *end != '\0' || !(max_output > 0) || !std::isfinite(max_output))
          return usage_error(std::string("--max-output '") + v +
                             "' is out of range (allowed: a number of bytes > 0)");
      } else if (a == "--out")
        out = v;
      else if (a == "--controller")
        controller = v;
      else if (a == "--params")
        params = v;
      else
        sets.push_back(v);
    } else if (!a.empty() && a[0] == '-') {
      return usage_error("unknown option '" + a + "'");
    } else {
      files.push_back(a);
    }
  }
  if (files.empty()) return usage_error("no scenario given");
  if (!controller.empty()) {
    imavm::Strategy s;
    if (!imavm::parse_strategy(controller.c_str(), s))
      return usage_error("--controller '" + controller +
                         "' is not allowed (allowed: imavm | apf | modulation)");
    sets.push_back("controller=" + controller);
  }
  if (params.empty()) params = imavm::sim::data_dir() + "/config/params/default.yaml";

  // Validate every scenario before running any, so bad input writes nothing.
  std::vector<imavm::sim::Scenario> scenarios;
  try {
    for (const auto& f : files) scenarios.push_back(imavm::sim::load_scenario(f, sets, params));
  } catch (const imavm::sim::InputError& e) {
    std::fprintf(stderr, "imavm_sim: error: %s\n", e.what());
    return 2;
  }
  for (const auto& sc : scenarios) {
    const double bytes = imavm::sim::estimated_output_bytes(sc);
    if (bytes > max_output) {
      std::fprintf(stderr,
                   "imavm_sim: error: %s: the run could write up to %.3g bytes (%.0f s x %.0f Hz rows of %zu "
                   "columns), more than --max-output %.3g; raise --max-output or shorten the run\n",
                   sc.file.c_str(), bytes, sc.duration, sc.control_rate,
                   imavm::sim::signals_columns(1 + sc.follower_offsets.size()), max_output);
      return 2;
    }
  }
  const bool tty = !quiet && isatty(fileno(stderr));
  int index = 0;
  for (const auto& sc : scenarios) {
    ++index;
    imavm::sim::RunOptions opt;
    opt.out_dir = out;
    if (tty) {
      opt.progress = [&](double f) {
        const int w = 30, fill = int(f * w);
        std::fprintf(stderr, "\r[%d/%zu] %-24s [%.*s%*s] %3d%%", index, scenarios.size(), sc.name.c_str(),
                     fill, "##############################", w - fill, "", int(100 * f));
        std::fflush(stderr);
      };
    }
    try {
      if (!quiet && !tty)
        std::fprintf(stderr, "[%d/%zu] %s: running %.1f s (%s)\n", index, scenarios.size(), sc.name.c_str(),
                     sc.duration, imavm::to_string(sc.controller));
      const auto s = imavm::sim::run_scenario(sc, opt);
      if (tty) std::fputc('\n', stderr);
      if (!quiet)
        std::printf("%s: %s, %s in %.1f s, %d collisions, min clearance %.3f m, %.0fx real time -> %s\n",
                    sc.name.c_str(), s.controller.c_str(), s.success ? "goal reached" : "goal not reached",
                    s.success ? s.time_to_goal_s : s.sim_time_s, s.collisions, s.min_clearance_m,
                    s.real_time_factor, s.output_dir.c_str());
    } catch (const imavm::sim::InputError& e) {
      std::fprintf(stderr, "\nimavm_sim: error: %s\n", e.what());
      return 2;
    } catch (const std::exception& e) {
      std::fprintf(stderr, "\nimavm_sim: internal failure in %s: %s\n", sc.name.c_str(), e.what());
      return 1;
    }
  }
  return 0;
}
