// The OSMesa renderer draws the robots where the log says they are: pixels read back from the
// top-down image at each robot's logged position have the robot's colour; an empty spot does not.
#include <gtest/gtest.h>

#include <unistd.h>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "imavm_sim/renderer.hpp"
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
        Case{(out / "none").string(), "scenario.yaml"}}) {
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
  fs::remove_all(out);
}
