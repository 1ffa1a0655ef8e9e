// Closed-loop scenario outcomes in the real ODE simulator, determinism, and the command-line
// contract of imavm_sim (bad input -> exit 2, a message naming file, line, key and range, nothing
// written). Runs real processes and real files.
#include <gtest/gtest.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <array>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <limits>
#include <map>
#include <memory>
#include <random>
#include <sstream>
#include <string>

#include "imavm/teleop/loop.hpp"
#include "imavm_sim/clearance.hpp"
#include "imavm_sim/disc_grid.hpp"
#include "imavm_sim/master_station.hpp"
#include "imavm_sim/physics_world.hpp"
#include "imavm_sim/robot_model.hpp"
#include "imavm_sim/run_metrics.hpp"
#include "imavm_sim/runner.hpp"
#include "imavm_sim/scenario.hpp"
#include "imavm_sim/shortest_path.hpp"
#include "imavm_sim/slave_station.hpp"
#include "scan_fixtures.hpp"
#include "sim/sim_fixture.hpp"
#include "test_files.hpp"

namespace fs = std::filesystem;
using namespace imavm::sim;

namespace {

using imavm::test::kParams;
using imavm::test::kSource;

using imavm::test::scratch;

/// Writes the scenario text to out/scenario.yaml and runs it with the default parameters, logs in out.
RunSummary run_text(const std::string& yaml, const fs::path& out) {
  fs::create_directories(out);
  const fs::path file = out / "scenario.yaml";
  std::ofstream(file) << yaml;
  RunOptions opt;
  opt.out_dir = out.string();
  return run_scenario(load_scenario(file.string(), {}, kParams), opt);
}
using imavm::test::column;
using imavm::test::slurp;

RunSummary run(const std::string& scenario, const std::vector<std::string>& sets, const fs::path& out) {
  const Scenario sc = load_scenario(kSource + "/config/scenarios/" + scenario, sets, kParams);
  RunOptions opt;
  opt.out_dir = out.string();
  return run_scenario(sc, opt);
}

using imavm::test::Proc;
using imavm::test::sh;

/// Removes this process's scratch directories at the end.
class ScratchCleanup : public ::testing::Environment {
 public:
  void TearDown() override { imavm::test::remove_scratch("imavm_sim_test"); }
};
const auto* const kCleanup = ::testing::AddGlobalTestEnvironment(new ScratchCleanup);

}  // namespace

// The simulator's LiDAR against the analytic ray caster of the core tests (an independent one:
// rectangles as four segments): boxes, cylinders, walls and the other robots, full and partial
// fields of view, 400 random scenes, every beam equal to 1e-9 m.
TEST(Physics, LidarMatchesAnIndependentRayCaster) {
  const RobotModel robot = load_robot_model(kSource + "/urdf/mecanum.urdf");
  std::mt19937_64 rng(31);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  namespace t = imavm::test;
  struct Box {
    V2 c;
    double lx, ly, yaw;
  };
  std::vector<Box> boxes;
  auto rect = [&boxes](t::World& w, V2 c, double lx, double ly, double yaw) {
    boxes.push_back({c, lx, ly, yaw});
    const V2 ex = 0.5 * lx * V2(std::cos(yaw), std::sin(yaw)),
             ey = 0.5 * ly * V2(-std::sin(yaw), std::cos(yaw));
    const V2 p[4] = {c + ex + ey, c - ex + ey, c - ex - ey, c + ex - ey};
    for (int k = 0; k < 4; ++k) w.segments.push_back({p[k], p[(k + 1) % 4]});
  };
  // the LiDAR at p inside a shape: the two casters differ by convention (0 against the exit)
  auto inside = [&boxes](const t::World& w, V2 p) {
    for (const auto& c : w.circles)
      if ((p - c.c).norm() <= c.r + 1e-6) return true;
    for (const Box& b : boxes) {
      const V2 q = imavm::rotation(b.yaw).transpose() * (p - b.c);
      if (std::abs(q.x()) <= 0.5 * b.lx + 1e-6 && std::abs(q.y()) <= 0.5 * b.ly + 1e-6) return true;
    }
    return false;
  };
  int checked = 0;
  for (int trial = 0; trial < 400; ++trial) {
    Scenario sc;
    t::World ref;
    boxes.clear();
    for (int k = 0; k < 6; ++k) {
      Obstacle o;
      o.center = V2(6 * u(rng), 6 * u(rng));
      const int kind = (trial + k) % 3;
      if (kind == 0) {
        o.type = Obstacle::Type::box;
        o.size = V2(0.2 + std::abs(2 * u(rng)), 0.2 + std::abs(2 * u(rng)));
        o.yaw = 3 * u(rng);
        rect(ref, o.center, o.size.x(), o.size.y(), o.yaw);
      } else if (kind == 1) {
        o.type = Obstacle::Type::cylinder;
        o.radius = 0.1 + std::abs(u(rng));
        ref.circles.push_back({o.center, o.radius});
      } else {
        o.type = Obstacle::Type::wall;
        o.thickness = 0.1 + 0.2 * std::abs(u(rng));
        o.points = {o.center, o.center + V2(3 * u(rng), 3 * u(rng))};
        const V2 d = o.points[1] - o.points[0];
        rect(ref, 0.5 * (o.points[0] + o.points[1]), d.norm() + o.thickness, o.thickness,
             std::atan2(d.y(), d.x()));
      }
      sc.obstacles.push_back(o);
    }
    PhysicsWorld world(sc, robot, PlantSpec{});
    std::vector<imavm::Pose2<double>> poses;
    for (int r = 0; r < 4; ++r) {
      poses.push_back(t::pose(5 * u(rng), 5 * u(rng), 3 * u(rng)));
      world.add_robot(poses.back());
      if (r > 0) rect(ref, poses.back().p_W, robot.length, robot.width, poses.back().theta);
    }
    if (inside(ref, poses[0].p_W)) continue;
    ++checked;
    LidarSpec spec;
    spec.beams = trial % 2 ? 360 : 271;
    spec.fov = trial % 2 ? 2 * t::kPi : 1.5 * t::kPi;
    std::vector<double> got;
    world.scan(0, spec, rng, got);
    const t::Scan want = t::make_scan(ref, poses[0], spec.beams, spec.range, spec.fov);
    ASSERT_EQ(got.size(), want.ranges.size());
    for (std::size_t k = 0; k < got.size(); ++k) {
      if (std::isinf(want.ranges[k])) {
        ASSERT_TRUE(std::isinf(got[k])) << "trial " << trial << " beam " << k << ": " << got[k];
      } else {
        ASSERT_NEAR(got[k], want.ranges[k], 1e-9) << "trial " << trial << " beam " << k;
      }
    }
  }
  EXPECT_GT(checked, 200);
}

// RunMetrics from the true poses, against geometry computed here: over 60 seeded random walks of
// a robot near a cylinder, every contact onset is counted once (a stretch in contact is one
// contact), the leader's minimum clearance is the footprint-rectangle-to-circle distance, and the
// run ends 2 s after the leader first enters the goal circle.
TEST(Metrics, ContactOnsetsClearanceAndTheGoalFromTheTruePoses) {
  const RobotModel robot = load_robot_model(kSource + "/urdf/mecanum.urdf");
  std::mt19937_64 rng(77);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  for (int trial = 0; trial < 60; ++trial) {
    Scenario sc;
    sc.follower_offsets.clear();
    sc.duration = 1e4;
    Obstacle o;
    o.type = Obstacle::Type::cylinder;
    o.center = V2(2.0 + u(rng), u(rng));
    o.radius = 0.2 + 0.3 * std::abs(u(rng));
    sc.obstacles.push_back(o);
    sc.has_goal = true;
    sc.goal = V2(-3.0, 0.0);
    sc.goal_radius = 0.5;
    PhysicsWorld world(sc, robot, PlantSpec{});
    world.add_robot(imavm::test::pose(0, 0, 0));
    RunMetrics metrics(sc, robot, world);
    std::vector<V3> poses{V3::Zero()};
    const std::vector<V2> slots;
    const V2 v_cmd = V2::Zero();
    const imavm::LeaderOutput<double> lo{};
    // a walk to the cylinder and back out, four times, then to the goal
    V3 p(0.0, 0.0, 0.0);
    bool was_in = false;
    int onsets = 0;
    double min_d = std::numeric_limits<double>::infinity(), t_goal = -1;
    const int ticks = 640;
    for (int k = 0; k < ticks; ++k) {
      const double t = 0.05 * k;
      const V2 target = k >= 480 ? sc.goal : (k / 60) % 2 == 0 ? o.center : V2(0.0, 0.0);
      const V2 step = 0.08 * (target - p.head<2>()).normalized() + V2(0.06 * u(rng), 0.06 * u(rng));
      p += V3(step.x(), step.y(), 0.2 * u(rng));
      poses[0] = p;
      // the footprint rectangle's distance to the circle
      const V2 q = imavm::rotation(p(2)).transpose() * (o.center - p.head<2>());
      const double dx = std::max(std::abs(q.x()) - 0.5 * robot.length, 0.0),
                   dy = std::max(std::abs(q.y()) - 0.5 * robot.width, 0.0);
      const double d = std::hypot(dx, dy) - o.radius;
      const bool in = d <= 0.0;
      if (in && !was_in) ++onsets;
      was_in = in;
      min_d = std::min(min_d, std::max(d, 0.0));
      if (t_goal < 0 && (p.head<2>() - sc.goal).norm() <= sc.goal_radius) t_goal = t;
      metrics.control_tick({t, poses, slots, v_cmd, false, lo, 0.0, 0});
      ASSERT_EQ(metrics.in_contact(0), in) << "trial " << trial << " tick " << k << " d " << d;
    }
    const RunSummary& s = metrics.summary();
    EXPECT_EQ(s.contacts_leader_obstacle, onsets) << "trial " << trial;
    EXPECT_EQ(s.collisions, onsets);
    EXPECT_EQ(s.contacts_follower_obstacle + s.contacts_robot_robot, 0);
    EXPECT_NEAR(std::max(s.min_clearance_leader_m, 0.0), min_d, 1e-4) << "trial " << trial;  // FCL's GJK
    EXPECT_GE(onsets, 2) << "trial " << trial;  // the walk enters the cylinder more than once
    if (t_goal >= 0) {
      EXPECT_TRUE(s.success);
      EXPECT_DOUBLE_EQ(s.time_to_goal_s, t_goal);
      EXPECT_FALSE(metrics.done(t_goal + 1.99));
      EXPECT_TRUE(metrics.done(t_goal + 2.0));
    } else {
      EXPECT_FALSE(s.success);
      EXPECT_FALSE(metrics.done(0.05 * ticks));
    }
  }
}

