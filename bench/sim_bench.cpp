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
// 400 x 400 map, 20 x 20 m, >= 50x real time). Then the sensor layouts' real-time factors, and the
// obstacle tracker (include/imavm/perception/obstacle_tracker.hpp) on the simulator's own LiDAR
// scans against its truth: a robot at the start of each of 100 worlds of the walkers campaign
// (tuning seeds) watching its walkers for 20 s; the share of (walker, scan) pairs within 4.4 m with
// a confirmed track within 0.5 m, the speed error of those flagged moving (median, p90), how long a
// walker waits for its first confirmed track, the tracks' lifetime, and the cost of an update.
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <random>
#include <string>
#include <vector>

#include "imavm/perception/obstacle_tracker.hpp"
#include "imavm_sim/campaign.hpp"
#include "imavm_sim/movers.hpp"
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

  // the obstacle tracker on the simulator's scans against its truth
  {
    const CampaignSpec c = load_campaign(src + "/config/campaigns/walkers.yaml", 0.8);
    std::vector<double> speed_err, confirm_wait, lifetime, update_us;
    long pairs = 0, covered = 0;
    std::mt19937_64 rng(7);
    const double dt = 0.05;
    for (long i = 0; i < c.total(); i += c.total() / 100) {
      const std::string w = tmp + "_world.yaml";
      std::filesystem::create_directories(std::filesystem::path(w).parent_path());
      {
        std::FILE* f = std::fopen(w.c_str(), "w");
        const std::string text = generate_world(c, i).scenario;
        std::fwrite(text.data(), 1, text.size(), f);
        std::fclose(f);
      }
      const Scenario ws = load_scenario(w, {}, src + "/config/params/default.yaml");
      PhysicsWorld world(ws, model, PlantSpec{});
      world.add_robot(ws.leader_pose);
      MoverTracks tracks(ws);
      for (std::size_t k = 0; k < tracks.size(); ++k) world.place_mover(k, tracks.position(k));
      imavm::ObstacleTracker<double> tracker;
      LidarSpec l = ws.centre_lidar();
      std::vector<double> ranges;
      std::vector<double> first_seen(tracks.size(), -1), confirmed_at(tracks.size(), -1);
      std::vector<std::pair<int, double>> alive;  // confirmed track ids and their ages
      const int ratio = int(std::lround(ws.physics_rate * dt));
      for (int step = 0; step < int(20.0 / dt); ++step) {
        for (int k = 0; k < ratio; ++k) {
          const double t = (step * ratio + k) / ws.physics_rate;
          tracks.advance(t);
          for (std::size_t m = 0; m < tracks.size(); ++m)
            world.drive_mover(m, tracks.position(m), tracks.velocity(m));
          world.step(1.0 / ws.physics_rate);
        }
        world.scan(0, l, rng, ranges);
        const V3 q3 = world.pose(0);
        imavm::Pose2<double> q;
        q.p_W = V2(q3(0), q3(1));
        q.theta = q3(2);
        const imavm::ScanView<double> view{ranges.data(), ranges.size(), -0.5 * l.fov, l.fov / l.beams,
                                           l.range};
        const auto t0 = clk::now();
        tracker.update(view, q, dt);
        update_us.push_back(1e6 * std::chrono::duration<double>(clk::now() - t0).count());
        const double t = (step + 1) * dt;
        for (std::size_t m = 0; m < tracks.size(); ++m) {
          const V2 p = world.mover_position(m);
          if ((p - q.p_W).norm() > 4.4 - 0.25) continue;
          ++pairs;
          if (first_seen[m] < 0) first_seen[m] = t;
          const imavm::ObstacleTrack<double>* best = nullptr;
          for (std::size_t k = 0; k < tracker.size(); ++k) {
            const auto& tr = tracker.tracks()[k];
            if (tr.confirmed && (tr.p - p).norm() < 0.5 &&
                (!best || (tr.p - p).norm() < (best->p - p).norm()))
              best = &tr;
          }
          if (!best) continue;
          ++covered;
          if (confirmed_at[m] < 0) confirmed_at[m] = t, confirm_wait.push_back(t - first_seen[m]);
          if (best->moving && tracks.velocity(m).norm() > 0.05)
            speed_err.push_back((best->v - tracks.velocity(m)).norm());
        }
        // lifetimes: a confirmed track that is gone ended at its last age
        std::vector<std::pair<int, double>> now;
        for (std::size_t k = 0; k < tracker.size(); ++k)
          if (tracker.tracks()[k].confirmed)
            now.emplace_back(tracker.tracks()[k].id, tracker.tracks()[k].age);
        for (const auto& [id, age] : alive)
          if (std::none_of(now.begin(), now.end(), [&](const auto& x) { return x.first == id; }))
            lifetime.push_back(age);
        alive = now;
      }
    }
    auto pct = [](std::vector<double> v, double q) {
      if (v.empty()) return std::nan("");
      std::sort(v.begin(), v.end());
      return v[std::size_t(q * double(v.size() - 1))];
    };
    std::printf(
        "\nobstacle tracker on the simulator's scans (100 walkers-campaign worlds, a robot at the start, 20 "
        "s):\n");
    std::printf("  walkers within 4.4 m with a confirmed track: %.1f %% of %ld (walker, scan) pairs\n",
                100.0 * double(covered) / double(std::max(1L, pairs)), pairs);
    std::printf("  speed error of the moving tracks: median %.3f m/s, p90 %.3f m/s (%zu samples)\n",
                pct(speed_err, 0.5), pct(speed_err, 0.9), speed_err.size());
    std::printf("  first confirmed track after a walker comes within range: median %.2f s, p90 %.2f s\n",
                pct(confirm_wait, 0.5), pct(confirm_wait, 0.9));
    std::printf("  confirmed tracks' lifetime: median %.1f s, p90 %.1f s (%zu ended)\n", pct(lifetime, 0.5),
                pct(lifetime, 0.9), lifetime.size());
    std::printf("  update: median %.1f us, p99 %.1f us\n", pct(update_us, 0.5), pct(update_us, 0.99));
  }
  return 0;
}
