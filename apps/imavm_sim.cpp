// imavm_sim: runs YAML scenarios headless, much faster than real time.
//   imavm_sim SCENARIO.yaml... [--out DIR] [--controller NAME] [--set KEY=VALUE]... [--params FILE]
//             [--max-output BYTES] [--quiet] [--print-params] [--print-params-doc] [--help] [--version]
// Exit codes: 0 every run completed (reaching the goal or not is in summary.json), 2 bad input,
// 1 internal failure.
#include <unistd.h>

#include <CLI/CLI.hpp>

#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include "cli_parse.hpp"
#ifdef IMAVM_WITH_CONSOLE
#include <csignal>
#include <thread>

#include "console/console_server.hpp"
#include "console/scene_json.hpp"
#include "console/web_dir.hpp"
#include "imavm_sim/robot_model.hpp"
#endif
#include "imavm/version.hpp"
#include "imavm_sim/input_error.hpp"
#include "imavm_sim/runner.hpp"
#include "imavm_sim/scenario.hpp"

namespace {

const char* kAbout =
    "imavm_sim: runs each scenario (one after another) in the ODE simulator and writes DIR/NAME/:\n"
    "  signals.csv    every control tick: poses, velocities, operator intent, delayed command, v_L,\n"
    "                 mode, k_chi, indices, alpha, sigma, forces, follower errors and torques, clearance\n"
    "  summary.json   outcome and figures of the run\n"
    "  scenario.yaml  the resolved scenario (every key with the value used)";
const char* kFooter = "exit codes: 0 completed, 2 bad input (nothing written), 1 internal failure\n";

int usage_error(const std::string& msg) {
  std::fprintf(stderr, "imavm_sim: %s\n(try imavm_sim --help)\n", msg.c_str());
  return 2;
}

#ifdef IMAVM_WITH_CONSOLE
std::atomic<bool> g_stop{false};
extern "C" void on_stop_signal(int) { g_stop.store(true); }

/// The live console: the run paced to the wall clock, every row of its log streamed to the pages;
/// with `web`, the operator's intent is the page's (zero when no page has driven for 0.5 s: a lost
/// page stops the formation).
int run_live(const imavm::sim::Scenario& sc, const std::string& out, imavm::console::ConsoleOptions copt,
             bool web, double pace, bool quiet) {
  copt.web_root = imavm::console::web_dir();
  copt.live = true;
  copt.drivable = web;
  try {
    const imavm::sim::RobotModel robot = imavm::sim::load_robot_model(sc.robot);
    imavm::console::ConsoleServer server(copt);
    server.set_scene(imavm::console::scene_json(sc, robot));
    std::signal(SIGINT, on_stop_signal);
    std::signal(SIGTERM, on_stop_signal);
    std::printf("imavm_sim: console at %s (%s; Ctrl-C ends the run and writes its files)\n",
                server.url().c_str(), web ? "drive from the page" : "the scenario's operator drives");
    std::fflush(stdout);
    if (web) {
      if (!quiet) std::fprintf(stderr, "imavm_sim: waiting for a page that may drive ...\n");
      while (!g_stop.load() && !server.drive().any)
        std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
    imavm::sim::RunOptions opt;
    opt.out_dir = out;
    opt.pace = pace;
    opt.stop = &g_stop;
    opt.row_tap = [&](const std::string& line, bool header) { server.tap(line, header); };
    opt.scan_tap = [&](double t, const double* pts, std::size_t n, const double* links, std::size_t m) {
      server.publish_scan(t, pts, n, links, m);
    };
    if (web)
      opt.intent = [&](double) {
        const auto v = server.held_intent();
        return imavm::sim::V2(v[0], v[1]);
      };
    const auto s = imavm::sim::run_scenario(sc, opt);
    const std::string why = g_stop.load() ? "stopped"
                            : s.success   ? "goal reached"
                                          : "run ended, goal not reached";
    server.publish_end(why);
    if (!quiet && server.dropped() > 0)
      std::fprintf(stderr,
                   "imavm_sim: the console dropped %llu of the lines it was given (a page fell behind)\n",
                   static_cast<unsigned long long>(server.dropped()));
    if (!quiet)
      std::printf("%s: %s, %s at %.1f s, %d collisions -> %s\n", sc.name.c_str(), s.controller.c_str(),
                  why.c_str(), s.success ? s.time_to_goal_s : s.sim_time_s, s.collisions,
                  s.output_dir.c_str());
    std::this_thread::sleep_for(std::chrono::milliseconds(500));  // the pages get the end
  } catch (const imavm::console::ConsoleError& e) {
    std::fprintf(stderr, "imavm_sim: error: %s\n", e.what());
    return 2;
  } catch (const imavm::sim::InputError& e) {
    std::fprintf(stderr, "imavm_sim: error: %s\n", e.what());
    return 2;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "imavm_sim: internal failure in %s: %s\n", sc.name.c_str(), e.what());
    return 1;
  }
  return 0;
}
#endif

}  // namespace

