// Moving obstacles (world.obstacles[].motion, sim/imavm_sim/movers.hpp): paths and random walks as
// their kinematics say, seen by the LiDAR where they are, pushing robots as heavy ODE bodies,
// and their contacts counted apart, with whose doing each was.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <random>
#include <string>
#include <vector>

#include "imavm_sim/campaign.hpp"
#include "imavm_sim/movers.hpp"
#include "imavm_sim/physics_world.hpp"
#include "imavm_sim/robot_model.hpp"
#include "imavm_sim/runner.hpp"
#include "imavm_sim/scenario.hpp"
#include "sim/sim_fixture.hpp"
#include "test_files.hpp"

namespace fs = std::filesystem;
using namespace imavm::sim;

namespace {

using imavm::test::kParams;
using imavm::test::kSource;

using imavm::test::scratch;

RunSummary run_yaml(const std::string& yaml, const std::string& name) {
  const fs::path dir = scratch(name);
  const fs::path f = dir / "s.yaml";
  std::ofstream(f) << yaml;
  RunOptions opt;
  opt.write = false;
  return run_scenario(load_scenario(f.string(), {}, kParams), opt);
}

/// Distance from p to the polyline through `nodes`.
double polyline_distance(const std::vector<V2>& nodes, const V2& p) {
  double best = 1e9;
  for (std::size_t i = 1; i < nodes.size(); ++i)
    best = std::min(best, point_segment_distance(p, nodes[i - 1], nodes[i]));
  return best;
}

}  // namespace

// Over 300 random paths (1-6 waypoints, 0.1-2 m/s, looped or not, started at 0-3 s), sampled every
// millisecond for 40 s: every position lies on the path; the way covered is speed x (t - start),
// up to the path's end when it does not loop; the velocity is the speed along the leg while moving
// and zero before the start and after the end.
TEST(Movers, APathIsWhereItsSpeedTakesIt) {
  std::mt19937_64 rng(91);
  std::uniform_real_distribution<double> u(-5.0, 5.0);
  for (int trial = 0; trial < 300; ++trial) {
    MovingObstacle m;
    m.shape.type = Obstacle::Type::cylinder;
    m.shape.center = V2(u(rng), u(rng));
    m.motion.speed = 0.1 + 1.9 * std::uniform_real_distribution<double>(0, 1)(rng);
    m.motion.start = 3.0 * std::uniform_real_distribution<double>(0, 1)(rng);
    m.motion.loop = rng() % 2 == 0;
    const int n = 1 + int(rng() % 6);
    for (int i = 0; i < n; ++i) m.motion.waypoints.push_back(V2(u(rng), u(rng)));
    std::vector<V2> nodes{m.shape.center};
    nodes.insert(nodes.end(), m.motion.waypoints.begin(), m.motion.waypoints.end());
    if (m.motion.loop) nodes.push_back(m.shape.center);
    double length = 0;
    for (std::size_t i = 1; i < nodes.size(); ++i) length += (nodes[i] - nodes[i - 1]).norm();
    const double dt = 1e-3, T = 40.0;
    V2 last, v;
    MoverTracks::path_state(m, 0.0, last, v);
    double covered = 0;
    for (int k = 1; k <= int(T / dt); ++k) {
      const double t = k * dt;
      V2 p;
      MoverTracks::path_state(m, t, p, v);
      ASSERT_LT(polyline_distance(nodes, p), 1e-9) << trial << " at " << t;
      covered += (p - last).norm();
      last = p;
      const double moving = m.motion.speed * (t - m.motion.start);
      if (t <= m.motion.start || (!m.motion.loop && moving >= length)) {
        EXPECT_EQ(v.norm(), 0.0) << trial << " at " << t;
      } else {
        EXPECT_NEAR(v.norm(), m.motion.speed, 1e-9) << trial << " at " << t;
      }
    }
    const double expected = m.motion.loop ? m.motion.speed * (T - m.motion.start)
                                          : std::min(length, m.motion.speed * (T - m.motion.start));
    // a sample step across a corner cuts it by less than one step's travel, at every corner passed
    const double corners = double(nodes.size() - 1) * (std::floor(expected / length) + 1.0);
    EXPECT_NEAR(covered, expected, corners * m.motion.speed * dt + 1e-9) << trial;
  }
}

