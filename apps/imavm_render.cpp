// imavm_render: snapshots and videos of an imavm_sim run, rendered headless with OSMesa.
//   imavm_render RUN_DIR [--t SECONDS]... [--every N] [--view top|perspective|both] [--size WxH]
//                [--mp4 FILE [--fps F]] [--help]
// Writes RUN_DIR/snapshots/VIEW_tSSS.S.png (the last instant when no --t is given; --every N renders
// every N-th control tick as a frame sequence); with --mp4, one view's frames as an H.264 video
// through ffmpeg instead. Every image of a run shares one framing: the world and the robots' whole
// paths. Exit 0, 2 on bad input, 1 on a rendering failure.
#include <CLI/CLI.hpp>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <string>
#include <vector>

#include "cli_parse.hpp"
#include "imavm_sim/input_error.hpp"
#include "imavm_sim/renderer.hpp"
#include "imavm_sim/scenario.hpp"

namespace fs = std::filesystem;

namespace {

/// Pipes every N-th frame's RGBA to ffmpeg (H.264, yuv420p) into FILE.tmp, renamed to FILE when
/// ffmpeg succeeded: nothing half-written is left under FILE's name.
int write_mp4(imavm::sim::Renderer& r, const imavm::sim::Scenario& sc,
              const std::vector<imavm::sim::Frame>& frames, int every, const std::string& view,
              const std::string& out, double fps) {
  if (fps <= 0) fps = sc.control_rate / every;
  const std::string tmp = out + ".tmp.mp4";
  char cmd[1024];
  std::snprintf(cmd, sizeof cmd,
                "ffmpeg -loglevel error -y -f rawvideo -pix_fmt rgba -s %dx%d -r %.6g -i - -c:v libx264 "
                "-pix_fmt yuv420p -crf 20 -movflags +faststart '%s'",
                r.width(), r.height(), fps, tmp.c_str());
  FILE* p = popen(cmd, "w");
  if (!p) {
    std::fprintf(stderr, "imavm_render: failure: cannot start ffmpeg\n");
    return 1;
  }
  std::size_t n = 0;
  bool ok = true;
  for (std::size_t k = 0; k < frames.size() && ok; k += std::size_t(every), ++n) {
    const auto& img =
        r.render(sc, frames[k], view == "top" ? imavm::sim::View::top : imavm::sim::View::perspective);
    ok = std::fwrite(img.data(), 1, img.size(), p) == img.size();
  }
  const int rc = pclose(p);
  std::error_code ec;
  if (!ok || rc != 0) {
    fs::remove(tmp, ec);
    std::fprintf(stderr, "imavm_render: failure: ffmpeg failed writing %s\n", out.c_str());
    return 1;
  }
  fs::rename(tmp, out, ec);
  if (ec) {
    std::fprintf(stderr, "imavm_render: failure: cannot move %s to %s: %s\n", tmp.c_str(), out.c_str(),
                 ec.message().c_str());
    return 1;
  }
  std::printf("%s\n", out.c_str());
  std::fprintf(stderr, "imavm_render: %zu frames at %.3g fps -> %s\n", n, fps, out.c_str());
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  std::string run, view = "both", size = "1200x800";
  std::vector<double> times;
  int every = 0, w = 1200, h = 800;
  std::string mp4;
  double fps = 0;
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
  bool sized = false;
  app.add_option("--size", size,
                 "image size WxH, from 16x16 to 8192x8192 (default: 1200 wide, the height following the "
                 "scene's aspect)")
      ->check(CLI::Validator(
          [&](std::string& s) -> std::string {
            int a = 0, b = 0;
            char x = 0, rest = 0;
            if (std::sscanf(s.c_str(), "%d%c%d%c", &a, &x, &b, &rest) != 3 || x != 'x' || a < 16 || b < 16 ||
                a > 8192 || b > 8192)
              return "'" + s + "' is out of range (allowed: WxH from 16x16 to 8192x8192)";
            w = a;
            h = b;
            sized = true;
            return std::string();
          },
          "WxH"));
  app.add_option("--mp4", mp4,
                 "write the frames (every --every N-th control tick, default every one) of one --view as an "
                 "H.264 MP4 to FILE (ffmpeg), instead of PNGs");
  app.add_option("--fps", fps, "the video's frame rate (default: real time, the control rate / N)")
      ->check(CLI::Range(1.0, 240.0));
  if (const int rc = imavm::apps::parse_command_line(app, argc, argv, "imavm_render"); rc >= 0) return rc;
  if (!mp4.empty()) {
    if (view == "both") {
      std::fprintf(stderr, "imavm_render: --mp4 needs one view (--view top or --view perspective)\n");
      return 2;
    }
    if (w % 2 || h % 2) {
      std::fprintf(stderr, "imavm_render: --mp4: --size %dx%d must be even in both (H.264, yuv420p)\n", w, h);
      return 2;
    }
    if (std::system("command -v ffmpeg >/dev/null 2>&1") != 0) {
      std::fprintf(stderr,
                   "imavm_render: --mp4: ffmpeg is not installed (scripts/bootstrap.sh plots installs it)\n");
      return 2;
    }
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
    if (!sized) {  // the image's aspect follows the scene's
      const auto fit = imavm::sim::fitted_size(imavm::sim::scene_extent(sc, frames), 1200);
      w = fit[0];
      h = fit[1];
    }
    imavm::sim::Renderer r(w, h);
    r.frame_on(sc, frames);  // one framing for every image of the run
    if (!mp4.empty()) return write_mp4(r, sc, frames, std::max(every, 1), view, mp4, fps);
    fs::create_directories(fs::path(run) / "snapshots");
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
