// The OSMesa renderer draws the robots where the log says they are: pixels read back from the
// top-down image at each robot's logged position have the robot's colour; an empty spot does not.
#include <gtest/gtest.h>

#include <unistd.h>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <random>
#include <sstream>

#include "imavm_sim/renderer.hpp"
#include "imavm_sim/robot_model.hpp"
#include "imavm_sim/runner.hpp"
#include "imavm_sim/scenario.hpp"
#include "test_files.hpp"

namespace fs = std::filesystem;
using namespace imavm::sim;

TEST(Renderer, RobotsAreDrawnWhereTheLogSaysTheyAre) {
  const std::string src = IMAVM_TEST_SOURCE_DIR;
  const fs::path out = fs::temp_directory_path() / ("imavm_render_test_" + std::to_string(::getpid()));
  fs::remove_all(out);
  const Scenario sc = load_scenario(src + "/config/scenarios/corridor.yaml", {"duration=8"},
                                    src + "/config/params/default.yaml");
  RunOptions opt;
  opt.out_dir = out.string();
  run_scenario(sc, opt);
  const auto frames = load_frames((out / "corridor").string());
  ASSERT_EQ(frames.size(), 160u);  // 8 s at 20 Hz
  ASSERT_EQ(frames.back().poses.size(), 3u);
  Renderer r(640, 400);
  for (std::size_t k : {std::size_t(40), frames.size() - 1}) {
    const auto& f = frames[k];
    const auto& img = r.render(sc, f, View::top);
    ASSERT_EQ(img.size(), 640u * 400u * 4u);
    for (std::size_t i = 0; i < f.poses.size(); ++i) {
      const auto px = r.to_pixel(f.poses[i].head<2>());
      ASSERT_GE(px[0], 0);
      ASSERT_LT(px[0], 640);
      ASSERT_GE(px[1], 0);
      ASSERT_LT(px[1], 400);
      const std::size_t o = (std::size_t(px[1]) * 640 + std::size_t(px[0])) * 4;
      const auto c = robot_color(i);
      for (int ch = 0; ch < 3; ++ch)
        EXPECT_NEAR(int(img[o + std::size_t(ch)]), int(c[std::size_t(ch)]), 3)
            << "robot " << i << " t " << f.t;
    }
    // 1.5 m to the side of the leader there is no robot
    const auto empty = r.to_pixel(f.poses[0].head<2>() + V2(0.0, 1.6));
    const std::size_t o = (std::size_t(empty[1]) * 640 + std::size_t(empty[0])) * 4;
    EXPECT_FALSE(img[o] == robot_color(0)[0] && img[o + 1] == robot_color(0)[1] &&
                 img[o + 2] == robot_color(0)[2]);
  }
  // the perspective view draws something other than background, and PNGs are written
  const auto& p = r.render(sc, frames.back(), View::perspective);
  std::size_t drawn = 0;
  for (std::size_t i = 0; i < p.size(); i += 4) drawn += p[i] < 200;
  EXPECT_GT(drawn, 500u);
  r.write_png((out / "p.png").string());
  EXPECT_GT(fs::file_size(out / "p.png"), 1000u);
  std::ifstream png(out / "p.png", std::ios::binary);
  char sig[8];
  png.read(sig, 8);
  EXPECT_EQ(std::string(sig + 1, 3), "PNG");
  fs::remove_all(out);
}

// The robots are drawn as the URDF's footprint: a robot whose collision box is twice as long
// covers the pixel 0.4 m ahead of its centre, which the shipped 0.5 m box leaves as background.
TEST(Renderer, RobotsAreDrawnWithTheUrdfsFootprint) {
  const std::string src = IMAVM_TEST_SOURCE_DIR;
  const fs::path out = fs::temp_directory_path() / ("imavm_render_fp_" + std::to_string(::getpid()));
  fs::remove_all(out);
  fs::create_directories(out);
  std::ifstream in(src + "/urdf/mecanum.urdf");
  std::stringstream urdf;
  urdf << in.rdbuf();
  std::string text = urdf.str();
  const std::string box = "<box size=\"0.50 0.40 0.20\"/>";
  ASSERT_NE(text.find(box), std::string::npos);
  text.replace(text.find(box), box.size(), "<box size=\"1.00 0.40 0.20\"/>");
  std::ofstream(out / "long.urdf") << text;
  Scenario sc = load_scenario(src + "/config/scenarios/corridor.yaml", {"duration=1"},
                              src + "/config/params/default.yaml");
  RunOptions opt;
  opt.out_dir = out.string();
  run_scenario(sc, opt);
  const auto frames = load_frames((out / "corridor").string());
  ASSERT_FALSE(frames.empty());
  const auto& f = frames.back();
  const double th = f.poses[0](2);
  const V2 ahead = f.poses[0].head<2>() + 0.4 * V2(std::cos(th), std::sin(th));
  auto leader_at = [&](const std::string& robot) {
    sc.robot = robot;
    Renderer r(640, 400);
    const auto& img = r.render(sc, f, View::top);
    const auto px = r.to_pixel(ahead);
    const std::size_t o = (std::size_t(px[1]) * 640 + std::size_t(px[0])) * 4;
    const auto c = robot_color(0);
    return std::abs(int(img[o]) - c[0]) <= 3 && std::abs(int(img[o + 1]) - c[1]) <= 3 &&
           std::abs(int(img[o + 2]) - c[2]) <= 3;
  };
  EXPECT_FALSE(leader_at(src + "/urdf/mecanum.urdf"));
  EXPECT_TRUE(leader_at((out / "long.urdf").string()));
  fs::remove_all(out);
}

