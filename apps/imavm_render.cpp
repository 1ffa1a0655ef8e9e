// imavm_render: snapshots of an imavm_sim run, rendered headless with OSMesa.
//   imavm_render RUN_DIR [--t SECONDS]... [--every N] [--view top|perspective|both] [--size WxH]
// Writes RUN_DIR/snapshots/VIEW_tSSS.S.png (the last instant when no --t is given; --every N renders
// every N-th control tick as a frame sequence). Exit 0, 2 on bad input, 1 on a rendering failure.
#include <cstdio>
#include <filesystem>
#include <string>
#include <vector>

#include "imavm_sim/input_error.hpp"
#include "imavm_sim/renderer.hpp"
#include "imavm_sim/scenario.hpp"

namespace fs = std::filesystem;

int main(int argc, char** argv) {
  std::string run, view = "both";
  std::vector<double> times;
  int every = 0, w = 1200, h = 800;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto next = [&]() -> std::string {
      if (i + 1 >= argc) {
        std::fprintf(stderr, "imavm_render: %s needs a value\n", a.c_str());
        std::exit(2);
      }
      return argv[++i];
    };
    try {
      if (a == "--help" || a == "-h") {
        std::puts(
            "usage: imavm_render RUN_DIR [--t SECONDS]... [--every N] [--view top|perspective|both] [--size "
            "WxH]");
        return 0;
      } else if (a == "--t") {
        times.push_back(std::stod(next()));
      } else if (a == "--every") {
        every = std::stoi(next());
      } else if (a == "--view") {
        view = next();
      } else if (a == "--size") {
        const std::string s = next();
        const auto x = s.find('x');
        if (x == std::string::npos) throw std::invalid_argument(s);
        w = std::stoi(s.substr(0, x));
        h = std::stoi(s.substr(x + 1));
      } else if (!a.empty() && a[0] == '-') {
        std::fprintf(stderr, "imavm_render: unknown option '%s'\n", a.c_str());
        return 2;
      } else {
        run = a;
      }
    } catch (const std::exception&) {
      std::fprintf(stderr, "imavm_render: bad value for %s\n", a.c_str());
      return 2;
    }
  }
  if (run.empty() || (view != "top" && view != "perspective" && view != "both") || w < 16 || h < 16 ||
      w > 8192 || h > 8192 || every < 0) {
    std::fprintf(
        stderr,
        "imavm_render: give a run directory; --view top|perspective|both; --size from 16x16 to 8192x8192\n");
    return 2;
  }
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
