#include <functional>
#include <limits>
#include <random>
#include "imavm/control/follower_controller.hpp"
#include "imavm/control/leader_controller.hpp"
#include "imavm/control/strategy_registry.hpp"

#include "follower_fixture.hpp"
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
Drive drive(const StrategySpec& s, const World& w, double seconds, std::function<V2(double)> cmd) {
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
  const Drive im = drive(strategies::imavm, w, 30.0, straight);
  const Drive apf = drive(strategies::apf, w, 30.0, straight);
  const Drive mod = drive(strategies::modulation, w, 30.0, straight);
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

// “Slow is not stuck”: the open-way gate withholds the net-progress index from a leader that crawls through
// a passage, not from one at rest. In the mouth of a wide U whose back wall lies beyond the strip
// the gate looks along (an equilibrium of the modulation short of the wall, as in a tuning world),
// a leader at rest under a steady push sees the way ahead open and Eq. (31) below D_th; with the gate
// as it was (open_way_max_stagnation = 1) it waits for ever, with the default the stagnation of
// Eq. (25) closes the gate and the progress index enters ESCAPE within its window and T_trig.
TEST(LeaderController, AtRestWithTheWayAheadOpenIsStuckNotSlow) {
  const World trap = World::u_trap(1.6, 1.4, 1.0);
  const Scan sc = make_scan(trap, pose(0.0, 0.0));
  auto run = [&](double max_stagnation, int steps, bool& saw_open, double& max_eq31) {
    LeaderParams<double> p;
    p.deadlock.open_way_max_stagnation = max_stagnation;
    LeaderController<double> c(p);
    LeaderInput<double> in;
    in.scan = sc.view();
    in.pose = pose(0.0, 0.0);
    in.v_cmd_B = V2(0.5, 0.0);
    in.v_W = V2::Zero();  // at rest
    saw_open = false;
    max_eq31 = 0;
    for (int k = 0; k < steps; ++k) {
      const LeaderOutput<double> o = c.step(in);
      if (o.mode == Mode::escape) return k;
      saw_open = saw_open || o.way_open;
      max_eq31 = std::max(max_eq31, deadlock_index(o.omega, o.lambda_stagnation, o.lambda_conflict));
    }
    return -1;
  };
  const LeaderParams<double> defaults;
  ASSERT_LT(defaults.deadlock.open_way_max_stagnation, 1.0);
  bool open = false;
  double eq31 = 0;
  const int steps = int(30.0 / defaults.dt);
  // the premise: the gate sees the way open, Eq. (31) alone never reaches D_th, so the old gate waits
  EXPECT_EQ(run(1.0, steps, open, eq31), -1);
  EXPECT_TRUE(open);
  EXPECT_LT(eq31, defaults.deadlock.d_th);
  const int k = run(defaults.deadlock.open_way_max_stagnation, steps, open, eq31);
  ASSERT_GE(k, 0);
  EXPECT_LE(k * defaults.dt,
            defaults.deadlock.t_progress + defaults.deadlock.t_w + defaults.deadlock.t_trig + 0.5);
}

// A wall across the path (6 m, off-centre) and an operator who only pushes towards the goal behind
// it: the leader stalls, the net-progress index confirms the deadlock, the escape retreats and then
// follows the wall on one side until the way the operator asks for is clear, and the leader ends up
// past the wall without coming closer than the safety margin (kinematic loop: the leader moves as
// commanded; docs/equations.md, “Deadlocks the one-second indices miss” and “Leaving a trap instead of
// looping”).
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

// Closed in on all sides, closer than the footprint and d_safe allow: no velocity satisfies every
// barrier, the status says so (blocked, a normal output), and the velocity is finite and does not
// drive into the ring: the least-violating one.
TEST(LeaderController, BlockedAllRoundSaysSoAndStaysPut) {
  LeaderController<double> c;
  const double d_safe = c.params().safety.d_safe, hl = c.params().safety.half_length;
  for (double r : {hl + 0.5 * d_safe, hl + 0.2 * d_safe}) {
    const World ring = World::ring(V2(0, 0), r, 96);
    const Scan sc = make_scan(ring, pose(0, 0));
    for (double a = 0; a < 2 * kPi; a += kPi / 7) {
      LeaderInput<double> in;
      in.scan = sc.view();
      in.v_cmd_B = 0.5 * V2(std::cos(a), std::sin(a));
      const auto o = c.step(in);
      EXPECT_EQ(o.status, Status::blocked) << r << " " << a;
      ASSERT_TRUE(o.v_L_W.allFinite());
      ASSERT_TRUE(o.haptic.F_final_B.allFinite());
      EXPECT_LT(o.v_L_W.norm(), 0.05) << r << " " << a;  // against a 0.5 m/s push
    }
  }
  // free all round (no return at all): normal status, the command passes (FreeSpace... above)
  const Scan empty = make_scan(World{}, pose(0, 0));
  LeaderInput<double> in;
  in.scan = empty.view();
  in.v_cmd_B = V2(0.3, 0.1);
  EXPECT_EQ(c.step(in).status, Status::ok);
}

// The leader's step is mirror-symmetric: a U-shaped trap (its mouth 1.8-3.4 m, off the axis, some
// with a gap in the back wall) with posts around it, mirrored about the x axis and seen from the
// mirrored pose with the mirrored command, gives the mirrored velocity, force and escape heading,
// and the opposite chirality. Before perception was mirror-invariant a mirrored trap gave
// velocities 0.27-0.53 m/s apart. (A closed loop is not compared: from a symmetric start any
// round-off decides which way it turns.)
TEST(LeaderController, AMirroredWorldGivesTheMirroredVelocity) {
  std::mt19937_64 rng(77);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  int modulated = 0, conventional = 0, drawn = 0;
  LeaderController<double> a, b;
  for (int trial = 0; trial < 1000; ++trial) {
    const double half = 0.9 + 0.8 * u(rng), depth = 1.5 + 1.5 * u(rng), off = u(rng) - 0.5;
    World w = World::u_trap(1.0 + 3.0 * u(rng) + depth, half, depth);
    for (auto& sg : w.segments) sg.a.y() += off, sg.b.y() += off;
    for (int k = 0; k < 3; ++k) w.circles.push_back({{0.5 + 5 * u(rng), 6 * u(rng) - 3}, 0.2 + 0.3 * u(rng)});
    const World m = w.mirrored();
    const Pose2<double> pa = pose(0, 0.4 * (u(rng) - 0.5), 0.6 * (u(rng) - 0.5));
    bool overlaps = false;  // a robot inside a post sees no scan a real one could
    for (const auto& c : w.circles) overlaps = overlaps || (c.c - pa.p_W).norm() < c.r + 0.35;
    if (overlaps) continue;
    ++drawn;
    const Pose2<double> pb = pose(pa.p_W.x(), -pa.p_W.y(), -pa.theta);
    const V2 cmd(0.5 * u(rng), 0.6 * (u(rng) - 0.5)), vel(0.4 * u(rng), 0.2 * (u(rng) - 0.5));
    a.reset();
    b.reset();
    const Scan sa = make_scan(w, pa), sb = make_scan(m, pb);
    LeaderInput<double> ia, ib;
    ia.scan = sa.view();
    ib.scan = sb.view();
    ia.pose = pa;
    ib.pose = pb;
    ia.v_W = vel;
    ib.v_W = V2(vel.x(), -vel.y());
    ia.v_cmd_B = cmd;
    ib.v_cmd_B = V2(cmd.x(), -cmd.y());
    const auto oa = a.step(ia), ob = b.step(ib);
    ASSERT_TRUE(is_ok(oa.status));
    const double tol = 1e-9;
    // where the command is within the hysteresis band of the normal, Eq. (20) keeps the initial
    // side in both worlds (a convention, not geometry): then the same side, not the mirrored one
    const V2 u_cmd = oa.v_cmd_W.normalized();
    const bool by_convention = oa.field.has_obstacle() && oa.mode == Mode::assist &&
                               std::abs(cross2(oa.field.n_W, u_cmd)) <= a.params().modulation.delta_hyst;
    if (by_convention) {
      ASSERT_EQ(oa.k_chi, a.params().modulation.initial_k_chi) << "trial " << trial;
      ASSERT_EQ(ob.k_chi, oa.k_chi) << "trial " << trial;
      ++conventional;
      continue;
    }
    ASSERT_NEAR(oa.v_L_W.x(), ob.v_L_W.x(), tol) << "trial " << trial;
    ASSERT_NEAR(oa.v_L_W.y(), -ob.v_L_W.y(), tol) << "trial " << trial;
    ASSERT_NEAR(oa.haptic.F_final_B.x(), ob.haptic.F_final_B.x(), tol)
        << "trial " << trial << " F " << oa.field.F_env_W.transpose() << " / " << ob.field.F_env_W.transpose()
        << " mode " << int(oa.mode) << int(ob.mode) << " th " << pa.theta << " Fa "
        << oa.haptic.F_avoid_B.transpose() << " / " << ob.haptic.F_avoid_B.transpose() << " D "
        << oa.field.D_min << " " << ob.field.D_min;
    ASSERT_NEAR(oa.haptic.F_final_B.y(), -ob.haptic.F_final_B.y(), tol) << "trial " << trial;
    ASSERT_NEAR(wrap_angle(oa.theta_esc + ob.theta_esc), 0.0, tol) << "trial " << trial;
    if (oa.field.has_obstacle()) {
      ASSERT_EQ(oa.k_chi, -ob.k_chi) << "trial " << trial;
    }
    if ((oa.v_L_W - oa.v_cmd_W).norm() > 0.05) ++modulated;
  }
  // coverage of the sweep: enough samples reshaped by the obstacles, not only free space
  EXPECT_GT(modulated, drawn / 10);
  EXPECT_GT(drawn, 900);
  EXPECT_LT(conventional, drawn / 2);  // most are decided by the geometry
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

/// One formation step of a follower on Eq. (16)'s slot (follower_fixture.hpp).
FollowerOutput<double> follower_step_near(const World& w, const Pose2<double>& leader, const V2& v_L,
                                          int k_chi = 0) {
  return imavm::test::follower_step_near(slot_follower(), w, leader, v_L, k_chi);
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

// A follower turns round an obstacle the way the leader turns round its own (“A follower takes the leader's
// side”): a post straight between the follower and its slot, the leader passing with k_chi = +1 or -1 gives
// the follower that side, and the two references go round the post on opposite sides; with no side from the
// leader (0) the follower's own chirality decides, as before.
TEST(FollowerController, TakesTheLeadersSideRoundAnObstacle) {
  World w;
  w.circles.push_back({{1.0, 0.0}, 0.3});
  // slot at (2.0, 0.0): the post is in the way
  auto step = [&](int k_leader) { return follower_step_near(w, pose(3.0, -0.8), V2(0.3, 0.0), k_leader); };
  const auto up = step(1), down = step(-1), own = step(0);
  ASSERT_TRUE(is_ok(up.status) && is_ok(down.status) && is_ok(own.status));
  EXPECT_EQ(up.k_chi, 1);
  EXPECT_EQ(down.k_chi, -1);
  EXPECT_GT(std::abs(up.v_safe_W.y() - down.v_safe_W.y()), 0.05);  // the side changes the reference
  EXPECT_LT(up.v_safe_W.y() * down.v_safe_W.y(), 0.0);             // round opposite sides
  EXPECT_TRUE(own.k_chi == 1 || own.k_chi == -1);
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

// “A follower's reference changes continuously”: the follower's reference is continuous in its position
// across the give-way zone's side edge: a follower 0.5 m behind its slot, behind a leader that backs up
// towards it (so giving way drops the correction that points back at the leader), moved sideways out of the
// zone in 2 mm steps. v_raw moves by no more than the rule's weight can move it, (|v_nominal - v_ff| + k_p
// |e_p|) / give_way_ramp + k_p per metre, and neighbouring samples differ by at most 0.05 m/s; deep inside
// the zone the follower gives way fully, beyond the ramp not at all. Before the point v_raw jumped by 0.7 m/s
// at the zone's edge (with the ramp at 1e-9 this test fails).
TEST(FollowerController, ReferenceIsContinuousAcrossTheGiveWayZone) {
  const Scan empty = make_scan(World{}, pose(0, 0));
  const FollowerParams<double> defaults;
  const FormationParams<double>& fm = defaults.formation;
  auto give_way_at = [&](double b) {
    FollowerParams<double> fp;
    fp.offset = V2(-1.0, 0.0);
    FollowerController<double> f(fp);
    f.reset(pose(-1.5, b));
    FollowerOutput<double> o;
    for (int k = 0; k < 3; ++k) {
      FollowerInput<double> in;
      in.scan = empty.view();
      in.pose = pose(-1.5, b);
      in.leader.pose = pose(0.0, 0.0);
      in.leader.v_W = V2::Zero();
      in.leader.v_nominal_W = V2(-0.4, 0.0);
      o = f.step_formation(in);
    }
    EXPECT_TRUE(is_ok(o.status));
    return o;
  };
  const double step = 0.002;
  FollowerOutput<double> prev = give_way_at(0.3);
  EXPECT_DOUBLE_EQ(prev.give_way, 1.0);
  for (double b = 0.3 + step; b < fm.give_way_width + fm.give_way_ramp + 0.2; b += step) {
    const FollowerOutput<double> o = give_way_at(b);
    const double lip = (0.4 + std::max(o.v_ff_W.norm(), prev.v_ff_W.norm()) +
                        fm.k_p * std::max(o.e_p_W.norm(), prev.e_p_W.norm()) + 0.1) /
                           fm.give_way_ramp +
                       fm.k_p;
    ASSERT_LE((o.v_raw_W - prev.v_raw_W).norm(), lip * step * 1.01) << "b = " << b;
    ASSERT_LE((o.v_raw_W - prev.v_raw_W).norm(), 0.05) << "b = " << b;  // the step rule jumped 0.7
    if (b > fm.give_way_width + fm.give_way_ramp + 1e-9) {
      EXPECT_EQ(o.give_way, 0.0) << "b = " << b;
    }
    prev = o;
  }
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

namespace imavm::test {
namespace {

// The formation as one object: its status is the worst of every robot's, and one brake stops
// every robot's torque-loop reference (leader and followers), released by one call.
TEST(FormationController, OneStatusOneBrakeForEveryRobot) {
  World w;
  w.segments.push_back({{3.0, -3.0}, {3.0, 3.0}});
  FormationControllerParams<double> p;
  p.offsets = {V2(-1.0, 0.8), V2(-1.0, -0.8)};
  FormationController<double> f(p);
  ASSERT_EQ(f.robots(), 3u);
  std::vector<Pose2<double>> poses = {pose(0, 0), pose(-1, 0.8), pose(-1, -0.8)};
  std::vector<Scan> scans;
  for (const auto& q : poses) scans.push_back(make_scan(w, q));
  std::vector<ScanView<double>> views;
  for (const auto& s : scans) views.push_back(s.view());
  std::vector<Vec3<double>> vels(3, Vec3<double>::Zero());
  f.reset(poses.data());
  FormationInput<double> in;
  in.scans = views.data();
  in.poses = poses.data();
  in.velocities = vels.data();
  in.v_cmd_B = V2(0.5, 0.0);
  // the command reaches every torque loop's reference
  auto refs = [&](int steps) {
    std::vector<double> r(3);
    for (int k = 0; k < steps; ++k)
      for (std::size_t i = 0; i < 3; ++i)
        r[i] = f.step_torque(i, Vec3<double>(poses[i].p_W.x(), poses[i].p_W.y(), 0), vels[i])
                   .v_ref.head<2>()
                   .norm();
    return r;
  };
  EXPECT_TRUE(is_ok(f.step(in)));
  for (double r : refs(300)) EXPECT_GT(r, 0.1);
  f.set_braking(true);
  EXPECT_TRUE(is_ok(f.step(in)));
  for (double r : refs(300)) EXPECT_LT(r, 1e-3);
  f.set_braking(false);
  EXPECT_TRUE(is_ok(f.step(in)));
  for (double r : refs(300)) EXPECT_GT(r, 0.1);
  // a follower's bad input is the formation's status; the leader still runs
  poses[2].p_W.x() = std::numeric_limits<double>::quiet_NaN();
  EXPECT_EQ(f.step(in), Status::non_finite_input);
  EXPECT_TRUE(is_ok(f.leader_output().status));
  EXPECT_EQ(f.follower_output(1).status, Status::non_finite_input);
  // the leader's bad input stops everyone
  poses[2] = pose(-1, -0.8);
  in.v_cmd_B = V2(std::numeric_limits<double>::quiet_NaN(), 0.0);
  EXPECT_EQ(f.step(in), Status::non_finite_input);
  for (double r : refs(300)) EXPECT_LT(r, 1e-3);
}

// The formation's shared blocks are defined once (shared_control_params.hpp): every follower
// runs the leader's field, modulation, formation and safety filter, whatever the follower block
// holds, and a change of the leader's reaches the followers.
TEST(FormationController, FollowersRunTheLeadersSharedBlocks) {
  World w;
  w.segments.push_back({{2.5, -0.5}, {2.5, 3.0}});
  // the followers off their slots, so the formation gain k_p of Eq. (18) acts
  const std::vector<Pose2<double>> poses = {pose(0, 0), pose(-1.4, 0.8), pose(-1, -1.2)};
  std::vector<Scan> scans;
  for (const auto& q : poses) scans.push_back(make_scan(w, q));
  std::vector<ScanView<double>> views;
  for (const auto& s : scans) views.push_back(s.view());
  const std::vector<Vec3<double>> vels(3, Vec3<double>(0.3, 0.0, 0.0));
  auto run = [&](const FormationControllerParams<double>& p) {
    FormationController<double> f(p);
    f.reset(poses.data());
    FormationInput<double> in;
    in.scans = views.data();
    in.poses = poses.data();
    in.velocities = vels.data();
    in.v_cmd_B = V2(0.5, 0.2);
    std::vector<V2> out;
    for (int k = 0; k < 40; ++k) {
      EXPECT_TRUE(is_ok(f.step(in)));
      for (std::size_t i = 0; i < 2; ++i) out.push_back(f.follower_output(i).v_safe_W);
    }
    return out;
  };
  FormationControllerParams<double> base;
  base.offsets = {V2(-1.0, 0.8), V2(-1.0, -0.8)};
  FormationControllerParams<double> scrambled = base;  // the follower block's copies differ
  scrambled.follower.field.eta = 7.0;
  scrambled.follower.field.rho_0 = 3.0;  // differs from its modulation's too: not its knob
  scrambled.follower.safety.d_safe = 0.3;
  scrambled.follower.formation.k_p = 4.0;
  EXPECT_NO_THROW(scrambled.validate());
  const std::vector<V2> a = run(base), b = run(scrambled);
  ASSERT_EQ(a.size(), b.size());
  for (std::size_t k = 0; k < a.size(); ++k) EXPECT_EQ(a[k], b[k]) << k;
  FormationControllerParams<double> leader_changed = base;
  leader_changed.leader.formation.k_p = 4.0;
  const std::vector<V2> c = run(leader_changed);
  double diff = 0;
  for (std::size_t k = 0; k < a.size(); ++k) diff = std::max(diff, (a[k] - c[k]).norm());
  EXPECT_GT(diff, 1e-3);
}
}  // namespace
}  // namespace imavm::test

namespace imavm::test {
namespace {

// One knob per symbol (docs/equations.md, “One knob per symbol”): rho_0 of Eqs. (15) and (21) cannot differ
// between the field and the modulation, in the leader's parameters or a follower's.
TEST(Params, RhoZeroIsOneSymbol) {
  LeaderParams<double> lp;
  EXPECT_NO_THROW(lp.validate());
  lp.modulation.rho_0 = lp.field.rho_0 + 0.3;
  try {
    lp.validate();
    ADD_FAILURE() << "differing rho_0 accepted";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("LeaderParams: field.rho_0"), std::string::npos) << e.what();
  }
  FollowerParams<double> fp;
  EXPECT_NO_THROW(fp.validate());
  fp.field.rho_0 = 2.0;
  EXPECT_THROW(fp.validate(), Error);
}

}  // namespace
}  // namespace imavm::test

namespace imavm::test {
namespace {

// A passer-by is not a trap (the moving_obstacles stage): 300 seeded encounters in which a walker
// (a disc of radius 0.2-0.3 m) crosses 1.2-2.5 m ahead of a leader driven straight on at 0.4 m/s,
// at 0.5-1.2 m/s, before a wall 4-6 m ahead. Both controllers see the same scans (the robot moves
// with the command). With the stage, Omega (23) is never above what the leader without it reads
// (the moving returns only leave the window), and in most steps where the walker raises Omega
// above the static world's (the same scan without the walker), the stage reads the static
// world's. Without the tracker's flag nothing changes, so the stage cannot lower Omega for a post.
TEST(LeaderController, APasserByIsNotATrap) {
  std::mt19937_64 rng(3601);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  int raised = 0, static_read = 0;
  for (int trial = 0; trial < 300; ++trial) {
    LeaderParams<double> p;
    LeaderController<double> with(p);
    p.strategy = *parse_strategy("imavm-moving_obstacles");
    LeaderController<double> without(p);
    const double ahead = 1.2 + 1.3 * u(rng), speed = 0.5 + 0.7 * u(rng), radius = 0.2 + 0.1 * u(rng);
    const double side = u(rng) < 0.5 ? 1.0 : -1.0, wall = 4.0 + 2.0 * u(rng);
    const V2 c0(ahead, side * (1.5 + 0.5 * u(rng))), vel(0.0, -side * speed);
    World still;
    still.segments.push_back({{wall, -3.0}, {wall, 3.0}});
    Pose2<double> ps = pose(0, 0);
    const V2 cmd(0.4, 0.0);
    for (int k = 0; k < 80; ++k) {
      const double t = k * p.dt;
      World w = still;
      const V2 c = c0 + t * vel;
      w.circles.push_back({c, radius});
      const Scan sc = make_scan(w, ps);
      LeaderInput<double> in;
      in.scan = sc.view();
      in.pose = ps;
      in.v_W = cmd;
      in.v_cmd_B = cmd;
      const auto a = with.step(in), b = without.step(in);
      ASSERT_TRUE(is_ok(a.status) && is_ok(b.status));
      ASSERT_LE(a.omega, b.omega + 1e-12) << trial << " " << t;
      ASSERT_EQ(a.mode, Mode::assist) << trial << " " << t;
      const double omega_static = entrapment_index(make_scan(still, ps).view(), p.deadlock, 0.0);
      if (b.omega > omega_static + 1e-9 && (c - ps.p_W).norm() > radius + 0.6) {
        ++raised;
        static_read += std::abs(a.omega - omega_static) <= 1e-9;
      }
      ps.p_W += cmd * p.dt;
    }
  }
  ASSERT_GT(raised, 1000);  // the walker is in the window in many steps
  EXPECT_GE(static_read, 3 * raised / 4) << "of " << raised;
  RecordProperty("steps_raised", raised);
  RecordProperty("steps_read_as_static", static_read);
}

}  // namespace
}  // namespace imavm::test