// imavm_render's command line: a run is required, every value is checked with the allowed range
// named, exit 2 and nothing written on bad input; a good one writes the snapshot it names.
TEST(Renderer, CommandLineChecksItsInputAndRendersARun) {
  const std::string src = IMAVM_TEST_SOURCE_DIR;
  const fs::path out = fs::temp_directory_path() / ("imavm_render_cli_" + std::to_string(::getpid()));
  fs::remove_all(out);
  const Scenario sc = load_scenario(src + "/config/scenarios/corridor.yaml", {"duration=1"},
                                    src + "/config/params/default.yaml");
  RunOptions opt;
  opt.out_dir = out.string();
  run_scenario(sc, opt);
  const std::string run = (out / "corridor").string();
  const std::string exe = IMAVM_RENDER_EXE;
  struct Case {
    std::string args, message;
  };
  for (const Case& c :
       {Case{"", "run is required"}, Case{run + " --view sideways", "--view: sideways not in {"},
        Case{run + " --size 10x10", "--size: '10x10' is out of range (allowed: WxH from 16x16"},
        Case{run + " --every -1", "--every: Value -1 not in range"},
        Case{run + " --frobnicate", "The following argument was not expected: --frobnicate"},
        Case{(out / "none").string(), "scenario.yaml"},
        Case{run + " --mp4 " + (out / "v.mp4").string(), "--mp4 needs one view"},
        Case{run + " --mp4 " + (out / "v.mp4").string() + " --view top --size 65x48", "must be even"}}) {
    const imavm::test::Proc p = imavm::test::sh(exe + " " + c.args);
    EXPECT_EQ(p.code, 2) << c.args << ": " << p.out;
    EXPECT_NE(p.out.find(c.message), std::string::npos) << c.args << ": got\n" << p.out;
    EXPECT_FALSE(fs::exists(fs::path(run) / "snapshots")) << c.args;
  }
  const imavm::test::Proc ok = imavm::test::sh(exe + " " + run + " --view top --size 64x48");
  ASSERT_EQ(ok.code, 0) << ok.out;
  // the path it prints (stdout and stderr are merged: a sanitizer's report may come first)
  std::istringstream lines(ok.out);
  int written = 0;
  for (std::string l; std::getline(lines, l);)
    if (l.size() > 4 && l.compare(l.size() - 4, 4, ".png") == 0) {
      EXPECT_TRUE(fs::exists(l)) << l;
      ++written;
    }
  EXPECT_EQ(written, 1) << ok.out;
  EXPECT_FALSE(fs::exists(out / "v.mp4"));
  // a video: every 5th of the 1 s run's 20 control ticks, H.264 at the size asked
  const std::string mp4 = (out / "v.mp4").string();
  const imavm::test::Proc vid =
      imavm::test::sh(exe + " " + run + " --view top --every 5 --size 64x48 --mp4 " + mp4);
  ASSERT_EQ(vid.code, 0) << vid.out;
  const imavm::test::Proc probe = imavm::test::sh(
      "ffprobe -v error -count_frames -select_streams v:0 -show_entries "
      "stream=codec_name,width,height,nb_read_frames "
      "-of csv=p=0 " +
      mp4);
  EXPECT_EQ(probe.out, "h264,64,48,4\n") << probe.out;
  EXPECT_FALSE(fs::exists(mp4 + ".tmp.mp4"));
  fs::remove_all(out);
}

namespace {
/// A short run of a shipped scenario, its frames.
std::vector<Frame> short_run(const std::string& name, const fs::path& out, Scenario& sc, double duration) {
  const std::string src = IMAVM_TEST_SOURCE_DIR;
  sc = load_scenario(src + "/config/scenarios/" + name + ".yaml", {"duration=" + std::to_string(duration)},
                     src + "/config/params/default.yaml");
  RunOptions opt;
  opt.out_dir = out.string();
  run_scenario(sc, opt);
  return load_frames((out / sc.name).string());
}
}  // namespace

