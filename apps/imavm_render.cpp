// imavm_render: snapshots of an imavm_sim run, rendered headless with OSMesa.
//   imavm_render RUN_DIR [--t SECONDS]... [--every N] [--view top|perspective|both] [--size WxH] [--help]
// Writes RUN_DIR/snapshots/VIEW_tSSS.S.png (the last instant when no --t is given; --every N renders
// every N-th control tick as a frame sequence). Exit 0, 2 on bad input, 1 on a rendering failure.
#include <CLI/CLI.hpp>
#include <cstdio>
#include <filesystem>
#include <string>
#include <vector>

#include "cli_parse.hpp"
#include "imavm_sim/input_error.hpp"
#include "imavm_sim/renderer.hpp"
#include "imavm_sim/scenario.hpp"

namespace fs = std::filesystem;

int main(int argc, char** argv) {
  std::string run, view = "both", size = "1200x800";
  std::vector<double> times;
  int every = 0, w = 1200, h = 800;
  CLI::App app{
      "imavm_render: snapshots of an imavm_sim run, rendered headless (OSMesa), to RUN_DIR/snapshots/",
      "imavm_render"};
  app.footer("exit codes: 0 written, 2 bad input, 1 rendering failure\n");
  app.add_option("run", run, "a run directory of imavm_sim (DIR/NAME)")->required();
  app.add_option("--t", times, "render the instant nearest to SECONDS (repeatable; default: the last)")
      ->allow_extra_args(false);
  app.add_option("--every", every, "render every N-th control tick as a frame sequence")
      ->check(CLI::Range(0, 1000000));
  app.add_option("--view", view, "top | perspective | both (default both)")
      ->check(CLI::IsMember({"top", "perspective", "both"}));
  app.add_option("--size", size, "image size WxH, from 16x16 to 8192x8192 (default 1200x800)")
      ->check(CLI::Validator(
          [&](std::string& s) -> std::string {
            int a = 0, b = 0;
            char x = 0, rest = 0;
            if (std::sscanf(s.c_str(), "%d%c%d%c", &a, &x, &b, &rest) != 3 || x != 'x' || a < 16 || b < 16 ||
                a > 8192 || b > 8192)
              return "'" + s + "' is out of range (allowed: WxH from 16x16 to 8192x8192)";
            w = a;
            h = b;
            return std::string();
          },
          "WxH"));
  if (const int rc = imavm::apps::parse_command_line(app, argc, argv, "imavm_render"); rc >= 0) return rc;
  try {
    const imavm::sim::Scenario sc = imavm::sim::load_scenario(
        run + "/scenario.yaml", {}, imavm::sim::data_dir() + "/config/params/default.yaml");
    const auto frames = imavm::sim::load_frames(run);
    if (frames.empty()) throw imavm::sim::InputError(run + "/signals.csv: no rows");
    std::vector<std::size_t> pick;
    if (every > 0) {
      for (std::size_t k = 0; k < frames.size(); k += std::size_t(every)) pick.push_back(k);
    } else if (times.empty()) {
      pick.push_back(frames.size() - 1);
    } else {
      for (double t : times) {
        std::size_t best = 0;
        for (std::size_t k = 0; k < frames.size(); ++k)
          if (std::abs(frames[k].t - t) < std::abs(frames[best].t - t)) best = k;
        pick.push_back(best);
      }
    }
    fs::create_directories(fs::path(run) / "snapshots");
    imavm::sim::Renderer r(w, h);
    for (std::size_t k : pick) {
      for (const std::string v : {"top", "perspective"}) {
        if (view != "both" && view != v) continue;
        r.render(sc, frames[k], v == "top" ? imavm::sim::View::top : imavm::sim::View::perspective);
        char name[64];
        std::snprintf(name, sizeof name, "%s_t%06.1f.png", v.c_str(), frames[k].t);
        const std::string path = (fs::path(run) / "snapshots" / name).string();
        r.write_png(path);
        std::puts(path.c_str());
      }
    }
  } catch (const imavm::sim::InputError& e) {
    std::fprintf(stderr, "imavm_render: error: %s\n", e.what());
    return 2;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "imavm_render: failure: %s\n", e.what());
    return 1;
  }
  return 0;
}