// 200 random walks (0.1-1.5 m/s, turn 0-5 rad/sqrt(s), areas 0.5-6 m a side) advanced 10^4 steps of
// 1 ms: always inside the area, at its speed, no step longer than speed x dt; the same scenario seed
// gives the same walk and another seed another.
TEST(Movers, AWalkStaysInItsAreaAtItsSpeed) {
  std::mt19937_64 rng(92);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  for (int trial = 0; trial < 200; ++trial) {
    Scenario sc;
    sc.seed = 1000 + std::uint64_t(trial);
    MovingObstacle m;
    m.shape.type = Obstacle::Type::box;
    m.motion.kind = Motion::Kind::walk;
    m.motion.speed = 0.1 + 1.4 * u(rng);
    m.motion.turn = 5.0 * u(rng);
    m.motion.area_lo = V2(-3.0 * u(rng), -3.0 * u(rng));
    m.motion.area_hi = m.motion.area_lo + V2(0.5 + 5.5 * u(rng), 0.5 + 5.5 * u(rng));
    m.shape.center = m.motion.area_lo + u(rng) * (m.motion.area_hi - m.motion.area_lo);
    sc.movers.push_back(m);
    MoverTracks a(sc), b(sc);
    Scenario other = sc;
    other.seed += 7777;
    MoverTracks c(other);
    const double dt = 1e-3;
    bool differs = false;
    V2 last = a.position(0);
    for (int k = 1; k <= 10000; ++k) {
      a.advance(k * dt);
      b.advance(k * dt);
      c.advance(k * dt);
      const V2 p = a.position(0);
      ASSERT_TRUE((p.array() >= m.motion.area_lo.array() - 1e-12).all() &&
                  (p.array() <= m.motion.area_hi.array() + 1e-12).all())
          << trial << " step " << k;
      ASSERT_LE((p - last).norm(), m.motion.speed * dt + 1e-12) << trial << " step " << k;
      ASSERT_NEAR(a.velocity(0).norm(), m.motion.speed, 1e-9) << trial;
      ASSERT_EQ(p, b.position(0)) << trial;
      differs = differs || (c.position(0) - p).norm() > 1e-6;
      last = p;
    }
    EXPECT_TRUE(differs) << trial;
  }
}

// The LiDAR sees a moving obstacle where it is now: a cylinder (r = 0.3 m) placed at 2 m ahead, then
// 1.5 m to the left, then 3 m behind, returns on the beam towards it at the distance to its surface.
TEST(Movers, TheLidarSeesAMoverWhereItIs) {
  const RobotModel robot = load_robot_model(kSource + "/urdf/mecanum.urdf");
  Scenario sc;
  MovingObstacle m;
  m.shape.type = Obstacle::Type::cylinder;
  m.shape.radius = 0.3;
  m.shape.center = V2(10.0, 10.0);
  m.motion.waypoints = {V2(11.0, 10.0)};
  sc.movers.push_back(m);
  PhysicsWorld world(sc, robot, PlantSpec{});
  world.add_robot(imavm::Pose2<double>{});
  LidarSpec l;
  l.beams = 360;
  l.range = 5.0;
  std::mt19937_64 rng(1);
  std::vector<double> ranges;
  const struct {
    V2 at;
    std::size_t beam;  // the beam towards it: angle -pi + beam deg
  } cases[] = {{V2(2.0, 0.0), 180}, {V2(0.0, 1.5), 270}, {V2(-3.0, 0.0), 0}};
  for (const auto& c : cases) {
    world.place_mover(0, c.at);
    world.scan(0, l, rng, ranges);
    EXPECT_NEAR(ranges[c.beam], c.at.norm() - 0.3, 1e-9) << c.at.transpose();
    int hits = 0;
    for (double r : ranges) hits += std::isfinite(r);
    EXPECT_GT(hits, 5);
    EXPECT_LT(hits, 40);  // only the beams its disc subtends
  }
}

