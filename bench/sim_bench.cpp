// Real-time factor of the simulator and the cost of everything beyond ODE stepping.
//   build/release/bench/imavm_bench_sim [SCENARIO.yaml]     (default: config/scenarios/corridor.yaml)
// Prints, each the median of 5 runs measured in this one process:
//   full run with logging (the imavm_sim path), full run without writing files, and a bare ODE loop
//   of the same world and robots (collisions + dWorldQuickStep with constant wheel torques), and
//   their ratio.
// Then the scaling table: the same 3-robot formation driving 10 s down an open lane, with 0, 100,
// 1000, 2000 and 10 000 small cylinders placed more than 15 m from the lane (out of the 5 m LiDAR's
// range), each run's real-time factor and its ratio to the empty world's (target: 2000 far
// obstacles >= 0.8x), median of 3 runs; then maps of 400 x 400 to 2000 x 2000 cells (target: the
// 400 x 400 map, 20 x 20 m, >= 50x real time).
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <random>
#include <string>
#include <vector>

#include "imavm_sim/occupancy_map.hpp"
#include "imavm_sim/physics_world.hpp"
#include "imavm_sim/robot_model.hpp"
#include "imavm_sim/runner.hpp"
#include "imavm_sim/scenario.hpp"

using namespace imavm::sim;
using clk = std::chrono::steady_clock;

static double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v[v.size() / 2];
}

/// The real-time factor of a run without files, median of 3.
static double real_time_factor(const Scenario& sc) {
  std::vector<double> wall;
  double simulated = 0;
  for (int rep = 0; rep < 3; ++rep) {
    RunOptions o;
    o.write = false;
    const auto t0 = clk::now();
    simulated = run_scenario(sc, o).sim_time_s;
    wall.push_back(std::chrono::duration<double>(clk::now() - t0).count());
  }
  return simulated / median(wall);
}