// The broad phase of the LiDAR, the contacts and the metrics (disc_grid.hpp): over 3000 seeded
// queries on grids of 1 to 2000 discs spread over 1 m to 500 m, a query visits every disc that
// meets its box, and each only once.
TEST(Metrics, TheDiscGridVisitsEveryDiscThatMeetsTheBoxOnce) {
  std::mt19937_64 rng(41);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  for (int trial = 0; trial < 60; ++trial) {
    const std::size_t n = 1 + std::size_t(2000 * u(rng) * u(rng));
    const double spread = 1.0 + 500.0 * u(rng) * u(rng);
    std::vector<V2> c(n);
    std::vector<double> r(n);
    for (std::size_t k = 0; k < n; ++k) {
      c[k] = V2(spread * (u(rng) - 0.5), spread * (u(rng) - 0.5));
      r[k] = k % 17 == 0 ? 30.0 * u(rng) : 0.05 + 0.5 * u(rng);  // a few long walls' discs
    }
    const DiscGrid grid(c, r, 0.5 + 3.0 * u(rng));
    for (int q = 0; q < 50; ++q) {
      const V2 p(1.5 * spread * (u(rng) - 0.5), 1.5 * spread * (u(rng) - 0.5));
      const V2 half(10.0 * u(rng), 10.0 * u(rng));
      std::vector<int> seen(n, 0);
      grid.visit(p - half, p + half, [&](std::size_t k) { ++seen[k]; });
      for (std::size_t k = 0; k < n; ++k) {
        // the disc meets the box: the box's nearest point to its centre is within its radius
        const V2 near = c[k].cwiseMax(p - half).cwiseMin(p + half);
        const bool meets = (near - c[k]).norm() <= r[k];
        ASSERT_LE(seen[k], 1) << "trial " << trial << " disc " << k;
        if (meets) {
          ASSERT_EQ(seen[k], 1) << "trial " << trial << " query " << q << " disc " << k;
        }
      }
    }
  }
}

// The clearance metric's broad phase keeps the exact answer: over 200 seeded worlds of up to 600
// cylinders spread up to 200 m, the footprint's clearance equals the narrow phase's over every
// cylinder one by one (and, near, the rectangle-to-circle distance), and the split test equals a
// brute-force segment-to-circle test.
TEST(Metrics, TheClearanceBroadPhaseKeepsTheExactMinimum) {
  const RobotModel robot = load_robot_model(kSource + "/urdf/mecanum.urdf");
  std::mt19937_64 rng(43);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  for (int trial = 0; trial < 200; ++trial) {
    Scenario sc;
    const std::size_t n = std::size_t(600 * u(rng));
    const double spread = 2.0 + 200.0 * u(rng) * u(rng);
    for (std::size_t k = 0; k < n; ++k) {
      Obstacle o;
      o.type = Obstacle::Type::cylinder;
      o.center = V2(spread * (u(rng) - 0.5), spread * (u(rng) - 0.5));
      o.radius = 0.05 + 0.6 * u(rng);
      sc.obstacles.push_back(o);
    }
    const ClearanceMonitor mon(sc, robot);
    std::vector<std::unique_ptr<ClearanceMonitor>> singles;
    for (const Obstacle& o : sc.obstacles) {
      Scenario one;
      one.obstacles = {o};
      singles.push_back(std::make_unique<ClearanceMonitor>(one, robot));
    }
    for (int q = 0; q < 10; ++q) {
      const V3 p(spread * (u(rng) - 0.5), spread * (u(rng) - 0.5), 6.3 * u(rng));
      double want = std::numeric_limits<double>::infinity();
      for (const Obstacle& o : sc.obstacles) {
        const V2 l = imavm::rotation(p(2)).transpose() * (o.center - p.head<2>());
        const double dx = std::max(std::abs(l.x()) - 0.5 * robot.length, 0.0),
                     dy = std::max(std::abs(l.y()) - 0.5 * robot.width, 0.0);
        want = std::min(want, std::max(std::hypot(dx, dy) - o.radius, 0.0));
      }
      const double got = mon.obstacle_clearance(p);
      // the same narrow phase over every obstacle, one at a time: what the broad phase must keep
      double every = std::numeric_limits<double>::infinity();
      for (const auto& m : singles) every = std::min(every, m->obstacle_clearance(p));
      ASSERT_EQ(got, every) << "trial " << trial << " query " << q;
      if (std::isinf(want)) {
        ASSERT_TRUE(std::isinf(got));
      } else if (want < 0.5) {
        // near, where it matters, FCL's GJK agrees with the geometry to about 1e-6 m (far off it
        // drifts: 2 cm at 9 m)
        ASSERT_NEAR(got, want, 1e-4) << "trial " << trial << " query " << q;
      }
      const V2 a = p.head<2>(), b = a + V2(8.0 * (u(rng) - 0.5), 8.0 * (u(rng) - 0.5));
      bool blocked = false;
      for (const Obstacle& o : sc.obstacles) {
        const V2 d = b - a;
        const double s = std::clamp((o.center - a).dot(d) / d.squaredNorm(), 0.0, 1.0);
        blocked = blocked || (a + s * d - o.center).norm() <= o.radius;
      }
      ASSERT_EQ(mon.segment_blocked(a, b), blocked) << "trial " << trial << " query " << q;
    }
  }
}

// The yardstick (shortest_path.hpp) against geometry: with nothing in the way it is the straight
// line; round one cylinder it is the analytic shortest path round the inflated circle (two
// tangents and the arc between them), from above and within 2 % over 300 seeded placements; a
// wall with a gap narrower than the robot, closed beyond the search box, leaves no path, and the
// same wall with a wide gap one through it.
TEST(Metrics, TheShortestPathIsTheGeometrysShortestPath) {
  std::mt19937_64 rng(91);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  ShortestPathParams p;
  p.radius = 0.2;
  const V2 a(0.0, 0.0);
  for (int trial = 0; trial < 300; ++trial) {
    const double d = 3.0 + 10.0 * u(rng);  // half the distance start-goal
    const V2 s(-d, 0.0), g(d, 0.0);
    const ShortestPath free_path = shortest_path({}, s, g, p);
    ASSERT_TRUE(free_path.found);
    ASSERT_NEAR(free_path.length_m, 2 * d, 1e-9);
    Obstacle o;
    o.type = Obstacle::Type::cylinder;
    o.radius = 0.2 + 1.5 * u(rng);
    o.center = a;
    const double rho = o.radius + p.radius;  // the inflated circle
    // two tangents from start and goal, and the arc between their tangent points
    const double tangent = std::sqrt(d * d - rho * rho),
                 arc = rho * (imavm::test::kPi - 2.0 * std::acos(rho / d));
    const double want = 2.0 * tangent + arc;
    const ShortestPath round = shortest_path({o}, s, g, p);
    ASSERT_TRUE(round.found);
    EXPECT_GE(round.length_m, want - 0.05) << "trial " << trial;  // a grid cell's worth of slack
    EXPECT_LE(round.length_m, 1.02 * want) << "trial " << trial;
  }
  Obstacle left, right;
  left.type = right.type = Obstacle::Type::wall;
  left.thickness = right.thickness = 0.15;
  for (const double gap : {0.3, 1.2}) {
    left.points = {V2(5.0, -100.0), V2(5.0, -0.5 * gap - 0.075)};
    right.points = {V2(5.0, 0.5 * gap + 0.075), V2(5.0, 100.0)};
    const ShortestPath through = shortest_path({left, right}, V2(0.0, 3.0), V2(10.0, -3.0), p);
    EXPECT_EQ(through.found, gap > 2 * p.radius) << "gap " << gap;
    if (through.found) {
      EXPECT_NEAR(through.length_m, 2.0 * std::hypot(5.0, 3.0), 0.05);
    }
  }
}

// Section 5.2: a symmetric U-trap straight ahead. IM-AVM passes it with one transient lateral
// intent and no collision; the APF baseline does not reach the goal in the same time.
TEST(Scenario, UTrapImavmPassesApfDoesNot) {
  const fs::path out = scratch("u_trap");
  const RunSummary im = run("u_trap.yaml", {}, out / "imavm");
  EXPECT_TRUE(im.success);
  EXPECT_EQ(im.collisions, 0);
  EXPECT_GT(im.min_clearance_m, 0.05);
  const RunSummary apf = run("u_trap.yaml", {"controller=apf"}, out / "apf");
  EXPECT_FALSE(apf.success);
  EXPECT_DOUBLE_EQ(apf.sim_time_s, 90.0);  // ran the whole duration without reaching it
}

// A trap wider than the formation's pocket width: the formation enters and stalls, the deadlock
// detector confirms it (D_lock > D_th for T_trig) and the escape takes over; alpha = 1 and the
// avoidance force is blocked during ESCAPE, the guidance force has the magnitude k_guide; the
// formation leaves the trap and reaches the goal. (Before the net-progress index and the
// boundary-following escape, docs/equations.md, “Deadlocks the one-second indices miss” and “Leaving a trap
// instead of looping”, this took exactly one escape and the operator's own steering; the count is now a
// figure of docs/results.md, not a claim.)
TEST(Scenario, DeepTrapTriggersEscapeAndTheFormationLeavesIt) {
  const fs::path out = scratch("u_trap_escape");
  const RunSummary s = run("u_trap_escape.yaml", {}, out);
  EXPECT_GE(s.escape_activations, 1);
  EXPECT_EQ(s.collisions, 0);
  EXPECT_TRUE(s.success);
  const fs::path csv = out / "u_trap_escape" / "signals.csv";
  const auto mode = column(csv, "mode"), alpha = column(csv, "alpha"), D = column(csv, "D_lock");
  const auto fax = column(csv, "F_avoid_x"), fay = column(csv, "F_avoid_y");
  const auto fgx = column(csv, "F_guide_x"), fgy = column(csv, "F_guide_y");
  std::size_t first = mode.size();
  for (std::size_t i = 0; i < mode.size(); ++i) {
    if (mode[i] > 0.5) {
      first = std::min(first, i);
      EXPECT_EQ(alpha[i], 1.0);
      EXPECT_EQ(fax[i], 0.0);
      EXPECT_EQ(fay[i], 0.0);
      EXPECT_NEAR(std::hypot(fgx[i], fgy[i]), 0.25, 1e-6);  // k_guide (Table 1)
    }
  }
  ASSERT_LT(first, mode.size());
  for (std::size_t i = 0; i < first; ++i) EXPECT_LT(alpha[i], 1.0) << i;  // shared control until then
  // the 30 control ticks (1.5 s) up to and including the one that entered ESCAPE were above D_th
  for (std::size_t i = first - 29; i <= first; ++i) EXPECT_GT(D[i], 0.5) << i;
  EXPECT_LE(D[first - 30], 0.5);
}

// The same trap with a 270-degree LiDAR, noisy odometry and a slow, jittery, lossy channel
// (300 ms each way): still no collision, and the operator port stays passive.
TEST(Scenario, UTrapWithLimitedSensingAndDelay) {
  const fs::path out = scratch("u_trap_hard");
  const RunSummary s = run(
      "u_trap.yaml",
      {"sensors.lidar.fov=4.712", "sensors.odometry.noise=0.01", "sensors.odometry.velocity_noise=0.02",
       "channel.forward_delay=0.3", "channel.backward_delay=0.3", "channel.jitter=0.05", "channel.loss=0.1"},
      out);
  EXPECT_TRUE(s.success);
  EXPECT_EQ(s.collisions, 0);
  EXPECT_GT(s.max_rtt_s, 0.6);  // the RTT is measured from echoed stamps
  EXPECT_GE(s.min_passivity_margin_j, -1e-9);
}