// Contacts with moving obstacles are counted apart from those with obstacles at rest, and split by
// whose doing they were. A robot at rest that a walker runs into: contacts (the walker pushes it
// ahead, a heavy body, and catches it up again), none at fault and none commanded towards it. A robot that
// cannot see (a 5 cm LiDAR range) driven into a walker standing still: one contact, at fault and commanded.
// Neither counts as a contact with an obstacle at rest.
TEST(Movers, ContactsAreCountedApartWithWhoseDoingTheyWere) {
  const std::string base =
      "name: m\nduration: 8\nformation: {followers: []}\ncontroller: cbf-safety_filter\n"
      "disturbance: {force: 0, torque: 0}\n";
  const RunSummary hit =
      run_yaml(base +
                   "operator: {type: script, commands: [{t: 0, v: [0, 0]}]}\n"
                   "world: {obstacles: [{type: cylinder, center: [0.0, -3.0], radius: 0.25, "
                   "motion: {waypoints: [[0.0, 3.0]], speed: 0.8}}]}\n",
               "hit");
  EXPECT_GE(hit.contacts_moving_obstacle, 1);
  EXPECT_EQ(hit.contacts_moving_obstacle_at_fault, 0);
  EXPECT_EQ(hit.contacts_moving_obstacle_commanded, 0);
  EXPECT_EQ(hit.contacts_leader_obstacle, 0);
  EXPECT_EQ(hit.collisions, hit.contacts_moving_obstacle);
  EXPECT_LT(hit.min_clearance_moving_m, 1e-3);
  EXPECT_GT(hit.path_length_m, 0.05) << "the walker should have pushed the robot aside";
  // a robot that cannot see driven into a cylinder at (2, 0): one that stands still until t = 1000 s
  // (a moving obstacle) or one at rest
  auto blind_drive = [&](const std::string& motion, const std::string& name) {
    return run_yaml(base +
                        "operator: {type: script, commands: [{t: 0, v: [0.4, 0]}]}\n"
                        "sensors: {lidar: {range: 0.05}}\n"
                        "world: {obstacles: [{type: cylinder, center: [2.0, 0.0], radius: 0.25" +
                        motion + "}]}\n",
                    name);
  };
  const RunSummary fault =
      blind_drive(", motion: {waypoints: [[2.0, 1.0]], speed: 0.1, start: 1000}", "fault");
  EXPECT_EQ(fault.contacts_moving_obstacle, 1);
  EXPECT_EQ(fault.contacts_moving_obstacle_at_fault, 1);
  EXPECT_EQ(fault.contacts_moving_obstacle_commanded, 1);
  EXPECT_EQ(fault.contacts_leader_obstacle, 0);
  // the same world at rest: the contact is an obstacle contact, and no moving one
  const RunSummary rest = blind_drive("", "rest");
  EXPECT_EQ(rest.contacts_moving_obstacle, 0);
  EXPECT_EQ(rest.contacts_leader_obstacle, 1);
  EXPECT_TRUE(std::isinf(rest.min_clearance_moving_m));
}

/// The rows of a run's contacts.csv, each split at its commas (the header dropped).
std::vector<std::vector<std::string>> contact_rows(const std::string& run_dir) {
  std::ifstream in(fs::path(run_dir) / "contacts.csv");
  std::string line;
  std::getline(in, line);
  EXPECT_EQ(line, "t,robot,kind,other,closing_mps,commanded_mps,touching_other");
  std::vector<std::vector<std::string>> rows;
  while (std::getline(in, line)) {
    std::vector<std::string> f(1);
    for (char c : line) {
      if (c == ',')
        f.emplace_back();
      else
        f.back().push_back(c);
    }
    EXPECT_EQ(f.size(), 7u) << line;
    rows.push_back(f);
  }
  return rows;
}