// Framed on the scene: at imavm_render's default size (its aspect following the scene's), in both
// views the drawn scene spans at least 70 % of the frame's width, for every kind of shipped world
// (paper courses, walkers, both site maps, the 51-robot grid).
TEST(Renderer, TheSceneFillsTheFrameInBothViews) {
  const fs::path out = fs::temp_directory_path() / ("imavm_render_fill_" + std::to_string(::getpid()));
  fs::remove_all(out);
  for (const char* name :
       {"corridor", "u_trap", "comprehensive", "walkers", "office", "warehouse", "fifty"}) {
    Scenario sc;
    const auto frames = short_run(name, out, sc, 2.0);
    ASSERT_FALSE(frames.empty()) << name;
    const auto size = fitted_size(scene_extent(sc, frames), 640);  // imavm_render's default, 640 wide
    Renderer r(size[0], size[1]);
    r.frame_on(sc, frames);
    for (View v : {View::top, View::perspective}) {
      r.render(sc, frames.back(), v);
      const auto cols = r.drawn_columns();
      const double fill = double(cols[1] - cols[0] + 1) / double(size[0]);
      EXPECT_GE(fill, 0.7) << name << (v == View::top ? " top" : " perspective") << ": columns " << cols[0]
                           << ".." << cols[1];
    }
  }
  fs::remove_all(out);
}

// Robots are drawn from the URDF: seen from above, the chassis in the robot's colour and a wheel
// (dark) at each of the four wheel positions (l_x, l_y of Eq. (4)) of every robot.
TEST(Renderer, EachRobotIsItsChassisOnFourWheels) {
  const fs::path out = fs::temp_directory_path() / ("imavm_render_wheels_" + std::to_string(::getpid()));
  fs::remove_all(out);
  Scenario sc;
  const auto frames = short_run("corridor", out, sc, 4.0);
  Renderer r(1600, 1000);
  const auto& img = r.render(sc, frames.back(), View::top);
  const RobotModel rm = load_robot_model(sc.robot);
  const double lx = rm.params.l_x, ly = rm.params.l_y;
  auto pixel = [&](const V2& p) {
    const auto px = r.to_pixel(p);
    const std::size_t o = (std::size_t(px[1]) * 1600 + std::size_t(px[0])) * 4;
    return std::array<int, 3>{img[o], img[o + 1], img[o + 2]};
  };
  for (std::size_t i = 0; i < frames.back().poses.size(); ++i) {
    const auto& q = frames.back().poses[i];
    const double c = std::cos(q(2)), s = std::sin(q(2));
    for (double sx : {1.0, -1.0})
      for (double sy : {1.0, -1.0}) {
        const V2 w(q(0) + c * sx * lx - s * sy * ly, q(1) + s * sx * lx + c * sy * ly);
        const auto p = pixel(w);
        EXPECT_LT(p[0] + p[1] + p[2], 3 * 60) << "robot " << i << " wheel " << sx << "," << sy;
      }
    // between the wheels, on the chassis, the robot's colour
    const auto body = pixel(q.head<2>() - 0.1 * V2(c, s));
    const auto col = robot_color(i);
    for (int ch = 0; ch < 3; ++ch) EXPECT_NEAR(body[ch], col[ch], 3) << "robot " << i;
  }
  fs::remove_all(out);
}

// The drawn LiDAR beams end on the first surface along each ray: 200 seeded poses in the
// comprehensive course, 90 beams each; a beam's end short of the range lies on a surface (within
// 3 mm), and no point of the ray before it (every 1 cm) is inside an obstacle.
TEST(Renderer, TheDrawnBeamsEndOnTheFirstSurface) {
  const std::string src = IMAVM_TEST_SOURCE_DIR;
  const Scenario sc =
      load_scenario(src + "/config/scenarios/comprehensive.yaml", {}, src + "/config/params/default.yaml");
  std::mt19937_64 rng(35);
  std::uniform_real_distribution<double> ux(-2.0, 26.0), uy(-5.0, 5.0), ut(-M_PI, M_PI);
  int hits = 0, poses = 0;
  while (poses < 200) {
    const imavm::Vec3<double> q(ux(rng), uy(rng), ut(rng));
    double d0 = 1e9;
    for (const auto& o : sc.obstacles) d0 = std::min(d0, obstacle_distance(o, q.head<2>()));
    if (d0 < 0.05) continue;  // a pose inside or on an obstacle is no LiDAR's
    ++poses;
    const auto ends = scan_ends(sc, q, {}, 90, 5.0);
    ASSERT_EQ(ends.size(), 90u);
    for (const V2& e : ends) {
      const double len = (e - q.head<2>()).norm();
      double d = 1e9;
      for (const auto& o : sc.obstacles) d = std::min(d, obstacle_distance(o, e));
      if (len < 5.0 - 1e-9) {
        ++hits;
        EXPECT_LT(std::abs(d), 3e-3) << "a beam ended off any surface";
      }
      const V2 u = (e - q.head<2>()) / std::max(len, 1e-12);
      for (double t = 0.0; t < len - 1e-2; t += 1e-2) {
        double dt = 1e9;
        for (const auto& o : sc.obstacles) dt = std::min(dt, obstacle_distance(o, q.head<2>() + t * u));
        ASSERT_GT(dt, 0.0) << "a beam passed through an obstacle";
      }
    }
  }
  EXPECT_GT(hits, 200 * 90 / 10);  // not vacuous: at least a tenth of the beams meet a surface
}