// Section 5.3: a corridor narrower than the formation's footprint. sigma drops below 1 inside,
// stays in [sigma_min, 1], and returns to 1 after; no collision.
TEST(Scenario, CorridorCompressesAndRecovers) {
  const fs::path out = scratch("corridor");
  const RunSummary s = run("corridor.yaml", {}, out);
  EXPECT_TRUE(s.success);
  EXPECT_EQ(s.collisions, 0);
  const auto sigma = column(out / "corridor" / "signals.csv", "sigma");
  const auto x = column(out / "corridor" / "signals.csv", "leader_x");
  double inside = 1.0;
  for (std::size_t i = 0; i < sigma.size(); ++i) {
    EXPECT_GE(sigma[i], 0.35 - 1e-12);
    EXPECT_LE(sigma[i], 1.0 + 1e-12);
    if (x[i] > 6.0 && x[i] < 9.0) inside = std::min(inside, sigma[i]);
  }
  EXPECT_LT(inside, 0.8);
  EXPECT_GT(sigma.back(), 0.99);  // recovered after the corridor
}

// Eq. (12) with a time-varying delay: T(t) = T0 + A sin(2 pi t / P) on both directions. The RTT
// the master measures from the echoed stamps follows it: it swings over about 2 x 2A around 2 T0
// (plus up to one control period of hold), and the run stays passive.
TEST(Scenario, TimeVaryingDelayIsMeasuredByTheMaster) {
  const fs::path out = scratch("tvdelay");
  const RunSummary s = run("u_trap.yaml",
                           {"duration=12", "channel.forward_delay=0.1", "channel.backward_delay=0.1",
                            "channel.delay_amplitude=0.08", "channel.delay_period=3"},
                           out);
  const auto rtt = column(out / "u_trap/signals.csv", "rtt");
  ASSERT_GT(rtt.size(), 200u);
  const auto [lo, hi] = std::minmax_element(rtt.begin() + 40, rtt.end());
  EXPECT_LT(*lo, 0.2 - 0.1);           // the trough: 2 (T0 - A) = 0.04 s plus the hold
  EXPECT_GT(*hi, 0.2 + 0.1);           // the crest: 2 (T0 + A) = 0.36 s
  EXPECT_LE(*hi, 0.36 + 0.05 + 1e-6);  // never more than the crest and one control period
  EXPECT_GE(s.min_passivity_margin_j, 0.0);
}

// Section 5.4: the long course (U opening, corridor, long wall) with two brief lateral intents:
// IM-AVM reaches the goal with zero collisions, compressing in the corridor, the followers with the
// leader (no follower-leader segment through an obstacle, formation error under half the slot
// spacing); APF stalls at the U with the same operator (no persistent correction).
TEST(Scenario, ComprehensiveCourseImavmCompletesApfStalls) {
  const fs::path out = scratch("comprehensive");
  const RunSummary s = run("comprehensive.yaml", {}, out / "imavm");
  EXPECT_TRUE(s.success);
  EXPECT_EQ(s.collisions, 0);
  EXPECT_LT(s.sigma_min, 0.95);  // compressed in the 2.25 m corridor
  EXPECT_GE(s.sigma_min, 0.35 - 1e-12);
  EXPECT_EQ(s.formation_split_s, 0.0);
  EXPECT_LT(s.formation_rms_m, 0.5);
  const auto x = column(out / "imavm/comprehensive/signals.csv", "leader_x");
  EXPECT_GT(x.back(), 35.0);
  const RunSummary apf = run("comprehensive.yaml", {"controller=apf"}, out / "apf");
  EXPECT_FALSE(apf.success);
  const auto xa = column(out / "apf/comprehensive/signals.csv", "leader_x");
  EXPECT_LT(*std::max_element(xa.begin(), xa.end()), 8.0);  // held at the U opening
}

// Section 5.5: four robots (three followers) pass the U-trap and the pillars with zero collisions
// and restore their formation: every follower ends within 0.25 m of its slot or, released from
// single file past the last pillar shortly before the goal, is closing in on it over the whole last
// second (its error falling at every step).
// Real sensors on the comprehensive course: two 270 deg scanners at bumper height on opposite
// corners of every robot, merged, with the unseen_space stage. The formation completes the course
// without a contact, and the robots' scans are the merged ones (the resolved scenario lists the two).
TEST(Scenario, TwoCornerScannersCompleteTheComprehensiveCourse) {
  const fs::path out = scratch("two_scanners");
  const RunSummary s = run("two_scanners.yaml", {}, out);
  EXPECT_TRUE(s.success);
  EXPECT_EQ(s.collisions, 0);
  const std::string resolved = slurp(out / "two_scanners/scenario.yaml");
  EXPECT_NE(resolved.find("pose: [-0.25, -0.2, -2.3562]"), std::string::npos) << resolved;
}

TEST(Scenario, FourRobotsKeepTheirFormation) {
  const fs::path out = scratch("four");
  const RunSummary s = run("four_robots.yaml", {}, out);
  EXPECT_TRUE(s.success);
  EXPECT_EQ(s.collisions, 0);
  for (const char* f : {"f1", "f2", "f3"}) {
    const auto e = column(out / "four_robots/signals.csv", std::string(f) + "_formation_err");
    ASSERT_GT(e.size(), 200u);
    if (e.back() >= 0.25) {
      for (std::size_t i = e.size() - 20; i < e.size(); ++i)
        EXPECT_LT(e[i], e[i - 1]) << f << " at row " << i;
    }
    // and it was kept before the obstacles too (the first 8 s, at 20 Hz)
    for (std::size_t i = 40; i < 160 && i < e.size(); ++i) EXPECT_LT(e[i], 0.2) << f << " at row " << i;
  }
}

// Beyond the paper's four robots: sixteen followers in a 4 x 4 grid driven past a post on the
// centre line, a second post and a box reach the goal with no contact of any kind (the followers
// see each other on the LiDAR and through the safety filter's robot barriers), the footprints
// never closer than the filter's margin allows.
TEST(Scenario, SixteenFollowersPassWithoutContact) {
  const fs::path out = scratch("sixteen");
  const RunSummary s = run("sixteen.yaml", {}, out);
  EXPECT_TRUE(s.success);
  EXPECT_EQ(s.contacts_leader_obstacle, 0);
  EXPECT_EQ(s.contacts_follower_obstacle, 0);
  EXPECT_EQ(s.contacts_robot_robot, 0);
  EXPECT_GT(s.min_robot_separation_m, 0.0);
  EXPECT_GT(s.min_clearance_m, 0.0);
  EXPECT_EQ(column(out / "sixteen/signals.csv", "f16_x").size(),
            column(out / "sixteen/signals.csv", "t").size());
}

// Formation-level passage choice (issue 14): a wall across the path and an open U-trap, both
// wider than any of the formations, and a post 1.6 m across, each off the leader's line so that
// one side is nearer; a naive goal-seeking operator behind them; each run lasts until the
// formation has arrived (goal.formation_tolerance). Every follower passes the obstacle on the
// leader's side, the whole formation arrives, and nobody touches anything: with 1, 2 and 4
// followers, for operator seeds 3-5 (seeds 1-20 all pass: measured with imavm_sim on these
// scenarios). The slots are laid along the leader's trail (docs/equations.md, “The followers' slots lie along
// the leader's trail”); with the rigid slots of Eq. (16) the rear-right one of 4 went round the U-trap's
// other end. The 16-follower grid keeps Eq. (16) (formation.trail_max_followers), seed 3: it keeps the side
// the leader last took (“The followers keep the side the leader last took”; before it two to five of sixteen
// went round the wall's other end in 16 of operator seeds 1-20), and, with formation.trail_sight: 1
// (“Following the trail out of sight”, the default), a follower whose slot is hidden follows the leader's
// trail (without it one to three of the rear rows were still short of the wall when the run ended in 12 seeds
// of 20). Its sight tests remember what a teammate hides (“A follower remembers what a teammate hides”):
// without that, at the U-trap, f13 took the other side in 4 seeds of 20 and one to four followers were held
// inside the trap's mouth, pulling at slots that looked in sight through the trap's far wall, in 7 (seed 3
// among them); with it every follower passes on the leader's side and the formation arrives in all 20 seeds,
// at the wall and at the post too (the grid is split for 7.5-10.8 s while it goes round the post).
TEST(Scenario, FollowersPassWideObstaclesOnTheLeadersSide) {
  const std::vector<std::vector<V2>> formations = {
      {{-1.0, 0.0}}, {{-1.0, 0.8}, {-1.0, -0.8}}, {{-1.0, 0.8}, {-1.0, -0.8}, {-2.0, 0.8}, {-2.0, -0.8}}, {}};
  std::vector<V2> grid;
  for (int r = 1; r <= 4; ++r)
    for (double y : {-1.8, -0.6, 0.6, 1.8}) grid.push_back(V2(-1.2 * r, y));
  struct Obstacle {
    std::string kind, yaml;
    double centre_y;  ///< the obstacle's centre line: the side a robot passes on
  };
  const std::vector<Obstacle> obstacles = {
      {"wall", "    - {type: wall, points: [[8.0, -3.5], [8.0, 5.0]], thickness: 0.15}\n", 0.9},
      {"u_trap",
       "    - {type: wall, points: [[6.0, 3.4], [9.0, 3.4], [9.0, -2.2], [6.0, -2.2]], thickness: 0.15}\n",
       0.9},
      {"post", "    - {type: cylinder, center: [8.0, 0.3], radius: 0.8}\n", 0.3}};
  for (std::size_t f = 0; f < formations.size(); ++f) {
    const std::vector<V2>& offsets = f + 1 < formations.size() ? formations[f] : grid;
    for (const Obstacle& ob : obstacles) {
      const std::string& kind = ob.kind;
      const double centre_y = ob.centre_y;
      for (const int seed : offsets.size() > 4 ? std::vector<int>{3} : std::vector<int>{3, 4, 5}) {
        std::ostringstream y;
        y << "name: side_" << kind << "_" << offsets.size() << "\nduration: 110.0\nseed: " << seed << "\n"
          << "formation:\n  leader: {pose: [0.0, 0.0, 0.0]}\n  followers:\n";
        for (const V2& o : offsets) y << "    - {offset: [" << o.x() << ", " << o.y() << "]}\n";
        y << "world:\n  obstacles:\n"
          << ob.yaml
          << "operator: {type: goal, goal: [18.0, 0.0], speed: 0.5, reaction_time: 0.3, noise: 0.02, "
             "force_yield: 0.3}\n"
          << "goal: {position: [18.0, 0.0], radius: 1.5, formation_tolerance: 0.5}\ncontroller: imavm\n"
          << "channel: {forward_delay: 0.05, backward_delay: 0.05, jitter: 0.0, loss: 0.0}\n";
        const fs::path out =
            scratch("side_" + kind + std::to_string(offsets.size()) + "_s" + std::to_string(seed));
        const RunSummary sum = run_text(y.str(), out);
        const std::string what =
            kind + " with " + std::to_string(offsets.size()) + " followers, seed " + std::to_string(seed);
        EXPECT_TRUE(sum.success) << what;
        EXPECT_EQ(sum.collisions, 0) << what;
        EXPECT_GE(sum.formation_arrival_s, 0.0) << what << ": the formation did not arrive";
        // the side of the obstacle's centre line on which each robot last crosses x = 8
        // forwards: the crossing that passes the obstacle (a robot that went into the U-trap crossed
        // it inside first, then backed out)
        const fs::path csv = out / ("side_" + kind + "_" + std::to_string(offsets.size())) / "signals.csv";
        auto side = [&](const std::string& who) {
          const std::vector<double> x = column(csv, who + "_x"), yv = column(csv, who + "_y");
          int last = 0;  // 0: never crossed
          for (std::size_t k = 1; k < x.size(); ++k)
            if (x[k - 1] < 8.0 && x[k] >= 8.0) last = yv[k] > centre_y ? 1 : -1;
          return last;
        };
        const int leader = side("leader");
        ASSERT_NE(leader, 0) << what;
        for (std::size_t i = 1; i <= offsets.size(); ++i)
          EXPECT_EQ(side("f" + std::to_string(i)), leader) << what << ": f" << i;
      }
    }
  }
}

