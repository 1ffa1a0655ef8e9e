// imavm_view: serves a run directory (of imavm_sim, imavm_slave or a campaign's worst/) to the
// browser console as a replay: the scene, a timeline with play/pause and speed, the same panels as
// the live console.
//   imavm_view RUN_DIR [--port P] [--bind ADDR] [--help] [--version]
// Exit codes: 0 stopped by SIGINT/SIGTERM, 2 bad input (not a run directory, a port in use), 1 failure.
#include <CLI/CLI.hpp>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string>

#include "cli_parse.hpp"
#include "console/console_server.hpp"
#include "console/scene_json.hpp"
#include "console/web_dir.hpp"
#include "imavm/version.hpp"
#include "imavm_sim/input_error.hpp"
#include "imavm_sim/robot_model.hpp"
#include "imavm_sim/scenario.hpp"

namespace fs = std::filesystem;

int main(int argc, char** argv) {
  std::string run;
  imavm::console::ConsoleOptions opt;
  opt.live = false;
  CLI::App app{"imavm_view: serves a run directory to the browser console as a replay", "imavm_view"};
  app.footer("exit codes: 0 stopped (Ctrl-C), 2 bad input, 1 failure\n");
  app.set_version_flag("--version", std::string("imavm_view ") + IMAVM_VERSION_STRING);
  app.add_option("run", run, "a run directory (DIR/NAME with signals.csv and scenario.yaml)")->required();
  app.add_option("--port", opt.port, "TCP port (default 8080; 0: any free port)")
      ->check(CLI::Range(0, 65535));
  app.add_option("--bind", opt.bind, "address to listen on (default 127.0.0.1, this machine only)");
  if (const int rc = imavm::apps::parse_command_line(app, argc, argv, "imavm_view"); rc >= 0) return rc;
  opt.web_root = imavm::console::web_dir();
  try {
    for (const char* f : {"signals.csv", "scenario.yaml"})
      if (!fs::is_regular_file(fs::path(run) / f))
        throw imavm::sim::InputError(run + ": not a run directory (no " + f + ")");
    const imavm::sim::Scenario sc =
        imavm::sim::load_scenario((fs::path(run) / "scenario.yaml").string(), {},
                                  imavm::sim::data_dir() + "/config/params/default.yaml");
    const imavm::sim::RobotModel robot = imavm::sim::load_robot_model(sc.robot);
    imavm::console::block_stop_signals();
    imavm::console::ConsoleServer server(opt);
    server.set_scene(imavm::console::scene_json(sc, robot));
    server.add_file("signals.csv", (fs::path(run) / "signals.csv").string());
    if (fs::is_regular_file(fs::path(run) / "summary.json"))
      server.add_file("summary.json", (fs::path(run) / "summary.json").string());
    std::printf("imavm_view: %s at %s (Ctrl-C to stop)\n", run.c_str(), server.url().c_str());
    std::fflush(stdout);
    imavm::console::wait_for_stop();
  } catch (const imavm::sim::InputError& e) {
    std::fprintf(stderr, "imavm_view: error: %s\n", e.what());
    return 2;
  } catch (const imavm::console::ConsoleError& e) {
    std::fprintf(stderr, "imavm_view: error: %s\n", e.what());
    return 2;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "imavm_view: failure: %s\n", e.what());
    return 1;
  }
  return 0;
}