int main(int argc, char** argv) {
  const std::string src = IMAVM_BENCH_SOURCE_DIR;
  const std::string file = argc > 1 ? argv[1] : src + "/config/scenarios/corridor.yaml";
  Scenario sc = load_scenario(file, {"goal.radius=0.01"},
                              src + "/config/params/default.yaml");  // run the full duration
  const RobotModel model = load_robot_model(sc.robot);
  const std::string tmp = (std::filesystem::temp_directory_path() / "imavm_bench_sim").string();
  std::vector<double> full, nolog, bare;
  double sim_time = 0;
  for (int rep = 0; rep < 5; ++rep) {
    RunOptions o;
    o.out_dir = tmp;
    auto t0 = clk::now();
    const RunSummary s = run_scenario(sc, o);
    full.push_back(std::chrono::duration<double>(clk::now() - t0).count());
    sim_time = s.sim_time_s;
    o.write = false;
    t0 = clk::now();
    run_scenario(sc, o);
    nolog.push_back(std::chrono::duration<double>(clk::now() - t0).count());
    // bare ODE loop: same world, same robots, same number of physics steps
    t0 = clk::now();
    {
      PhysicsWorld w(sc, model, PlantSpec{});
      w.add_robot(sc.leader_pose);
      for (const auto& off : sc.follower_offsets) {
        imavm::Pose2<double> p;
        p.p_W = imavm::desired_position(sc.leader_pose.p_W, sc.leader_pose.theta, 1.0, off);
        w.add_robot(p);
      }
      const long steps = long(sim_time * sc.physics_rate);
      const V4 tau = V4::Constant(0.2);
      for (long k = 0; k < steps; ++k) {
        for (std::size_t i = 0; i < w.robot_count(); ++i) w.apply(i, tau, V3::Zero());
        w.step(1.0 / sc.physics_rate);
      }
    }
    bare.push_back(std::chrono::duration<double>(clk::now() - t0).count());
  }
  std::filesystem::remove_all(tmp);
  const double f = median(full), n = median(nolog), b = median(bare);
  std::printf("scenario %s: %zu robots, %.0f s simulated at %.0f Hz physics, %d LiDAR beams\n",
              sc.name.c_str(), 1 + sc.follower_offsets.size(), sim_time, sc.physics_rate, sc.lidar_beams);
  std::printf("full run (with logging):   %8.3f s wall  real-time factor %6.1fx\n", f, sim_time / f);
  std::printf("full run (no files):       %8.3f s wall  real-time factor %6.1fx\n", n, sim_time / n);
  std::printf("bare ODE loop, same world: %8.3f s wall  real-time factor %6.1fx\n", b, sim_time / b);
  std::printf("full / bare ODE:           %8.2fx\n", f / b);

  // scaling with obstacles out of range
  Scenario lane = load_scenario(src + "/config/scenarios/corridor.yaml",
                                {"duration=10", "goal.radius=0.01", "world.obstacles=[]"},
                                src + "/config/params/default.yaml");
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  std::printf("\nfar obstacles (> 15 m from the lane, 5 m LiDAR), 3 robots, 10 s, no files:\n");
  std::printf("%10s %12s %10s\n", "obstacles", "real-time", "vs empty");
  double empty_rtf = 0;
  for (const long count : {0L, 100L, 1000L, 2000L, 10000L}) {
    Scenario sc_n = lane;
    sc_n.obstacles.clear();
    for (long k = 0; k < count; ++k) {
      Obstacle o;
      o.type = Obstacle::Type::cylinder;
      o.radius = 0.1 + 0.2 * u(rng);
      // a ring 15..115 m from the lane's start, never within 15 m of the 10 s drive
      const double a = 2 * 3.14159265358979 * u(rng), r = 20.0 + 100.0 * u(rng);
      o.center = V2(r * std::cos(a), r * std::sin(a));
      if (std::abs(o.center.y()) < 16.0 && o.center.x() > -16.0 && o.center.x() < 26.0) o.center.y() += 40.0;
      sc_n.obstacles.push_back(o);
    }
    const double rtf = real_time_factor(sc_n);
    if (count == 0) empty_rtf = rtf;
    std::printf("%10ld %11.1fx %9.2fx\n", count, rtf, rtf / empty_rtf);
  }

  // maps: an office-like floor of rooms (walls 0.15 m, doors 1 m) at 0.05 m cells, the formation
  // driving 10 s down its central corridor
  std::printf("\nmaps (0.05 m cells, rooms off a central corridor), 3 robots, 10 s, no files:\n");
  std::printf("%12s %8s %12s %10s\n", "cells", "boxes", "real-time", "vs empty");
  for (const long side : {400L, 1000L, 2000L}) {
    OccupancyMap m;
    m.resolution = 0.05;
    m.width = m.height = side;
    m.origin = V2(-10.0, -0.5 * 0.05 * double(side));
    m.occupied.assign(std::size_t(side * side), 0);
    const long wall = 3, room = 120, mid = side / 2;  // 6 m rooms
    for (long r = 0; r < side; ++r)
      for (long c = 0; c < side; ++c) {
        const bool corridor = std::abs(r - mid) < 24;  // 2.4 m
        const bool hwall = std::abs(r - mid) >= 24 && std::abs(r - mid) < 24 + wall;
        const bool vwall = !corridor && c % room < wall;
        const bool door = hwall && (c % room) > 40 && (c % room) < 60;
        const bool edge = r < wall || c < wall || r >= side - wall || c >= side - wall;
        m.occupied[std::size_t(r * side + c)] = (edge || ((hwall || vwall) && !door)) ? 1 : 0;
      }
    Scenario sc_m = lane;
    sc_m.obstacles = m.boxes();
    sc_m.leader_pose.p_W = V2(-10.0 + 2.0, 0.0);
    const double rtf = real_time_factor(sc_m);
    std::printf("%5ld x %-5ld %8zu %11.1fx %9.2fx\n", side, side, sc_m.obstacles.size(), rtf,
                rtf / empty_rtf);
  }

  // sensor layouts: the corridor scenario with each robot's LiDARs as sensors.layout gives them
  // (two scans cast and merged, the unseen_space stage's memory for the blind sectors)
  std::printf("\nsensor layouts (corridor scenario, 3 robots, 60 s, no files):\n");
  std::printf("%10s %12s %12s\n", "layout", "real-time", "vs lidar360");
  double centre_rtf = 0;
  for (const char* layout : {"lidar360", "front270", "two270"}) {
    const Scenario sc_l =
        load_scenario(src + "/config/scenarios/corridor.yaml", {std::string("sensors.layout=") + layout},
                      src + "/config/params/default.yaml");
    const double rtf = real_time_factor(sc_l);
    if (centre_rtf == 0) centre_rtf = rtf;
    std::printf("%10s %11.1fx %11.2fx\n", layout, rtf, rtf / centre_rtf);
  }
  return 0;
}