// Single file through a passage narrower than the formation at sigma_min (issue 14, “The followers' slots lie
// along the leader's trail”): a wall across the way with a 1.0 m gap (d_off + sigma_min w_nom = 1.36 m), a
// line of two and a wedge of three behind the leader, the naive goal operator aiming through the gap. Every
// robot passes through the gap, one at a time (no two inside the wall's band |x - 8| < 0.5 m at once), in the
// order of the column, nobody touches anything, and no follower ever loses sight of the leader round the wall
// (formation_split_s = 0). With the rigid slots of Eq. (16) (formation.trail = 0) the line of two is split
// for 8.9 s. Five seeds of the operator's noise and the channel each: until the net-progress index stopped
// counting while the way ahead is open (docs/equations.md, “Slow is not stuck”), the leader crawling into the
// gap's mouth was judged stuck in 8 of 16 seeds and escaped round the wall's far end.
TEST(Scenario, AFormationPassesANarrowGapInSingleFile) {
  const std::vector<std::vector<V2>> formations = {{{-1.2, 0.7}, {-1.2, -0.7}},
                                                   {{-1.0, 0.8}, {-1.0, -0.8}, {-2.0, 0.0}}};
  for (const auto& offsets : formations)
    for (int seed = 1; seed <= 5; ++seed) {
      std::ostringstream y;
      const std::string name =
          "single_file_" + std::to_string(offsets.size()) + "_seed" + std::to_string(seed);
      y << "name: " << name << "\nduration: 80.0\nseed: " << seed << "\n"
        << "formation:\n  leader: {pose: [0.0, 0.0, 0.0]}\n  followers:\n";
      for (const V2& o : offsets) y << "    - {offset: [" << o.x() << ", " << o.y() << "]}\n";
      y << "world:\n  obstacles:\n"
        << "    - {type: wall, points: [[8.0, 0.5], [8.0, 6.0]], thickness: 0.15}\n"
        << "    - {type: wall, points: [[8.0, -0.5], [8.0, -6.0]], thickness: 0.15}\n"
        << "operator: {type: goal, goal: [16.0, 0.0], speed: 0.5, reaction_time: 0.3, noise: 0.02, "
           "force_yield: 0.3}\n"
        << "goal: {position: [16.0, 0.0], radius: 1.0}\ncontroller: imavm\n"
        << "channel: {forward_delay: 0.05, backward_delay: 0.05, jitter: 0.0, loss: 0.0}\n";
      const fs::path out = scratch(name);
      const RunSummary sum = run_text(y.str(), out);
      EXPECT_TRUE(sum.success) << name;
      EXPECT_EQ(sum.collisions, 0) << name;
      EXPECT_EQ(sum.formation_split_s, 0.0) << name;
      const fs::path csv = out / name / "signals.csv";
      std::vector<std::string> who = {"leader"};
      for (std::size_t i = 1; i <= offsets.size(); ++i) who.push_back("f" + std::to_string(i));
      std::vector<std::vector<double>> x, yy;
      for (const auto& w : who) {
        x.push_back(column(csv, w + "_x"));
        yy.push_back(column(csv, w + "_y"));
      }
      std::vector<double> crossed(who.size(), -1);
      for (std::size_t k = 1; k < x[0].size(); ++k) {
        int inside = 0;
        for (std::size_t r = 0; r < who.size(); ++r) {
          inside += std::abs(x[r][k] - 8.0) < 0.5;
          if (x[r][k - 1] < 8.0 && x[r][k] >= 8.0 && crossed[r] < 0) {
            crossed[r] = double(k);
            EXPECT_LT(std::abs(yy[r][k]), 0.5) << name << ": " << who[r] << " crossed outside the gap";
          }
        }
        ASSERT_LE(inside, 1) << name << ": two robots in the gap at row " << k;
      }
      for (std::size_t r = 0; r < who.size(); ++r) ASSERT_GT(crossed[r], 0) << name << ": " << who[r];
      // the column's order: f1 (left-front) before f2, the rear follower last
      for (std::size_t r = 1; r + 1 < who.size(); ++r) EXPECT_LT(crossed[r], crossed[r + 1]) << name;
      EXPECT_LT(crossed[0], crossed[1]) << name;
    }
}

// Section 5.1: the operator's intent reaches the slave through the virtual device (Eq. (10)), the
// dead-zone and Gamma mapping (Eqs. (7), (11)) and the delayed channel (Eq. (12)): once settled,
// the delayed command equals the intent in both axes, forwards and backwards.
TEST(Scenario, TeleoperationMappingFollowsTheIntent) {
  const fs::path out = scratch("mapping");
  run("mapping.yaml", {}, out);
  const fs::path csv = out / "mapping" / "signals.csv";
  const auto t = column(csv, "t");
  const auto il = column(csv, "intent_long"), it = column(csv, "intent_lat");
  const auto cl = column(csv, "cmd_long"), ct = column(csv, "cmd_lat");
  int settled = 0;
  for (std::size_t i = 20; i < t.size(); ++i) {
    // intent constant over the last 1.0 s (20 ticks): the command must have caught up
    bool steady = true;
    for (std::size_t j = i - 20; j < i; ++j) steady &= il[j] == il[i] && it[j] == it[i];
    if (!steady) continue;
    EXPECT_NEAR(cl[i], il[i], 0.02) << "t = " << t[i];
    EXPECT_NEAR(ct[i], it[i], 0.02) << "t = " << t[i];
    ++settled;
  }
  EXPECT_GT(settled, 300);
  const auto vx = column(csv, "leader_vx");
  EXPECT_LT(*std::min_element(vx.begin(), vx.end()), -0.2);  // the reverse command drove it back
}

// The same scenario and seed give byte-identical signals and resolved scenario; the summary
// differs only in its two wall-clock keys.
// The master station on a lost feedback link (imavm_master's watchdog): the environment force
// F*_env fades linearly to exactly zero over fade_s, although stale feedback keeps coming, so the
// hand feels the injected damping only; the passivity margin stays non-negative; when the link is
// found again the force fades back in over the same time.
TEST(MasterStation, ALostFeedbackLinkFadesTheForceOutAndBackIn) {
  const Scenario sc = load_scenario(kSource + "/config/scenarios/u_trap.yaml", {}, kParams);
  SimParams sp = sc.params;
  sp.finalize();
  VirtualDevice device(sc, sp);
  const double dt = 1e-3, fade = 0.1;
  MasterStation m(master_station_params(sp, fade), device, dt, 0.1);
  Feedback fb;
  fb.F = V2(-3.0, 1.5);
  double t = 0;
  auto tick = [&](bool with_feedback) {
    m.step(t, with_feedback ? &fb : nullptr);
    t += dt;
  };
  for (int k = 0; k < 1000; ++k) tick(k % 50 == 0);  // the 20 Hz feedback of a live link
  ASSERT_EQ(m.feedback_gain(), 1.0);
  // live: the received force, less the Smith predictor's correction for the hand's motion
  const double received = fb.F.norm();
  ASSERT_NEAR(m.rendered_force().norm(), received, 0.15 * received);

  m.set_feedback_lost(true);
  for (int n = 1; n <= 100; ++n) {
    tick(n % 50 == 0);
    ASSERT_NEAR(m.feedback_gain(), 1.0 - n * dt / fade, 1e-9) << n;
  }
  for (int n = 0; n < 500; ++n) {
    tick(n % 50 == 0);
    ASSERT_EQ(m.feedback_gain(), 0.0) << n;
    ASSERT_EQ(m.rendered_force().norm(), 0.0) << n;
  }
  EXPECT_GE(m.min_passivity_margin(), -1e-9);

  m.set_feedback_lost(false);
  for (int n = 1; n <= 100; ++n) {
    tick(n % 50 == 0);
    ASSERT_NEAR(m.feedback_gain(), std::min(1.0, n * dt / fade), 1e-9) << n;
  }
  for (int n = 0; n < 500; ++n) tick(n % 50 == 0);
  EXPECT_EQ(m.feedback_gain(), 1.0);
  EXPECT_NEAR(m.rendered_force().norm(), received, 0.15 * received);
  EXPECT_THROW(MasterStation(master_station_params(sp, 0.0), device, dt, 0.1), imavm::Error);
}

namespace {

/// A device that records, at each read(), the leader pose of the last feedback it observe()d (what
/// the operator is shown), `start` before the first.
class RecordingDevice final : public HapticDevice {
 public:
  explicit RecordingDevice(const imavm::Pose2<double>& start) : seen_(start) {}
  const char* name() const override { return "recording"; }
  void observe(const Feedback& fb) override { seen_ = fb.leader; }
  DeviceSample read(double) override {
    shown.push_back(seen_.p_W.x());
    DeviceSample s;
    s.x = V2(0.02, 0.0);  // a steady push forward
    return s;
  }
  void command(const V2&, const V2&, double) override {}
  V2 position() const override { return V2(0.02, 0.0); }
  V2 velocity() const override { return V2::Zero(); }
  V2 force() const override { return V2::Zero(); }
  std::vector<double> shown;

 private:
  imavm::Pose2<double> seen_;
};

/// A transport that logs every call of a tick and loops the master's commands to the slave and
/// the slave's feedback to the master with no delay; the feedback's leader pose is replaced by a
/// marker (its x = the tick it was sent at), so the operator's view can be traced.
struct RecordingTransport {
  long end_at = -1;            ///< poll() returns false at this tick
  bool serve_commands = true;  ///< false: command() never has one (a master in the other process)
  Command fixed;               ///< served when no master is in the process
  bool master_here = true;
  std::vector<std::string> calls;
  std::vector<double> echoes, stamps_served;
  bool have_cmd = false, have_fb = false, fb_new = false;
  Command last_cmd;
  Feedback last_fb;

  bool poll(long k, double) {
    calls.push_back("poll " + std::to_string(k));
    return k != end_at;
  }
  const Feedback* feedback(double) {
    calls.push_back("feedback");
    const bool f = fb_new;
    fb_new = false;
    return f ? &last_fb : nullptr;
  }
  void send_command(long, double, const Command& c) {
    calls.push_back("send_command");
    last_cmd = c;
    have_cmd = true;
  }
  const Command* command(double) {
    calls.push_back("command");
    const Command* c = master_here ? (have_cmd ? &last_cmd : nullptr) : (serve_commands ? &fixed : nullptr);
    stamps_served.push_back(c ? c->stamp : -1.0);
    return c;
  }
  void send_feedback(long k, double, const Feedback& f) {
    calls.push_back("send_feedback");
    echoes.push_back(f.echo_stamp);
    last_fb = f;
    last_fb.leader.p_W = V2(double(k), 0.0);
    fb_new = true;
  }
  void idle(long, double) { calls.push_back("idle"); }
};

struct CountingClock {
  double dt;
  long waits = 0;
  double time(long k) const { return double(k) * dt; }
  double period() const { return dt; }
  void wait() { ++waits; }
};

}  // namespace

