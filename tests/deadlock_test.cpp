#include "imavm/deadlock/deadlock.hpp"

#include "test_util.hpp"

namespace imavm::test {
namespace {

using DP = DeadlockParams<double>;

TEST(Entrapment, ClosedRingGivesOneEmptyScanGivesZero) {
  DP p;
  const auto ring = make_scan(World::ring(V2::Zero(), 0.05), pose(0, 0));
  EXPECT_GT(entrapment_index(ring.view(), p), 0.99);
  const auto empty = make_scan(World{}, pose(0, 0));
  EXPECT_EQ(entrapment_index(empty.view(), p), 0.0);
  // monotone in the ring radius
  double prev = 2;
  for (double r : {1.3, 1.6, 1.9, 2.2, 2.4}) {
    const double om = entrapment_index(make_scan(World::ring(V2::Zero(), r), pose(0, 0)).view(), p);
    EXPECT_LT(om, prev);
    prev = om;
  }
}

TEST(Entrapment, UTrapScoresHigherThanAWall) {
  DP p;
  const auto trap = make_scan(World::u_trap(1.0, 0.8, 2.0), pose(0.2, 0));
  World wall;
  wall.segments.push_back({{1.0, -3}, {1.0, 3}});
  const auto w = make_scan(wall, pose(0.2, 0));
  EXPECT_GT(entrapment_index(trap.view(), p), entrapment_index(w.view(), p) + 0.1);
  // inside a U facing its back wall the way ahead is enclosed: Omega high enough for D_lock to
  // pass D_th; facing the open mouth it is low
  const auto deep = make_scan(World::u_trap(2.0, 1.5, 3.0), pose(0.8, 0));
  EXPECT_GT(entrapment_index(deep.view(), p, 0.0), 0.8);
  EXPECT_LT(entrapment_index(deep.view(), p, kPi), 0.5);
  EXPECT_GT(entrapment_index(deep.view(), p, 0.0), entrapment_index(deep.view(), p, kPi) + 0.3);
}

TEST(Conflict, EndpointsAndMonotone) {
  const V2 cmd(0.5, 0.0);
  EXPECT_DOUBLE_EQ(conflict_index(cmd, V2(0, 0), 0.05), 1.0);        // stuck: x_in = 0
  EXPECT_NEAR(conflict_index(cmd, V2(0.5, 0.0), 0.05), 0.0, 1e-15);  // compliant: x_in = 1
  EXPECT_DOUBLE_EQ(conflict_index(cmd, V2(-0.3, 0), 0.05), 1.0);     // reverse motion clamps to 0
  EXPECT_NEAR(conflict_index(cmd, V2(0.9, 0.0), 0.05), 0.0, 1e-15);  // overshoot clamps to 1
  double prev = 2;
  for (int i = 0; i <= 1000; ++i) {
    const double x = i / 1000.0;
    const double l = conflict_index(cmd, V2(0.5 * x, 0.0), 0.05);
    EXPECT_LE(l, prev + 1e-15) << "x=" << x;
    prev = l;
  }
  // singularity-free: the actual speed may vanish, the index stays defined
  EXPECT_TRUE(std::isfinite(conflict_index(cmd, V2(1e-300, 0), 0.05)));
  // without intent there is no conflict
  EXPECT_EQ(conflict_index(V2(0.01, 0), V2(0, 0), 0.05), 0.0);
}

TEST(Conflict, ReferenceValues) {
  // x_in = 0.5: gamma = 1 + sin(pi/4), lambda = (1 + cos(pi 0.5^gamma)) / 2
  const double g = 1 + std::sin(kPi / 4);
  EXPECT_NEAR(conflict_index(V2(1, 0), V2(0.5, 0), 0.05), (1 + std::cos(kPi * std::pow(0.5, g))) / 2, 1e-14);
}

TEST(Stagnation, StuckIsHighMovingIsLowIdleIsZero) {
  DP p;
  const double dt = 0.05;
  StagnationMonitor<double> stuck(p, dt), moving(p, dt), idle(p, dt);
  for (int k = 0; k < 40; ++k) {
    stuck.update(V2(0, 0), 0.5 * dt);
    moving.update(V2(0.5 * dt * k, 0), 0.5 * dt);
    idle.update(V2(0, 0), 0.0);
  }
  EXPECT_GT(stuck.lambda(), 0.97);
  EXPECT_LT(moving.lambda(), std::exp(-p.k_s * 0.9));
  EXPECT_NEAR(moving.eta_motion(), 0.5 / (0.5 + p.epsilon), 1e-9);  // Eq. (24) over T_w = 1 s
  EXPECT_EQ(idle.lambda(), 0.0);
}

// The net-progress index (docs/equations.md, “Deadlocks the one-second indices miss”): a leader chattering in
// place under a steady command moves at every step, so Eqs. (24)-(25) over 1 s see motion, but over 5 s it
// got nowhere: lambda_progress -> 1. Moving as commanded gives 0, backing away from the command 1, and no
// command 0.
TEST(EscapeSupervisor, FiresOnlyAfterTtrigContinuouslyAbove) {
  DP p;
  const double dt = 0.05;
  EscapeSupervisor<double> s(p);
  // a peak of 1.0 s above the threshold (shorter than T_trig = 1.5 s), then below: no escape
  for (int k = 0; k < 20; ++k) EXPECT_FALSE(s.update(0.9, dt, V2::Zero()));
  s.update(0.1, dt, V2::Zero());
  for (int k = 0; k < 20; ++k) EXPECT_FALSE(s.update(0.9, dt, V2::Zero()));
  EXPECT_EQ(s.mode(), Mode::assist);
  // now 1.5 s continuously: fires exactly once, at T_trig
  s.update(0.1, dt, V2::Zero());
  int fired_at = -1;
  for (int k = 0; k < 40; ++k)
    if (s.update(0.9, dt, V2::Zero())) fired_at = k;
  EXPECT_EQ(fired_at, 29);  // 30 samples * 50 ms = 1.5 s
  EXPECT_EQ(s.mode(), Mode::escape);
  EXPECT_EQ(s.activations(), 1);
}

TEST(EscapeSupervisor, ExitNeedsDistanceAndHoldOrTimeout) {
  DP p;
  const double dt = 0.05;
  EscapeSupervisor<double> s(p);
  for (int k = 0; k < 30; ++k) s.update(0.9, dt, V2::Zero());
  ASSERT_EQ(s.mode(), Mode::escape);
  // D_lock drops at once but the robot has not moved: stays in ESCAPE
  for (int k = 0; k < 40; ++k) s.update(0.0, dt, V2::Zero());
  EXPECT_EQ(s.mode(), Mode::escape);
  // it moves 0.6 m: after t_exit_hold of low D_lock it returns to ASSIST
  s.update(0.0, dt, V2(0.6, 0));
  EXPECT_EQ(s.mode(), Mode::assist);
  // timeout: stuck in ESCAPE with a high index ends after t_escape_max
  EscapeSupervisor<double> t(p);
  for (int k = 0; k < 30; ++k) t.update(0.9, dt, V2::Zero());
  ASSERT_EQ(t.mode(), Mode::escape);
  int steps = 0;
  while (t.mode() == Mode::escape && steps < 1000) {
    t.update(0.9, dt, V2::Zero());
    ++steps;
  }
  EXPECT_NEAR(steps * dt, p.t_escape_max, dt + 1e-9);
}

TEST(Deadlock, ValidateRejectsExitAboveThreshold) {
  DP p;
  p.d_exit = 0.7;
  EXPECT_THROW(p.validate(), Error);
}

}  // namespace
}  // namespace imavm::test