// contacts.csv lists every contact onset: when, which robot, with what, and for a moving obstacle
// the robot's true and commanded speeds towards it and whether it touched something else then.
// A robot told to stand still is pushed by a walker (A, from behind) into another one standing in
// its way (B): the onset with B is counted at fault (the robot moves towards B, pushed), yet it
// was not commanded, and the robot touched A at that moment. The rows agree with the summary's
// counts.
TEST(Movers, ContactsCsvListsEachOnsetWithWhatElseTheRobotTouched) {
  const fs::path dir = scratch("contacts_csv");
  std::ofstream(dir / "s.yaml")
      << "name: pushed\nduration: 6\nformation: {followers: []}\ncontroller: cbf-safety_filter\n"
         "disturbance: {force: 0, torque: 0}\n"
         "operator: {type: script, commands: [{t: 0, v: [0, 0]}]}\n"
         "world: {obstacles: [{type: cylinder, center: [0.0, -2.0], radius: 0.25, "
         "motion: {waypoints: [[0.0, 3.0]], speed: 0.8}}, "
         "{type: cylinder, center: [0.0, 1.2], radius: 0.25, motion: {waypoints: [[1.0, 1.2]], speed: 0.1, "
         "start: 1000}}]}\n";
  RunOptions opt;
  opt.out_dir = dir.string();
  const RunSummary sum = run_scenario(load_scenario((dir / "s.yaml").string(), {}, kParams), opt);
  const auto rows = contact_rows(sum.output_dir);
  int moving = 0, at_fault = 0, commanded = 0, obstacle = 0;
  bool pushed_into_b = false;
  for (const auto& r : rows) {
    EXPECT_EQ(r[1], "0");  // the leader, alone
    if (r[2] == "obstacle") ++obstacle;
    if (r[2] != "moving_obstacle") continue;
    ++moving;
    const double closing = std::stod(r[4]), cmd = std::stod(r[5]);
    at_fault += closing > 0.05;
    commanded += cmd > 0.05;
    if (r[3] == "1" && closing > 0.05 && cmd <= 0.05 && r[6] == "1") pushed_into_b = true;
  }
  EXPECT_TRUE(pushed_into_b) << "the robot pushed into B by A, at fault but not commanded, touching A";
  EXPECT_EQ(moving, sum.contacts_moving_obstacle);
  EXPECT_EQ(at_fault, sum.contacts_moving_obstacle_at_fault);
  EXPECT_EQ(commanded, sum.contacts_moving_obstacle_commanded);
  EXPECT_EQ(obstacle, sum.contacts_leader_obstacle);
  EXPECT_GE(sum.contacts_moving_obstacle_at_fault, 1);
  EXPECT_EQ(sum.contacts_moving_obstacle_commanded, 0);
}

// The resolved scenario.yaml writes the motion back in world.obstacles' order, and a run of it is
// the run of the original (signals.csv, the movers' columns included).
TEST(Movers, TheResolvedScenarioReplaysTheRun) {
  const fs::path dir = scratch("mover_replay");
  std::ofstream(dir / "s.yaml")
      << "name: w\nduration: 10\nseed: 4\n"
         "world: {obstacles: [{type: box, center: [3, 2], size: [0.5, 0.5]},"
         " {type: cylinder, center: [4, -3], radius: 0.25, motion: {waypoints: [[4, 3], [5, 3]], speed: 0.7, "
         "loop: true, start: 1}},"
         " {type: box, center: [6, 0], size: [1, 1], yaw: 0.3},"
         " {type: box, center: [7, 1], size: [0.4, 0.6], motion: {walk: [[6, -1], [9, 2]], speed: 0.5, turn: "
         "2}}]}\n";
  RunOptions opt;
  opt.out_dir = (dir / "a").string();
  run_scenario(load_scenario((dir / "s.yaml").string(), {}, kParams), opt);
  const Scenario again = load_scenario((dir / "a/w/scenario.yaml").string(), {}, kParams);
  ASSERT_EQ(again.movers.size(), 2u);
  EXPECT_EQ(again.movers[0].index, 1u);
  EXPECT_EQ(again.movers[1].index, 3u);
  EXPECT_EQ(again.obstacles.size(), 2u);
  EXPECT_EQ(again.movers[1].motion.kind, Motion::Kind::walk);
  opt.out_dir = (dir / "b").string();
  run_scenario(again, opt);
  const std::string a = imavm::test::slurp(dir / "a/w/signals.csv"),
                    b = imavm::test::slurp(dir / "b/w/signals.csv");
  EXPECT_EQ(a, b);
  EXPECT_NE(a.find(",mover0_x,mover0_y,mover1_x,mover1_y\n"), std::string::npos);
}