// The one loop of imavm_sim, imavm_slave and imavm_master (imavm/teleop/loop.hpp): the order of a tick,
// the control step every control_ratio() ticks, the slave echoing the stamp of the command it
// used, the operator shown the leader pose of the newest feedback (and the start before any), a
// transport ending the run before the tick's stations run, and the operator's figures from the
// commands when the master is in the other process.
TEST(TeleopLoop, OneTickOrderForEveryProcess) {
  const Scenario sc = load_scenario(kSource + "/config/scenarios/u_trap.yaml", {"duration=1"}, kParams);
  RunOptions opt;
  opt.write = false;
  std::mt19937_64 noise(sc.seed);
  SlaveStation slave(sc, noise, opt);
  SimParams sp = sc.params;
  sp.finalize();
  RecordingDevice device(sc.leader_pose);
  MasterStation master(master_station_params(sp), device, slave.dt(), 0.1);
  const int ratio = slave.control_ratio();
  ASSERT_GT(ratio, 1);

  RecordingTransport tr;
  tr.end_at = 5 * ratio + 3;
  CountingClock clock{slave.dt()};
  const imavm::TeleopRecord rec = imavm::run_teleop(
      imavm::TeleopStations<SlaveStation, MasterStation>{&slave, &master}, tr, clock, slave.steps());
  EXPECT_TRUE(rec.ended_by_transport);
  EXPECT_EQ(rec.ticks, tr.end_at);
  EXPECT_EQ(clock.waits, tr.end_at);
  // the calls, tick by tick
  std::vector<std::string> want;
  for (long k = 0; k <= tr.end_at; ++k) {
    want.push_back("poll " + std::to_string(k));
    if (k == tr.end_at) break;  // nothing of the tick runs after a false poll
    want.push_back("feedback");
    want.push_back("send_command");
    if (k % ratio == 0) {
      want.push_back("command");
      want.push_back("send_feedback");
    } else {
      want.push_back("idle");
    }
  }
  EXPECT_EQ(tr.calls, want);
  // the slave echoes the stamp of the command it used: the master's tick time, zero delay here
  ASSERT_EQ(tr.echoes.size(), 6u);
  for (std::size_t i = 0; i < tr.echoes.size(); ++i) EXPECT_DOUBLE_EQ(tr.echoes[i], tr.stamps_served[i]) << i;
  EXPECT_DOUBLE_EQ(tr.echoes[1], double(ratio) * slave.dt());
  // the operator is shown the start until the first feedback arrives (tick 1), then the pose of
  // the newest feedback (marked with the tick it was sent at)
  ASSERT_EQ(device.shown.size(), std::size_t(tr.end_at));
  EXPECT_DOUBLE_EQ(device.shown[0], sc.leader_pose.p_W.x());
  for (long k = 1; k < tr.end_at; ++k)
    EXPECT_DOUBLE_EQ(device.shown[std::size_t(k)], double(((k - 1) / ratio) * ratio)) << k;
  EXPECT_EQ(rec.min_passivity_margin, master.min_passivity_margin());

  // the master in the other process: the slave's figures from the commands it received, one
  // control period each; before the first command the slave runs on none (echo < 0)
  std::mt19937_64 noise2(sc.seed);
  SlaveStation slave2(sc, noise2, opt);
  RecordingTransport remote;
  remote.master_here = false;
  remote.fixed.stamp = 0.25;
  remote.fixed.telemetry.intent = V2(0.3, -0.2);
  remote.fixed.telemetry.passivity_margin = 0.7;
  remote.end_at = 4 * ratio;
  const imavm::TeleopRecord r2 = imavm::run_teleop(
      imavm::TeleopStations<SlaveStation, MasterStation>{&slave2, nullptr}, remote, clock, slave2.steps());
  EXPECT_EQ(std::count(remote.calls.begin(), remote.calls.end(), "feedback"), 0);
  EXPECT_NEAR(r2.operator_lateral_effort, 4 * 0.2 * ratio * slave2.dt(), 1e-12);
  EXPECT_DOUBLE_EQ(r2.min_passivity_margin, 0.7);
  for (double e : remote.echoes) EXPECT_DOUBLE_EQ(e, 0.25);
  remote.calls.clear();
  remote.echoes.clear();
  remote.serve_commands = false;
  remote.end_at = -1;
  std::mt19937_64 noise3(sc.seed);
  SlaveStation slave3(sc, noise3, opt);
  const imavm::TeleopRecord r3 = imavm::run_teleop(
      imavm::TeleopStations<SlaveStation, MasterStation>{&slave3, nullptr}, remote, clock, 3 * ratio);
  EXPECT_FALSE(r3.ended_by_transport);
  EXPECT_EQ(r3.ticks, 3 * ratio);
  for (double e : remote.echoes) EXPECT_LT(e, 0.0);
  EXPECT_EQ(r3.operator_lateral_effort, 0.0);
}

// Closed-loop safety on the real physics (ODE, the velocity loop, disturbances): one robot driven
// at 0.3, 0.5 and 0.8 m/s, head-on and at +-30 degrees, past a wall's end, a box's corner and a
// cylinder, and pushed into the corner of a pocket. The safety filter keeps its margin d_safe to
// within one control step's travel (docs/equations.md, “Theorem 2 for the rectangular robot”): clearance >=
// d_safe - v dt.
TEST(Scenario, SlidingPastWallEndsCornersAndCirclesKeepsTheMargin) {
  const fs::path dir = scratch("slide");
  const SimParams defaults;
  const double d_safe = defaults.leader.safety.d_safe, dt = defaults.leader.dt;
  const char* obstacles[] = {
      "{type: wall, points: [[3.0, 0.35], [3.0, 6.0]], thickness: 0.15}",
      "{type: box, center: [3.5, 0.6], size: [1.0, 1.0], yaw: 0.5}",
      "{type: cylinder, center: [3.0, 0.2], radius: 0.4}",
      "{type: wall, points: [[2.0, 1.0], [3.5, 1.0], [3.5, -1.0], [2.0, -1.0]], thickness: 0.15}"};
  int runs = 0;
  for (const char* ob : obstacles) {
    for (double speed : {0.3, 0.5, 0.8}) {
      for (double ang : {-0.52, 0.0, 0.52}) {
        std::ostringstream y;
        y << "name: slide\nduration: " << 6.0 / speed + 5.0 << "\nformation: {followers: []}\n"
          << "world: {obstacles: [" << ob << "]}\n"
          << "operator: {type: script, commands: [{t: 0, v: [" << speed * std::cos(ang) << ", "
          << speed * std::sin(ang) << "]}]}\ndisturbance: {force: 1.0, torque: 0.1}\n";
        const fs::path f = dir / "s.yaml";
        std::ofstream(f) << y.str();
        const Scenario sc = load_scenario(f.string(), {}, kParams);
        RunOptions opt;
        opt.write = false;
        const RunSummary s = run_scenario(sc, opt);
        EXPECT_EQ(s.contacts_leader_obstacle, 0) << ob << " at " << speed << " m/s, " << ang << " rad";
        EXPECT_GE(s.min_clearance_leader_m, d_safe - speed * dt)
            << ob << " at " << speed << " m/s, " << ang << " rad";
        ++runs;
      }
    }
  }
  EXPECT_EQ(runs, 36);
}

// Unknown is not free, in closed loop (real ODE physics): a robot whose one 270 deg scanner faces
// forward is told to back up at 0.3-0.8 m/s towards walls, boxes and posts behind it that it has
// never seen (the rear quarter is blind). With the unseen_space stage it never touches one; without
// it (the same scans, the filter blind to what it cannot see) it backs into them.
TEST(Scenario, ABlindRobotDoesNotBackIntoWhatItHasNotSeen) {
  const fs::path dir = scratch("blind_back");
  const char* behind[] = {"{type: wall, points: [[-1.0, -3.0], [-1.0, 3.0]], thickness: 0.15}",
                          "{type: box, center: [-1.2, 0.3], size: [0.6, 0.8], yaw: 0.3}",
                          "{type: cylinder, center: [-1.0, -0.2], radius: 0.25}"};
  int kept = 0, hit_without = 0, runs = 0;
  for (const char* ob : behind) {
    for (double speed : {0.3, 0.5, 0.8}) {
      for (double ang : {-0.3, 0.0, 0.3}) {
        for (const char* controller : {"imavm", "imavm-unseen_space"}) {
          std::ostringstream y;
          y << "name: blind\nduration: 8\nformation: {followers: []}\ncontroller: " << controller
            << "\nworld: {obstacles: [" << ob << "]}\n"
            << "operator: {type: script, commands: [{t: 0, v: [" << -speed * std::cos(ang) << ", "
            << speed * std::sin(ang) << "]}]}\nsensors: {layout: front270}\n";
          const fs::path f = dir / "s.yaml";
          std::ofstream(f) << y.str();
          RunOptions opt;
          opt.write = false;
          const RunSummary s = run_scenario(load_scenario(f.string(), {}, kParams), opt);
          if (std::string(controller) == "imavm") {
            EXPECT_EQ(s.contacts_leader_obstacle, 0) << ob << " at " << speed << " m/s, " << ang << " rad";
            kept += s.contacts_leader_obstacle == 0;
          } else {
            hit_without += s.contacts_leader_obstacle > 0;
          }
          ++runs;
        }
      }
    }
  }
  EXPECT_EQ(runs, 54);
  EXPECT_EQ(kept, 27);
  EXPECT_GE(hit_without, 20) << "without the stage the robot should back into what it cannot see";
}

// Turn first, then back up (the unseen_space stage's escape), in closed loop: a robot whose one
// 270 deg scanner (at its centre, the rear quarter blind) starts at the closed end of a pocket
// facing into it, its goal behind it, so that its way out lies in space it has never seen. Over
// pockets 1.4-2.0 m wide and start yaws of -0.3-0.3 rad it turns until the way out is seen, backs
// out and reaches the goal without a contact; without the turn (visibility.look false) the unseen
// space holds it in the pocket every time.
TEST(Scenario, ABlindRobotTurnsToSeeBeforeItBacksUp) {
  const fs::path dir = scratch("turn_first");
  int out_with = 0, out_without = 0, runs = 0;
  for (double half : {0.7, 0.8, 1.0}) {
    for (double yaw : {-0.3, 0.0, 0.3}) {
      for (const char* look : {"true", "false"}) {
        std::ostringstream y;
        y << "name: pocket\nduration: 60\nformation: {leader: {pose: [5.3, 0.0, " << yaw
          << "]}, followers: []}\nworld: {obstacles: [{type: wall, points: [[3.0, " << half << "], [6.0, "
          << half << "], [6.0, " << -half << "], [3.0, " << -half << "]], thickness: 0.15}]}\n"
          << "operator: {type: goal, goal: [0.0, 0.0], speed: 0.5}\ngoal: {position: [0.0, 0.0], radius: "
             "0.5}\n"
          << "sensors: {lidars: [{pose: [0, 0, 0], fov: 4.712, beams: 270, over_chassis: true}]}\n"
          << "params: {visibility: {look: " << look << "}}\n";
        const fs::path f = dir / "s.yaml";
        std::ofstream(f) << y.str();
        RunOptions opt;
        opt.write = false;
        const RunSummary s = run_scenario(load_scenario(f.string(), {}, kParams), opt);
        EXPECT_EQ(s.contacts_leader_obstacle, 0)
            << "half width " << half << ", yaw " << yaw << ", look " << look;
        if (std::string(look) == "true") {
          EXPECT_TRUE(s.success) << "half width " << half << ", yaw " << yaw;
          out_with += s.success;
        } else {
          out_without += s.success;
        }
        ++runs;
      }
    }
  }
  EXPECT_EQ(runs, 18);
  EXPECT_EQ(out_with, 9);
  EXPECT_EQ(out_without, 0) << "without the turn the robot should not back into what it has not seen";
}