int main(int argc, char** argv) {
  std::vector<std::string> files, sets;
  std::string out = "out", controller, params;
  bool quiet = false, print_params = false, print_params_doc = false, list_stages = false;
  double max_output = 2e9;
  CLI::App app{kAbout, "imavm_sim"};
  app.footer(kFooter);
  app.set_version_flag("--version", std::string("imavm_sim ") + IMAVM_VERSION_STRING);
  app.add_option("scenarios", files, "scenario YAML files (config/scenarios/)");
  app.add_option("--out", out, "output directory (default: out)");
  app.add_option("--controller", controller,
                 std::string("overrides the scenario's 'controller': BASE[-STAGE|+STAGE]..., BASE one of ") +
                     imavm::strategy_names(" | ") + ", STAGE one of " + imavm::stage_names(" | "));
  app.add_option("--set", sets,
                 "override any scenario key, e.g. --set duration=30, --set operator.commands[1].t=20, "
                 "--set params.field.eta=1.5")
      ->allow_extra_args(false);  // one KEY=VALUE per --set: the scenarios follow
  app.add_option("--params", params, "parameter defaults (default: config/params/default.yaml)");
  app.add_option("--max-output", max_output,
                 "refuse a scenario whose log could exceed this many bytes (default 2e9; the bound is "
                 "duration x control rate rows of the scenario's columns)");
  app.add_flag("-q,--quiet", quiet, "no progress output");
  app.add_flag("--print-params", print_params,
               "print every parameter with its built-in default (YAML) and exit");
  app.add_flag("--print-params-doc", print_params_doc,
               "print every parameter as the Markdown tables of docs/parameters.md and exit");
  app.add_flag("--stages", list_stages,
               "print every controller base and every stage (name, where it sits, what it does) and exit");
#ifdef IMAVM_WITH_CONSOLE
  bool console = false;
  std::string device = "model";
  double pace = -1;
  imavm::console::ConsoleOptions copt;
  auto* g = app.add_option_group("console", "the browser console (live, paced to the wall clock)");
  g->add_flag("--console", console, "serve the live console while the run goes on (one scenario, real time)");
  g->add_option("--console-port", copt.port, "its TCP port (default 8080; 0: any free port)")
      ->check(CLI::Range(0, 65535));
  g->add_option(
      "--console-bind", copt.bind,
      "address to listen on (default 127.0.0.1; others are served view-only unless they give the token)");
  g->add_option("--console-token", copt.token, "a token with which a page from another machine may drive");
  g->add_option("--device", device,
                "model: the scenario's operator (default); web: the console's keyboard or gamepad "
                "(the run starts when a page that may drive connects)")
      ->check(CLI::IsMember({"model", "web"}));
  g->add_option("--pace", pace,
                "simulated seconds per wall-clock second (default 1 with --console; 0: unpaced)")
      ->check(CLI::Range(0.0, 1000.0));
#endif
  if (const int rc = imavm::apps::parse_command_line(app, argc, argv, "imavm_sim"); rc >= 0) return rc;
  if (list_stages) {
    for (const imavm::StrategySpec* s : imavm::kStrategyRegistry) {
      std::string stages;
      for (const imavm::StageInfo& st : imavm::kStages)
        if (s->has(st.stage)) stages += (stages.empty() ? "" : ",") + std::string(st.name);
      std::printf("base\t%s\t%s\t%s\n", s->name, stages.empty() ? "-" : stages.c_str(), s->summary);
    }
    for (const imavm::StageInfo& st : imavm::kStages)
      std::printf("stage\t%s\t%s\t%s\n", st.name, st.where, st.summary);
    return 0;
  }
  if (print_params || print_params_doc) {
    std::fputs((print_params ? imavm::sim::default_params_yaml() : imavm::sim::params_markdown()).c_str(),
               stdout);
    return 0;
  }
  if (!(max_output > 0) || !std::isfinite(max_output))
    return usage_error("--max-output " + imavm::sim::format_number(max_output) +
                       " is out of range (allowed: a number of bytes > 0)");
  if (files.empty()) return usage_error("no scenario given");
  if (!controller.empty()) {
    std::string why;
    if (!imavm::parse_strategy(controller, &why)) return usage_error("--controller: " + why);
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
                   imavm::sim::signals_columns(1 + sc.follower_offsets.size(), sc.movers.size()), max_output);
      return 2;
    }
  }
#ifdef IMAVM_WITH_CONSOLE
  if (device == "web" && !console) return usage_error("--device web needs --console");
  if (console) {
    if (scenarios.size() != 1) return usage_error("--console runs one scenario");
    return run_live(scenarios.front(), out, copt, device == "web", pace < 0 ? 1.0 : pace, quiet);
  }
#endif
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
                     sc.duration, sc.controller.name);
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