// A crowd does not throw the robots about: over 20 worlds of the walkers campaign's crowd family
// (5-15 walkers, tuning seeds), run with the barrier alone (cbf), no robot ever moves faster than
// its own limit plus a walker's top speed (1.2 + 1.0 m/s), however the walkers hem it in against
// each other, the obstacles at rest or the other robots.
TEST(Movers, ACrowdPushesRobotsButNeverFlingsThem) {
  const fs::path dir = scratch("crowd");
  const CampaignSpec c = load_campaign(kSource + "/config/campaigns/walkers.yaml", 0.8);
  long first = 0;
  for (const FamilySpec& f : c.families) {
    if (f.walker_pattern == "crowd") break;
    first += f.count;
  }
  int pushed = 0;
  for (long i = first; i < first + 20; ++i) {
    const fs::path w = dir / "w.yaml";
    std::ofstream(w) << generate_world(c, i).scenario;
    Scenario sc = load_scenario(w.string(), {"controller=cbf"}, kParams);
    RunOptions opt;
    opt.out_dir = (dir / "out").string();
    const RunSummary s = run_scenario(sc, opt);
    pushed += s.contacts_moving_obstacle > 0;
    const fs::path csv = fs::path(s.output_dir) / "signals.csv";
    double fastest = 0;
    for (std::size_t r = 0; r <= sc.follower_offsets.size(); ++r) {
      const std::string robot = r == 0 ? "leader" : "f" + std::to_string(r);
      const std::vector<double> vx = imavm::test::column(csv, robot + "_vx"),
                                vy = imavm::test::column(csv, robot + "_vy");
      for (std::size_t k = 0; k < vx.size(); ++k) fastest = std::max(fastest, std::hypot(vx[k], vy[k]));
    }
    EXPECT_LE(fastest, 2.2) << "world " << i;
  }
  EXPECT_GE(pushed, 8);  // the crowd does reach the robots
}

namespace {
// A run does not depend on what ran before it in the same process: the shipped walkers scenario
// with the cbf baseline (which does not see the walkers move, so the crowd pushes the robots, where
// the order in which ODE's QuickStep takes the constraints shows) gives the same log, row for row,
// alone and after another scenario.
TEST(Movers, ARunDoesNotDependOnTheRunsBeforeItInTheProcess) {
  int k = 0;
  auto log_of = [&](const std::string& file) {
    RunOptions opt;
    opt.out_dir = scratch("order_" + std::to_string(k++)).string();
    const Scenario sc = load_scenario(kSource + "/config/scenarios/" + file, {"controller=cbf"}, kParams);
    const RunSummary s = run_scenario(sc, opt);
    return std::make_pair(imavm::test::slurp(fs::path(opt.out_dir) / sc.name / "signals.csv"),
                          s.contacts_moving_obstacle + s.collisions);
  };
  const auto alone = log_of("walkers.yaml");
  const auto before = log_of("u_trap.yaml");
  const auto after = log_of("walkers.yaml");
  EXPECT_GT(alone.second, 0);  // the crowd does push the robots
  EXPECT_GT(std::count(alone.first.begin(), alone.first.end(), '\n'), 300);
  EXPECT_NE(before.first, alone.first);
  EXPECT_TRUE(after.first == alone.first) << "the walkers run changed after the u_trap run";
}
}  // namespace