// The URDF's links fixed to base_link supply LiDAR poses (sensors.lidars[].link): the shipped
// robot's laser_* links give the front270 and two270 layouts' mounts (over the chassis when above
// its collision box); fixed joints compose along a chain; a tilted link, a link on a moving joint
// and an unknown name are bad input naming the key and the links there are.
TEST(Scenario, LidarsMountOnTheUrdfsFixedLinks) {
  const fs::path dir = scratch("urdf_links");
  const fs::path f = dir / "s.yaml";
  auto load = [&](const std::string& sensors, const std::string& robot = "") {
    std::ofstream(f) << "name: s\nduration: 1\n"
                     << (robot.empty() ? "" : "robot: " + robot + "\n") << "sensors:\n"
                     << sensors;
    return load_scenario(f.string(), {}, kParams);
  };
  const Scenario two = load("  lidars: [{link: laser_fl}, {link: laser_rr}]\n");
  Scenario ref = two;
  ref.lidars.clear();
  ref.sensor_layout = "two270";
  const auto rig = lidar_rig(ref, 0.25, 0.20);
  ASSERT_EQ(two.lidars.size(), 2u);
  ASSERT_EQ(rig.size(), 2u);
  for (std::size_t i = 0; i < 2; ++i) {
    EXPECT_NEAR(two.lidars[i].x, rig[i].x, 1e-12) << i;
    EXPECT_NEAR(two.lidars[i].y, rig[i].y, 1e-12) << i;
    EXPECT_NEAR(two.lidars[i].yaw, rig[i].yaw, 1e-9) << i;
    EXPECT_FALSE(two.lidars[i].over_chassis) << i;
  }
  const Scenario front = load("  lidars: [{link: laser_front, fov: 4.712, beams: 270}]\n");
  ASSERT_EQ(front.lidars.size(), 1u);
  EXPECT_NEAR(front.lidars[0].x, 0.25, 1e-12);
  EXPECT_NEAR(front.lidars[0].y, 0.0, 1e-12);
  EXPECT_TRUE(front.lidars[0].over_chassis);
  EXPECT_EQ(front.lidars[0].beams, 270);
  // a robot of its own: a mast yawed by 0.5 rad at (-0.1, 0.05), a scanner on it at 0.2 m along
  // the mast's x, yawed by 0.3 more; and a tilted one
  std::string urdf = slurp(kSource + "/urdf/mecanum.urdf");
  urdf.replace(
      urdf.rfind("</robot>"), 8,
      "<link name=\"mast\"/><link name=\"scanner\"/><link name=\"tilted\"/>"
      "<joint name=\"mast_joint\" type=\"fixed\"><parent link=\"base_link\"/><child link=\"mast\"/>"
      "<origin xyz=\"-0.1 0.05 0.3\" rpy=\"0 0 0.5\"/></joint>"
      "<joint name=\"scanner_joint\" type=\"fixed\"><parent link=\"mast\"/><child link=\"scanner\"/>"
      "<origin xyz=\"0.2 0 0\" rpy=\"0 0 0.3\"/></joint>"
      "<joint name=\"tilted_joint\" type=\"fixed\"><parent link=\"base_link\"/><child link=\"tilted\"/>"
      "<origin xyz=\"0 0 0.2\" rpy=\"0.2 0 0\"/></joint></robot>");
  const fs::path robot = dir / "robot.urdf";
  std::ofstream(robot) << urdf;
  const Scenario mast = load("  lidars: [{link: scanner}]\n", robot.string());
  ASSERT_EQ(mast.lidars.size(), 1u);
  EXPECT_NEAR(mast.lidars[0].x, -0.1 + 0.2 * std::cos(0.5), 1e-12);
  EXPECT_NEAR(mast.lidars[0].y, 0.05 + 0.2 * std::sin(0.5), 1e-12);
  EXPECT_NEAR(mast.lidars[0].yaw, 0.8, 1e-12);
  EXPECT_TRUE(mast.lidars[0].over_chassis);
  try {
    load("  lidars: [{link: tilted}]\n", robot.string());
    ADD_FAILURE() << "a tilted link was accepted";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("sensors.lidars[0].link: link 'tilted' is tilted"),
              std::string::npos)
        << e.what();
  }
  try {
    load("  lidars: [{link: nowhere}]\n", robot.string());
    ADD_FAILURE() << "an unknown link was accepted";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("(allowed: laser_fl, laser_front, laser_rr, mast, scanner, tilted)"),
              std::string::npos)
        << e.what();
  }
}

TEST(Scenario, DeterministicOutputs) {
  const fs::path out = scratch("determinism");
  run("corridor.yaml", {"duration=12"}, out / "a");
  run("corridor.yaml", {"duration=12"}, out / "b");
  EXPECT_EQ(slurp(out / "a/corridor/signals.csv"), slurp(out / "b/corridor/signals.csv"));
  EXPECT_EQ(slurp(out / "a/corridor/scenario.yaml"), slurp(out / "b/corridor/scenario.yaml"));
  auto strip = [](std::string s) {
    std::stringstream in(s), o;
    for (std::string l; std::getline(in, l);)
      if (l.find("wall_time_s") == std::string::npos && l.find("real_time_factor") == std::string::npos)
        o << l << '\n';
    return o.str();
  };
  EXPECT_EQ(strip(slurp(out / "a/corridor/summary.json")), strip(slurp(out / "b/corridor/summary.json")));
  EXPECT_GT(slurp(out / "a/corridor/signals.csv").size(), 10000u);
}

// The registry is the one list of bases: each name is unique, found by name, accepted by the
// loader and --help, and runs the paper's U-trap with its followers; a strategy that keeps the
// safety filter touches nothing, whatever else it does (Theorem 2 holds by the filter alone).
TEST(Strategies, EveryRegisteredStrategyIsListedLoadedAndRun) {
  const Proc help = sh(std::string(IMAVM_SIM_EXE) + " --help");
  ASSERT_EQ(help.code, 0);
  for (const imavm::StrategySpec* spec : imavm::kStrategyRegistry) {
    const std::string name = spec->name;
    EXPECT_EQ(imavm::find_base(spec->name), spec) << name;
    EXPECT_EQ(imavm::parse_strategy(name)->stages, spec->stages) << name;
    for (const imavm::StrategySpec* other : imavm::kStrategyRegistry) {
      if (other != spec) {
        EXPECT_NE(name, other->name);
      }
    }
    EXPECT_NE(help.out.find(name), std::string::npos) << name << " is not in --help";
    const RunSummary r =
        run("u_trap.yaml", {"controller=" + name, "duration=30"}, scratch("strategy_" + name));
    EXPECT_EQ(r.controller, name);
    EXPECT_TRUE(r.success || r.sim_time_s > 29.0) << name << ": neither reached the goal nor ran the 30 s";
    if (spec->has(imavm::Stage::safety_filter)) {
      EXPECT_EQ(r.collisions, 0) << name;
      EXPECT_EQ(r.contacts_robot_robot, 0) << name;
      EXPECT_GT(r.min_robot_separation_m, 0.0) << name;
    }
  }
  EXPECT_EQ(imavm::find_base("pid"), nullptr);
}

// No stage is dead: leaving any one out of imavm changes the run it acts in (the paper's
// comprehensive course for most; sixteen followers, more than trail_max_followers, for
// trail_sight; the deep trap's escape for the passivity layer; people crossing the way for
// moving_obstacles). A stage whose gate were never
// read would leave signals.csv byte-identical.
TEST(Strategies, LeavingOutAnyStageChangesTheRunItActsIn) {
  auto signals = [](const fs::path& dir, const std::string& name) {
    return slurp(dir / name / "signals.csv");
  };
  // each stage where it acts: unseen_space needs blind sectors (one front 270 deg scanner)
  const std::vector<std::string> blind = {"sensors.layout=front270"};
  std::map<std::string, std::string> with;
  for (const char* sc : {"comprehensive", "sixteen", "u_trap_escape", "u_trap", "walkers"}) {
    const fs::path d = scratch(std::string("live_imavm_") + sc);
    run(std::string(sc) + ".yaml", std::string(sc) == "u_trap" ? blind : std::vector<std::string>{}, d);
    with[sc] = signals(d, sc);
    ASSERT_GT(with[sc].size(), 10000u) << sc;
  }
  for (const imavm::StageInfo& st : imavm::kStages) {
    const std::string sc = st.stage == imavm::Stage::trail_sight        ? "sixteen"
                           : st.stage == imavm::Stage::passivity_layer  ? "u_trap_escape"
                           : st.stage == imavm::Stage::unseen_space     ? "u_trap"
                           : st.stage == imavm::Stage::moving_obstacles ? "walkers"
                                                                        : "comprehensive";
    const std::string name = std::string("imavm-") + st.name;
    const fs::path d = scratch("live_" + std::string(st.name));
    std::vector<std::string> sets = {"controller=" + name};
    if (sc == "u_trap") sets.insert(sets.end(), blind.begin(), blind.end());
    const RunSummary r = run(sc + ".yaml", sets, d);
    EXPECT_EQ(r.controller, name);
    EXPECT_NE(signals(d, sc), with[sc]) << name << " runs " << sc << " exactly as imavm: the stage is dead";
  }
}

// summary.json is JSON whatever the run's name and figures: quotes, backslashes and control
// characters escaped, a figure that is not finite written as null, a goal never reached as null.
TEST(Outputs, SummaryJsonParsesForAnyNameAndFigure) {
  RunSummary s;
  s.scenario = "a \"quoted\" name\\ with\ttab";
  s.controller = "imavm";
  s.time_to_goal_s = -1;
  s.min_clearance_m = std::numeric_limits<double>::quiet_NaN();
  s.max_rtt_s = std::numeric_limits<double>::infinity();
  s.formation_rms_m = 0.123456789;
  s.collisions = 3;
  const auto j = nlohmann::json::parse(summary_json(s));
  EXPECT_EQ(j.at("scenario"), s.scenario);
  EXPECT_TRUE(j.at("time_to_goal_s").is_null());
  EXPECT_TRUE(j.at("min_clearance_m").is_null());
  EXPECT_TRUE(j.at("max_rtt_s").is_null());
  EXPECT_DOUBLE_EQ(j.at("formation_rms_m").get<double>(), 0.123457);
  EXPECT_EQ(j.at("collisions"), 3);
  EXPECT_EQ(j.at("success"), false);
}

// Each malformed scenario: exit code 2, the message it must give, nothing written.
struct Bad {
  const char* name;
  const char* yaml;
  const char* message;
};
// one follower more than kMaxFollowers (64), on grid offsets that are each valid
const std::string kTooManyFollowers = [] {
  std::string y = "formation:\n  followers:\n";
  for (int k = 0; k < 65; ++k)
    y += "    - {offset: [" + std::to_string(-1.2 * (1 + k / 5)) + ", " + std::to_string(1.2 * (k % 5 - 2)) +
         "]}\n";
  return y;
}();

