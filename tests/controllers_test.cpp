#include <functional>
#include "imavm/follower_controller.hpp"
#include "imavm/leader_controller.hpp"

#include "test_util.hpp"

namespace imavm::test {
namespace {

using V3 = Vec3<double>;

World box(V2 c, double hx, double hy) {
  World w;
  const V2 a = c + V2(-hx, -hy), b = c + V2(hx, -hy), d = c + V2(hx, hy), e = c + V2(-hx, hy);
  w.segments = {{a, b}, {b, d}, {d, e}, {e, a}};
  return w;
}

double clearance(const World& w, V2 p) {
  double m = 1e9;
  for (const auto& s : w.segments) {
    const V2 e = s.b - s.a;
    const double u = clamp((p - s.a).dot(e) / e.squaredNorm(), 0.0, 1.0);
    m = std::min(m, (p - (s.a + u * e)).norm());
  }
  return m;
}

struct Drive {
  V2 final_p;
  double min_clearance = 1e9;
  int escapes = 0;
  double max_lateral = 0;
};

// Kinematic closed loop: the leader moves with v_L exactly (the torque loop is tested elsewhere),
// the scan is re-cast every 50 ms.
Drive drive(Strategy s, const World& w, double seconds, std::function<V2(double)> cmd) {
  LeaderParams<double> p;
  p.strategy = s;
  LeaderController<double> c(p);
  Pose2<double> ps = pose(0, 0);
  V2 v = V2::Zero();
  Drive d;
  for (int k = 0; k < int(seconds / p.dt); ++k) {
    const Scan sc = make_scan(w, ps);
    LeaderInput<double> in;
    in.scan = sc.view();
    in.pose = ps;
    in.v_W = v;
    in.v_cmd_B = cmd(k * p.dt);
    const auto o = c.step(in);
    EXPECT_TRUE(is_ok(o.status));
    v = o.v_L_W;
    ps.p_W += v * p.dt;
    d.min_clearance = std::min(d.min_clearance, clearance(w, ps.p_W));
    d.max_lateral = std::max(d.max_lateral, std::abs(ps.p_W.y()));
  }
  d.final_p = ps.p_W;
  d.escapes = c.escape_activations();
  return d;
}

TEST(LeaderController, FreeSpacePassesTheCommandThrough) {
  LeaderController<double> c;
  const Scan sc = make_scan(World{}, pose(0, 0));
  LeaderInput<double> in;
  in.scan = sc.view();
  in.v_cmd_B = V2(0.5, 0.1);
  in.v_W = V2(0.5, 0.1);
  LeaderOutput<double> o;
  for (int k = 0; k < 40; ++k) {
    o = c.step(in);
    in.pose.p_W += in.v_W * 0.05;  // the robot moves as commanded: no stagnation
  }
  EXPECT_EQ(o.status, Status::ok);
  EXPECT_EQ(o.mode, Mode::assist);
  EXPECT_EQ(o.modulation.M, Mat2<double>::Identity());
  EXPECT_EIGEN_NEAR(o.v_L_W, V2(0.5, 0.1), 1e-3);
  EXPECT_EQ(o.haptic.F_final_B, V2::Zero());
  EXPECT_NEAR(o.sigma, 1.0, 1e-12);
}

// A symmetric obstacle straight ahead and a command pointing straight at it: IM-AVM passes it
// without any lateral input, APF and the symmetric modulation stall in front of it.
TEST(LeaderController, ImavmPassesASymmetricObstacleWhereBaselinesStall) {
  const World w = box(V2(3.0, 0.0), 0.3, 0.6);
  auto straight = [](double) { return V2(0.5, 0.0); };
  const Drive im = drive(Strategy::imavm, w, 30.0, straight);
  const Drive apf = drive(Strategy::apf, w, 30.0, straight);
  const Drive mod = drive(Strategy::modulation, w, 30.0, straight);
  EXPECT_GT(im.final_p.x(), 4.5);
  EXPECT_GT(im.min_clearance, 0.3);  // never closer than the chassis radius
  EXPECT_LT(apf.final_p.x(), 2.7);
  EXPECT_LT(mod.final_p.x(), 2.7);
}

// A brief lateral intent decides the side of the detour (Eq. (19)).
TEST(LeaderController, LateralPulseChoosesTheSide) {
  const World w = box(V2(3.0, 0.0), 0.3, 0.6);
  for (double sgn_pulse : {1.0, -1.0}) {
    LeaderParams<double> p;
    LeaderController<double> c(p);
    Pose2<double> ps = pose(0, 0);
    V2 v = V2::Zero();
    double y_at_obstacle = 0;
    for (int k = 0; k < 600; ++k) {
      const double t = k * p.dt;
      const Scan sc = make_scan(w, ps);
      LeaderInput<double> in;
      in.scan = sc.view();
      in.pose = ps;
      in.v_W = v;
      in.v_cmd_B = V2(0.5, (t > 3.0 && t < 3.5) ? 0.25 * sgn_pulse : 0.0);
      const auto o = c.step(in);
      v = o.v_L_W;
      ps.p_W += v * p.dt;
      if (std::abs(ps.p_W.x() - 3.0) < 0.05) y_at_obstacle = ps.p_W.y();
    }
    EXPECT_GT(sgn_pulse * y_at_obstacle, 0.5) << "pulse " << sgn_pulse;
    EXPECT_GT(ps.p_W.x(), 4.5);
  }
}

// Stuck deep in a U-trap with the operator pushing on: after T_trig the leader takes over
// (ESCAPE), alpha = 1, the avoidance channel is blocked and the guidance force has magnitude
// k_guide towards the opening.
TEST(LeaderController, DeepTrapTriggersEscapeTowardsTheOpening) {
  LeaderParams<double> p;
  LeaderController<double> c(p);
  const World trap = World::u_trap(1.0, 0.7, 2.5);
  const Scan sc = make_scan(trap, pose(0.4, 0.0));
  LeaderInput<double> in;
  in.scan = sc.view();
  in.pose = pose(0.4, 0.0);
  in.v_cmd_B = V2(0.5, 0.0);
  in.v_W = V2::Zero();  // stuck
  LeaderOutput<double> o;
  int entered_at = -1;
  for (int k = 0; k < 80; ++k) {
    o = c.step(in);
    if (o.escape_entered) entered_at = k;
  }
  ASSERT_GE(entered_at, 0) << "D_lock=" << o.D_lock << " Omega=" << o.omega;
  EXPECT_NEAR(entered_at * p.dt, p.deadlock.t_trig, 0.3);
  EXPECT_EQ(o.mode, Mode::escape);
  EXPECT_EQ(o.alpha, 1.0);
  EXPECT_EQ(o.haptic.F_avoid_B, V2::Zero());
  EXPECT_NEAR(o.haptic.F_guide_B.norm(), p.haptic.k_guide, 1e-12);
  EXPECT_LT(o.v_esc_W.x(), -0.5);  // out of the mouth (-x)
  EXPECT_LT(o.v_L_W.x(), 0.0);
}

// A wall across the path (6 m, off-centre) and an operator who only pushes towards the goal behind
// it: the leader stalls, the net-progress index confirms the deadlock, the escape retreats and then
// follows the wall on one side until the way the operator asks for is clear, and the leader ends up
// past the wall without coming closer than the safety margin (kinematic loop: the leader moves as
// commanded; docs/equations.md points 42-43).
TEST(LeaderController, AWallAcrossThePathIsPassedByFollowingIt) {
  LeaderParams<double> p;
  LeaderController<double> c(p);
  World w;
  w.segments.push_back({{2.0, -2.0}, {2.0, 4.0}});
  Pose2<double> ps = pose(0, 0);
  V2 v_prev = V2::Zero();
  bool escaped = false, past = false;
  double min_d = 1e9;
  for (int k = 0; k < 1200 && !past; ++k) {  // 60 s
    const Scan sc = make_scan(w, ps);
    LeaderInput<double> in;
    in.scan = sc.view();
    in.pose = ps;
    in.v_W = v_prev;
    in.v_cmd_B = 0.5 * V2(6.0 - ps.p_W.x(), 1.0 - ps.p_W.y()).normalized();  // goal at (6, 1)
    const auto o = c.step(in);
    ASSERT_TRUE(is_ok(o.status));
    escaped = escaped || o.mode == Mode::escape;
    ps.p_W += p.dt * o.v_L_W;
    v_prev = o.v_L_W;
    for (double t = 0; t <= 1.0; t += 0.01) {  // footprint clearance to the wall segment
      const V2 q = w.segments[0].a + t * (w.segments[0].b - w.segments[0].a);
      min_d = std::min(min_d,
                       footprint_distance(q, ps.p_W, 1.0, 0.0, p.safety.half_length, p.safety.half_width).d);
    }
    past = ps.p_W.x() > 2.6;
  }
  EXPECT_TRUE(escaped);
  EXPECT_TRUE(past) << "leader at " << ps.p_W.transpose();
  EXPECT_GE(min_d, p.safety.d_safe - 0.5 * p.dt);  // one step's travel at 0.5 m/s inside the margin at most
}

// NaN from the odometry or a NaN beam: zero velocity, zero force, a status saying why.
TEST(LeaderController, BadInputGivesSafeStop) {
  LeaderController<double> c;
  Scan sc = make_scan(World{}, pose(0, 0));
  LeaderInput<double> in;
  in.scan = sc.view();
  in.v_cmd_B = V2(0.5, 0);
  in.pose.theta = std::nan("");
  auto o = c.step(in);
  EXPECT_EQ(o.status, Status::non_finite_input);
  EXPECT_EQ(o.v_L_W, V2::Zero());
  EXPECT_EQ(o.haptic.F_final_B, V2::Zero());
  in.pose.theta = 0;
  sc.ranges[10] = std::nan("");
  in.scan = sc.view();
  o = c.step(in);
  EXPECT_EQ(o.status, Status::non_finite_input);
  EXPECT_EQ(o.v_L_W, V2::Zero());
  sc.ranges[10] = -1.0;
  in.scan = sc.view();
  EXPECT_EQ(c.step(in).status, Status::invalid_input);
}

// A follower on the dynamic model (Eq. (6), with disturbance), formation loop at 20 Hz and torque
// loop at 1 kHz, joins its slot behind a leader driving at 0.4 m/s.
TEST(FollowerController, ConvergesToItsSlotOnTheDynamicModel) {
  FollowerParams<double> fp;
  fp.offset = V2(-1.0, 0.8);
  FollowerController<double> f(fp);
  MecanumDynamics<double> dyn(fp.robot);
  V3 q(-2.0, 0.0, 0.0), qd = V3::Zero();
  f.reset(pose(q(0), q(1), q(2)));
  const Scan empty = make_scan(World{}, pose(0, 0));
  LeaderState<double> L;
  L.v_W = V2(0.4, 0.0);
  std::mt19937 rng(5);
  std::normal_distribution<double> n(0.0, 0.3);
  double err = 0;
  for (int k = 0; k < 20000; ++k) {
    const double t = k * 1e-3;
    L.pose.p_W = V2(0.4 * t, 0.0);
    if (k % 50 == 0) {
      FollowerInput<double> in;
      in.scan = empty.view();
      in.pose = pose(q(0), q(1), q(2));
      in.leader = L;
      const auto o = f.step_formation(in);
      ASSERT_TRUE(is_ok(o.status));
      err = o.e_p_W.norm();
    }
    const auto tq = f.step_torque(q, qd);
    const V3 tau_W = rotation3(q(2)) * body_force(fp.robot, tq.tau_wheels);
    qd += 1e-3 * dyn.acceleration(q, qd, tau_W, V3(n(rng), n(rng), 0.0));
    q += 1e-3 * qd;
  }
  EXPECT_LT(err, 0.05);
  EXPECT_NEAR(q(2), 0.0, 0.02);
}

/// One formation step of a default follower at the origin with the scan of `w` from there, the
/// leader at `leader` moving at `v_L`.
FollowerOutput<double> follower_step_near(const World& w, const Pose2<double>& leader, const V2& v_L) {
  FollowerController<double> f;
  const Pose2<double> me = pose(0.0, 0.0);
  f.reset(me);
  const Scan sc = make_scan(w, me);
  FollowerInput<double> in;
  in.scan = sc.view();
  in.pose = me;
  in.leader.pose = leader;
  in.leader.v_W = v_L;
  return f.step_formation(in);
}

TEST(FollowerController, ModulatesTheFormationCommandNearAnObstacle) {
  const FollowerParams<double> fp;
  // a wall between the follower and its slot: the reference must not push into it
  World w;
  w.segments.push_back({{0.8, -3}, {0.8, 3}});
  const auto o = follower_step_near(w, pose(3.0, -0.8), V2::Zero());  // slot at (2.0, 0.0): behind the wall
  ASSERT_TRUE(is_ok(o.status));
  EXPECT_GT(o.v_raw_W.x(), 0.0);  // towards the slot, relaxed by Eq. (51)
  EXPECT_LT(o.v_safe_W.x(), o.v_raw_W.x());
  EXPECT_LT(o.k_p_star, fp.formation.k_p);
}

// Running along a wall ahead of its slot, a follower falls back with the full k_p: the relaxed
// gain of Eq. (51) applies to the pull into the obstacle only, never to slowing down (else
// lambda_t > 1 along the wall would carry it abreast of the leader).
TEST(FollowerController, FallsBackToItsSlotAlongAWallWithTheFullGain) {
  const FollowerParams<double> fp;
  World w;
  w.segments.push_back({{-5, 0.45}, {5, 0.45}});  // a wall 0.45 m to the left, along the motion
  // slot (offset (-1, 0.8)) at (-0.6, 0.1): behind, towards the wall
  const auto o = follower_step_near(w, pose(0.4, -0.7), V2(0.5, 0.0));
  ASSERT_TRUE(is_ok(o.status));
  ASSERT_LT(o.k_p_star, fp.formation.k_p);  // the wall relaxes the gain...
  // ...but not the fall-back: v_raw_x = v_L - k_p * 0.6
  EXPECT_NEAR(o.v_raw_W.x(), 0.5 - fp.formation.k_p * 0.6, 1e-9);
  EXPECT_LT(o.v_safe_W.x(), 0.5);  // slower than the leader, even with lambda_t > 1
}

TEST(FollowerController, BadInputBrakes) {
  FollowerController<double> f;
  f.reset(pose(0, 0));
  const Scan sc = make_scan(World{}, pose(0, 0));
  FollowerInput<double> in;
  in.scan = sc.view();
  in.leader.v_W = V2(std::numeric_limits<double>::infinity(), 0);
  const auto o = f.step_formation(in);
  EXPECT_EQ(o.status, Status::non_finite_input);
  EXPECT_EQ(o.v_safe_W, V2::Zero());
  // the torque loop now brakes a moving robot
  V3 q = V3::Zero(), qd(0.5, 0, 0);
  const auto t = f.step_torque(q, qd);
  EXPECT_LT(body_force(f.tracker().robot(), t.tau_wheels)(0), 0.0);
}

}  // namespace
}  // namespace imavm::test