// eleven levels of ten aliases each: 10^11 nodes expanded from 700 bytes
const std::string kAliasBomb = [] {
  std::string y = "a0: &a0 [x, x, x, x, x, x, x, x, x, x]\n";
  for (int i = 1; i < 12; ++i) {
    y += "a" + std::to_string(i) + ": &a" + std::to_string(i) + " [";
    for (int k = 0; k < 10; ++k) y += (k ? ", *a" : "*a") + std::to_string(i - 1);
    y += "]\n";
  }
  return y;
}();
const std::string kDeep = "params: " + std::string(100, '[') + std::string(100, ']') + "\n";

const Bad kBad[] = {
    {"unknown_top_key", "duration: 10\ncontroler: imavm\n",
     "bad.yaml:2:1: controler: unknown key 'controler' (allowed: name, duration"},
    {"negative_duration", "duration: -5\n",
     "bad.yaml:1:11: duration: -5 is out of range (allowed: (0, 100000] s)"},
    {"duration_not_number", "duration: fast\n", "duration: expected a number, got 'fast'"},
    {"malformed_yaml", "duration: [10\n", "bad.yaml:2:1: malformed YAML"},
    {"negative_radius", "world:\n  obstacles:\n    - {type: cylinder, center: [1, 2], radius: -0.3}\n",
     "bad.yaml:3:48: world.obstacles[0].radius: -0.3 is out of range (allowed: (0, 1000] m)"},
    {"unknown_obstacle_type", "world:\n  obstacles:\n    - {type: sphere, center: [1, 2]}\n",
     "world.obstacles[0].type: 'sphere' is not allowed (allowed: box | cylinder | wall)"},
    {"box_unknown_key",
     "world:\n  obstacles:\n    - {type: box, center: [1, 2], size: [1, 1], colour: red}\n",
     "world.obstacles[0].colour: unknown key 'colour' (allowed: type, center, size, yaw, motion)"},
    {"wall_one_point", "world:\n  obstacles:\n    - {type: wall, points: [[0, 0]]}\n",
     "world.obstacles[0].points: a wall needs 'points': at least two [x, y]"},
    {"center_three_numbers", "world:\n  obstacles:\n    - {type: cylinder, center: [1, 2, 3], radius: 1}\n",
     "world.obstacles[0].center: expected [x, y] (two numbers)"},
    {"bad_controller", "controller: magic\n",
     "controller: 'magic' is not a controller (allowed: imavm | paper | modulation | apf | cbf | orca)"},
    {"loss_one", "channel: {loss: 1.0}\n", "channel.loss: 1.0 is out of range (allowed: [0, 1))"},
    {"delay_too_long", "channel: {forward_delay: 2.5}\n",
     "channel.forward_delay: 2.5 is out of range (allowed: [0, 1] s)"},
    {"beams_fraction", "sensors: {lidar: {beams: 100.5}}\n",
     "sensors.lidar.beams: expected an integer, got '100.5'"},
    {"commands_decreasing",
     "operator:\n  type: script\n  commands:\n    - {t: 5, v: [0.5, 0]}\n    - {t: 2, v: [0.5, 0]}\n",
     "operator.commands[1].t: times must not decrease"},
    {"goal_operator_without_goal", "operator: {type: goal, speed: 0.5}\n",
     "operator: a goal operator needs 'goal: [x, y]'"},
    {"unknown_param", "params: {field: {etta: 2.0}}\n", "params.field.etta: unknown parameter 'field.etta'"},
    {"param_out_of_range", "params: {modulation: {r_safe: 5.0}}\n",
     "bad.yaml:1:31: params.modulation.r_safe: 5.0 is out of range (allowed: r_safe < field.rho_0)"},
    {"param_below_bound", "params:\n  field:\n    eta: -1\n",
     "bad.yaml:3:10: params.field.eta: -1 is out of range (allowed: (0, inf) N m^2)"},
    {"follower_on_leader", "formation:\n  followers:\n    - {offset: [0.1, 0.0]}\n",
     "formation.followers[0].offset: closer than 0.5 m to the leader"},
    {"missing_robot", "robot: no_such.urdf\n", "robot: file '"},
    {"too_many_followers", kTooManyFollowers.c_str(), "formation.followers: at most 64 followers"},
    {"rates_ratio", "rates: {physics: 1000, control: 30}\n",
     "1:33: rates.control: 30 is out of range (allowed: rates.physics / rates.control is an integer)"},
    {"amplitude_over_delay", "channel:\n  forward_delay: 0.1\n  delay_amplitude: 0.2\n",
     "bad.yaml:3:20: channel.delay_amplitude: 0.2 is out of range (allowed: <= min(forward_delay, "
     "backward_delay)"},
    {"unknown_channel_key", "channel: {forward_dalay: 0.1}\n",
     "bad.yaml:1:11: channel.forward_dalay: unknown key 'forward_dalay' (allowed: forward_delay, "},
    {"lidar_faster_than_control", "rates: {control: 20}\nsensors: {lidar: {rate: 40}}\n",
     "bad.yaml:2:25: sensors.lidar.rate: 40 is out of range (allowed: <= rates.control)"},
    {"unknown_sensor_layout", "sensors: {layout: front180}\n",
     "bad.yaml:1:19: sensors.layout: 'front180' is not allowed (allowed: lidar360 | front270 | two270)"},
    {"layout_and_lidars", "sensors:\n  layout: two270\n  lidars: [{pose: [0, 0, 0]}]\n",
     "bad.yaml:3:11: sensors.lidars: give either sensors.layout or sensors.lidars, not both"},
    {"lidar_off_the_robot", "sensors:\n  lidars: [{pose: [3.5, 0, 0]}]\n",
     "bad.yaml:2:20: sensors.lidars[0].pose[0]: 3.5 is out of range (allowed: [-2, 2] m)"},
    {"lidar_negative_range", "sensors:\n  lidars: [{pose: [0.25, 0, 0], range: -1}]\n",
     "sensors.lidars[0].range: -1 is out of range (allowed: (0, 50] m)"},
    {"lidar_over_chassis_not_a_flag", "sensors:\n  lidars: [{over_chassis: maybe}]\n",
     "sensors.lidars[0].over_chassis: 'maybe' is not allowed (allowed: true | false)"},
    {"unknown_lidar_key", "sensors:\n  lidars: [{pose: [0, 0, 0], yaw: 1}]\n",
     "sensors.lidars[0].yaw: unknown key 'yaw' (allowed: pose, link, fov, beams, range, noise, rate, "
     "over_chassis)"},
    {"lidar_unknown_link", "sensors:\n  lidars: [{link: laser_top}]\n",
     "bad.yaml:2:19: sensors.lidars[0].link: 'laser_top' is not a link fixed to base_link in "},
    {"lidar_on_a_wheel", "sensors:\n  lidars: [{link: wheel_fl}]\n",
     "'wheel_fl' is not a link fixed to base_link in "},
    {"lidar_pose_and_link", "sensors:\n  lidars: [{pose: [0, 0, 0], link: laser_fl}]\n",
     "sensors.lidars[0].link: give either pose or link, not both"},
    {"moving_wall",
     "world:\n  obstacles:\n    - {type: wall, points: [[2, 0], [3, 0]], motion: {walk: [[0, 0], [1, 1]]}}\n",
     "world.obstacles[0].motion: a wall cannot move (a box or a cylinder can)"},
    {"motion_without_a_way",
     "world:\n  obstacles:\n    - {type: cylinder, center: [3, 0], radius: 0.2, motion: {speed: 1}}\n",
     "world.obstacles[0].motion: expected 'waypoints' (a path from the centre) or 'walk' (the area of a "
     "random walk)"},
    {"motion_path_and_walk",
     "world:\n  obstacles:\n    - {type: cylinder, center: [3, 0], radius: 0.2, motion: {waypoints: [[3, "
     "2]], walk: [[0, 0], [4, 4]]}}\n",
     "world.obstacles[0].motion.walk: give either waypoints or walk, not both"},
    {"motion_too_fast",
     "world:\n  obstacles:\n    - {type: cylinder, center: [3, 0], radius: 0.2, motion: {waypoints: [[3, "
     "2]], speed: 5}}\n",
     "world.obstacles[0].motion.speed: 5 is out of range (allowed: (0, 3] m/s)"},
    {"motion_repeated_waypoint",
     "world:\n  obstacles:\n    - {type: cylinder, center: [3, 0], radius: 0.2, motion: {waypoints: [[3, "
     "0]]}}\n",
     "world.obstacles[0].motion.waypoints[0]: repeats the point before it (the centre)"},
    {"walker_outside_its_area",
     "world:\n  obstacles:\n    - {type: box, center: [3, 0], size: [0.5, 0.5], motion: {walk: [[4, -1], [6, "
     "1]]}}\n",
     "world.obstacles[0].motion.walk: the obstacle's center must lie in the area"},
    {"walk_area_inverted",
     "world:\n  obstacles:\n    - {type: box, center: [3, 0], size: [0.5, 0.5], motion: {walk: [[4, 1], [2, "
     "-1]]}}\n",
     "world.obstacles[0].motion.walk: expected x_min < x_max and y_min < y_max"},
    {"unknown_motion_key",
     "world:\n  obstacles:\n    - {type: cylinder, center: [3, 0], radius: 0.2, motion: {waypoints: [[3, "
     "2]], lop: true}}\n",
     "world.obstacles[0].motion.lop: unknown key 'lop' (allowed: waypoints, loop, walk, speed, turn, start)"},
    {"robot_on_a_walker",
     "world:\n  obstacles:\n    - {type: box, center: [3, 0], size: [0.5, 0.5]}\n"
     "    - {type: cylinder, center: [0.1, 0], radius: 0.3, motion: {waypoints: [[0.1, 3]]}}\n",
     "formation.leader.pose: the robot would start inside world.obstacles[1] (a moving cylinder, at its "
     "start)"},
    {"complex_key", "? [a, b]\n: 1\n", "bad.yaml:1:3: a key must be a plain name, not a list"},
    {"duplicate_key", "duration: 10\nduration: 20\n",
     "bad.yaml:2:1: duplicate key 'duration' (first at line 1)"},
    {"second_document", "duration: 10\n---\nduration: 20\n",
     "a second YAML document ('---'); the file must hold exactly one"},
    {"alias_bomb", kAliasBomb.c_str(), "YAML nodes with aliases expanded"},
    // yaml-cpp 0.7 loops on this, allocating without end (found by scripts/fuzz.sh)
    {"parser_loop", ", y\nc:\n", "bad.yaml:1:1: more YAML events than a scenario can hold"},
    {"deep_nesting", kDeep.c_str(), "nested deeper than 64 levels"},
    {"name_with_a_quote", "name: 'a\"b'\n",
     "name: 'a\"b' is not allowed (allowed: 1 to 64 of A-Z a-z 0-9 _ - ."},
    {"robot_is_a_device", "robot: /dev/zero\n", "bad.yaml:1:8: robot: '/dev/zero' is not a regular file"},
    {"negative_formation_tolerance", "goal: {position: [5, 0], formation_tolerance: -0.5}\n",
     "bad.yaml:1:47: goal.formation_tolerance: -0.5 is out of range (allowed: [0, 100] m)"},
    {"goal_in_an_obstacle",
     "world:\n  obstacles:\n    - {type: box, center: [5, 0], size: [2, 2]}\ngoal: {position: [5.2, 0.3]}\n",
     "bad.yaml:4:18: goal.position: inside world.obstacles[0] (a box)"},
    {"robot_in_an_obstacle",
     "world:\n  obstacles:\n    - {type: cylinder, center: [0.2, 0.1], radius: 0.05}\n",
     "formation.leader.pose: the robot would start inside world.obstacles[0] (a cylinder)"},
    {"follower_in_a_wall",
     "formation:\n  followers:\n    - {offset: [-1.0, 0.8]}\nworld:\n  obstacles:\n"
     "    - {type: wall, points: [[-2, 0.8], [0, 0.8]], thickness: 0.1}\n",
     "bad.yaml:3:16: formation.followers[0].offset: the robot would start inside world.obstacles[0] (a "
     "wall)"},
    // a parameter the controller's stages set is not silently replaced
    {"overridden_by_force_lead", "params:\n  smith: {k_assist: 0.5}\n",
     "bad.yaml:2:21: params.smith.k_assist: has no effect with controller 'imavm': the force_lead stage "
     "sets it to 0"},
    {"unused_without_force_lead", "controller: paper\nparams:\n  lead: {share: 0.5}\n",
     "bad.yaml:3:17: params.lead.share: has no effect with controller 'paper': without the force_lead "
     "stage there is no lead"},
    {"unused_without_passivity_layer",
     "controller: imavm-passivity_layer\nparams:\n  damping: {passivity_control: tdpa}\n",
     "params.damping.passivity_control: has no effect with controller 'imavm-passivity_layer'"},
    {"followers_on_each_other",
     "formation:\n  followers:\n    - {offset: [-1.0, 0.5]}\n    - {offset: [-1.0, 0.2]}\n",
     "bad.yaml:4:16: formation.followers[1].offset: closer than 0.5 m to formation.followers[0]"},
};

TEST(Cli, MalformedScenariosGiveAClearErrorExit2AndWriteNothing) {
  const fs::path dir = scratch("malformed");
  int checked = 0;
  for (const Bad& b : kBad) {
    const fs::path f = dir / b.name / "bad.yaml";
    fs::create_directories(f.parent_path());
    std::ofstream(f) << b.yaml;
    const fs::path out = dir / b.name / "out";
    const Proc p = sh(std::string(IMAVM_SIM_EXE) + " --quiet --out " + out.string() + " " + f.string());
    EXPECT_EQ(p.code, 2) << b.name << ": " << p.out;
    EXPECT_NE(p.out.find(b.message), std::string::npos) << b.name << ": got\n"
                                                        << p.out << "expected\n"
                                                        << b.message;
    EXPECT_FALSE(fs::exists(out)) << b.name << ": wrote output";
    ++checked;
  }
  EXPECT_GE(checked, 15);
}

// Only regular files of bounded size are read: a directory, a FIFO (which would block) and a file
// over the 4 MiB cap are bad input, exit 2, nothing written.
// The master's parameters that stages set (SimParams::finalize) are the scenario's to choose where
// the controller's stages leave them alone, and a value equal to the stage's is accepted.
TEST(Scenario, AStageParameterIsTakenWhereTheControllerUsesIt) {
  const std::string u_trap = kSource + "/config/scenarios/u_trap.yaml";
  const Scenario paper = load_scenario(
      u_trap, {"controller=paper", "params.smith.k_assist=0.5", "params.smith.k_escape=0.1"}, kParams);
  EXPECT_EQ(paper.params.smith.k_assist, 0.5);
  EXPECT_EQ(paper.params.smith.k_escape, 0.1);
  EXPECT_EQ(paper.params.lead.share, 0.0);
  const Scenario imavm = load_scenario(
      u_trap, {"controller=imavm", "params.smith.k_assist=0", "params.lead.share=0.5"}, kParams);
  EXPECT_EQ(imavm.params.smith.k_assist, 0.0);
  EXPECT_EQ(imavm.params.lead.share, 0.5);
  EXPECT_THROW(load_scenario(u_trap, {"controller=imavm", "params.smith.k_escape=0.3"}, kParams), InputError);
  const Scenario layer = load_scenario(
      u_trap, {"controller=paper+passivity_layer", "params.damping.passivity_control=tdpa"}, kParams);
  EXPECT_EQ(layer.params.damping.passivity_control, imavm::PassivityControl::tdpa);
}

TEST(Cli, OnlyRegularFilesOfBoundedSizeAreRead) {
  const fs::path dir = scratch("not_files");
  fs::create_directories(dir / "a_directory.yaml");
  const fs::path fifo = dir / "a_fifo.yaml";
  ASSERT_EQ(::mkfifo(fifo.c_str(), 0644), 0);
  const fs::path big = dir / "big.yaml";
  std::ofstream(big) << "# " << std::string(5u << 20, 'x') << "\n";
  const std::pair<fs::path, const char*> cases[] = {
      {dir / "a_directory.yaml", "a_directory.yaml: not a regular file (a directory)"},
      {fifo, "a_fifo.yaml: not a regular file (a device, FIFO or socket)"},
      {big, "bytes is too large for a YAML input (allowed: at most 4194304 bytes)"},
  };
  for (const auto& [file, message] : cases) {
    const fs::path out = dir / "out";
    const Proc p = sh(std::string(IMAVM_SIM_EXE) + " --quiet --out " + out.string() + " " + file.string());
    EXPECT_EQ(p.code, 2) << file << ": " << p.out;
    EXPECT_NE(p.out.find(message), std::string::npos) << p.out;
    EXPECT_FALSE(fs::exists(out));
  }
}

TEST(Cli, BadUrdfIsBadInput) {
  const fs::path dir = scratch("urdf");
  std::ofstream(dir / "robot.urdf") << "<robot name='x'><link name='base_link'/></robot>";
  std::ofstream(dir / "s.yaml") << "robot: robot.urdf\nduration: 1\n";
  const Proc p = sh(std::string(IMAVM_SIM_EXE) + " --quiet --out " + (dir / "out").string() + " " +
                    (dir / "s.yaml").string());
  EXPECT_EQ(p.code, 2);
  EXPECT_NE(p.out.find("robot.urdf: base_link has no <inertial>"), std::string::npos) << p.out;
  EXPECT_FALSE(fs::exists(dir / "out"));
}

// A URDF whose mass is not a positive number is reported as such (it used to read as a missing
// collision box); urdfdom reads the unparsable 'nan' as 0.
TEST(Cli, ANanMassInTheUrdfIsNamed) {
  const fs::path dir = scratch("urdf_nan");
  std::ofstream(dir / "robot.urdf") << "<robot name='x'><link name='base_link'><inertial><mass value='nan'/>"
                                       "<inertia ixx='1' ixy='0' ixz='0' iyy='1' iyz='0' izz='1'/></inertial>"
                                       "</link></robot>";
  std::ofstream(dir / "s.yaml") << "robot: robot.urdf\nduration: 1\n";
  const Proc p = sh(std::string(IMAVM_SIM_EXE) + " --quiet --out " + (dir / "out").string() + " " +
                    (dir / "s.yaml").string());
  EXPECT_EQ(p.code, 2);
  EXPECT_NE(p.out.find("robot.urdf: base_link <mass value> = 0 is out of range (allowed: (0, inf) kg)"),
            std::string::npos)
      << p.out;
  EXPECT_FALSE(fs::exists(dir / "out"));
}

// User errors outside the file are exit 2 too, each pointing at what to change: a --set value, an
// output directory that cannot be made, a run whose log could exceed --max-output.
TEST(Cli, UserErrorsOutsideTheFileAreExit2AndNameTheirPlace) {
  const fs::path dir = scratch("user_errors");
  const std::string sim =
      std::string(IMAVM_SIM_EXE) + " --quiet " + kSource + "/config/scenarios/u_trap.yaml ";
  struct Case {
    std::string args, message;
  };
  const Case cases[] = {
      {"--out " + (dir / "o1").string() + " --set duration=-1",
       "u_trap.yaml: (from --set): duration: -1 is out of range"},
      {"--out /proc/imavm_no_such_dir --set duration=1",
       "--out /proc/imavm_no_such_dir: cannot create the output directory"},
      {"--out " + (dir / "o2").string() +
           " --set rates.physics=10000 --set rates.control=10000 --set duration=100000",
       "the run could write up to 7.56e+11 bytes (100000 s x 10000 Hz rows of 54 columns), more than "
       "--max-output 2e+09"},
      {"--out " + (dir / "o3").string() + " --max-output -5",
       "--max-output -5 is out of range (allowed: a number of bytes > 0)"},
  };
  for (const Case& c : cases) {
    const Proc p = sh(sim + c.args);
    EXPECT_EQ(p.code, 2) << c.args << ": " << p.out;
    EXPECT_NE(p.out.find(c.message), std::string::npos) << c.args << ": got\n" << p.out;
  }
  for (const char* o : {"o1", "o2", "o3"}) EXPECT_FALSE(fs::exists(dir / o)) << o;
  // the bound is the log's true shape: a run's signals.csv has signals_columns() columns
  const Proc ok = sh(sim + "--out " + (dir / "ok").string() + " --set duration=0.5");
  ASSERT_EQ(ok.code, 0) << ok.out;
  std::ifstream csv(dir / "ok/u_trap/signals.csv");
  std::string header;
  std::getline(csv, header);
  EXPECT_EQ(std::size_t(std::count(header.begin(), header.end(), ',') + 1), signals_columns(3));
}

TEST(Cli, SetOverridesAndOptions) {
  const fs::path dir = scratch("cli");
  const std::string sc = kSource + "/config/scenarios/corridor.yaml";
  Proc p = sh(std::string(IMAVM_SIM_EXE) + " --quiet --out " + dir.string() +
              " --set duration=2 --set name=short " + "--set operator.commands[0].v=[0.3,0.0] " + sc);
  ASSERT_EQ(p.code, 0) << p.out;
  const std::string resolved = slurp(dir / "short" / "scenario.yaml");
  EXPECT_NE(resolved.find("duration: 2"), std::string::npos);
  EXPECT_NE(resolved.find("v: [0.3, 0]"), std::string::npos) << resolved;
  EXPECT_TRUE(fs::exists(dir / "short" / "signals.csv"));
  p = sh(std::string(IMAVM_SIM_EXE) + " --set operator.commands[4].t=1 " + sc);
  EXPECT_EQ(p.code, 2);
  EXPECT_NE(p.out.find("'operator.commands' has no element [4]"), std::string::npos) << p.out;
  p = sh(std::string(IMAVM_SIM_EXE) + " --frobnicate " + sc);
  EXPECT_EQ(p.code, 2);
  EXPECT_NE(p.out.find("The following argument was not expected: --frobnicate"), std::string::npos) << p.out;
  p = sh(std::string(IMAVM_SIM_EXE) + " --help");
  EXPECT_EQ(p.code, 0);
  EXPECT_NE(p.out.find("Usage: imavm_sim"), std::string::npos) << p.out;
  // --help lists every strategy the loader accepts
  EXPECT_NE(p.out.find(imavm::strategy_names(" | ")), std::string::npos) << p.out;
}

// config/params/default.yaml is the built-in defaults, key for key.
TEST(Cli, DefaultParamsFileMatchesTheCode) {
  const Proc p = sh(std::string(IMAVM_SIM_EXE) + " --print-params");
  ASSERT_EQ(p.code, 0);
  EXPECT_EQ(p.out, slurp(kParams)) << "regenerate: imavm_sim --print-params > config/params/default.yaml";
}
