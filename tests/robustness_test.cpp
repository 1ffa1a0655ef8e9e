// Seeded random sweeps (>= 10,000 inputs per module) with NaN, Inf, zero, tiny and huge values
// mixed in: every output must be finite, and a non-finite input must give the documented safe
// output and a status saying why.
#include "imavm/imavm.hpp"
#include "test_util.hpp"

namespace imavm::test {
namespace {

constexpr int kN = 10000;

TEST(Robustness, TeleopMapping) {
  Sweep s(101);
  TeleopMapping<double> m;
  for (int i = 0; i < kN; ++i) {
    const V2 q = s.vec();
    Status st = Status::ok;
    const V2 v = m.map_joints(q, &st);
    ASSERT_TRUE(v.allFinite());
    ASSERT_LE(v.norm(), m.params().max_speed + 1e-12);
    if (!q.allFinite()) {
      ASSERT_EQ(st, Status::non_finite_input);
      ASSERT_EQ(v, V2::Zero());
    }
  }
}

TEST(Robustness, FieldModulationAndHaptics) {
  Sweep s(102);
  AnisotropicFieldParams<double> fp;
  ModulationParams<double> mp;
  HapticFeedback<double> h;
  std::vector<V2> pts(20);
  for (int i = 0; i < kN; ++i) {
    for (auto& p : pts) p = V2(s.finite(1.0), s.finite(1.0));
    const V2 x(s.finite(1.0), s.finite(1.0));
    const auto f = field(fp, x, s.finite(3.0), pts.data(), pts.size());
    ASSERT_TRUE(f.F_env_W.allFinite());
    ASSERT_TRUE(f.n_W.allFinite());
    ASSERT_NEAR(f.n_W.norm(), 1.0, 1e-9);
    const V2 v = s.vec();
    const auto m = modulation_matrix(mp, f, i % 2 ? 1 : -1, v.allFinite() ? v : V2::Zero());
    ASSERT_TRUE(m.M.allFinite());
    const auto o = h.update(i % 3 ? Mode::assist : Mode::escape, f.F_env_W, s.vec(), s.finite(3.0));
    ASSERT_TRUE(o.F_final_B.allFinite());
    ASSERT_LE(o.F_final_B.norm(), HapticFeedbackParams<double>{}.F_max + 1e-12);
  }
}

TEST(Robustness, DeadlockIndices) {
  Sweep s(103);
  DeadlockParams<double> p;
  StagnationMonitor<double> sm(p, 0.05);
  EscapeSupervisor<double> es(p);
  for (int i = 0; i < kN; ++i) {
    const double lc = conflict_index(s.vec(), s.vec(), p.min_intent);
    ASSERT_TRUE(std::isfinite(lc));
    ASSERT_GE(lc, 0.0);
    ASSERT_LE(lc, 1.0);
    const double ls = sm.update(s.vec(), std::abs(s.value(0.05)));
    ASSERT_TRUE(std::isfinite(ls));
    ASSERT_GE(ls, 0.0);
    ASSERT_LE(ls, 1.0);
    es.update(s.value(), 0.05, V2(s.finite(), s.finite()));
  }
}

TEST(Robustness, MasterChain) {
  Sweep s(104);
  const double dt = 1e-3;
  MasterDeviceParams<double> mp;
  MasterDevice<double> dev(mp);
  SmithPredictor<double> sp(SmithPredictorParams<double>{}, mp, dt);
  DampingInjection<double> di(DampingInjectionParams<double>{}, mp);
  for (int i = 0; i < kN; ++i) {
    const V2 fh = s.vec(0.1);
    const V2 F = sp.step(fh, s.vec(), i % 2 ? Mode::assist : Mode::escape, s.value(0.3));
    ASSERT_TRUE(F.allFinite());
    const auto& c = di.step(F, dev.xdot(), fh, s.value(0.3), dt);
    ASSERT_TRUE(c.b.allFinite() && c.F.allFinite());
    ASSERT_TRUE((c.b.array() >= 0).all());
    dev.step(fh, c.F, c.b, dt);
    ASSERT_TRUE(dev.x().allFinite());
    ASSERT_TRUE(dev.xdot().allFinite());
  }
}

TEST(Robustness, AnftsmcAndTracker) {
  Sweep s(105);
  VelocityTracker<double> vt(VelocityTrackerParams<double>{}, MecanumParams<double>{});
  vt.reset(0.0);
  for (int i = 0; i < kN; ++i) {
    vt.set_reference(s.vec(), s.value());
    const Vec3<double> q(s.value(), s.value(), s.value()), qd(s.value(), s.value(), s.value());
    const auto o = vt.step(q, qd);
    ASSERT_TRUE(o.tau_wheels.allFinite());
    ASSERT_LE(o.tau_wheels.cwiseAbs().maxCoeff(), MecanumParams<double>{}.max_wheel_torque + 1e-9);
    if (!q.allFinite() || !qd.allFinite()) {
      ASSERT_EQ(o.status, Status::non_finite_input);
      ASSERT_EQ(o.tau_wheels, Vec4<double>::Zero());
    }
  }
}

TEST(Robustness, LeaderAndFollowerControllers) {
  Sweep s(106);
  LeaderController<double> leader;
  FollowerController<double> follower;
  follower.reset(pose(0, 0));
  const World w = World::u_trap(1.0, 0.7, 2.0);
  const Scan base = make_scan(w, pose(0, 0), 90);
  for (int i = 0; i < kN; ++i) {
    Scan sc = base;
    if (i % 10 == 0) sc.ranges[std::size_t(i % 90)] = s.value(3.0);  // corrupt one beam
    LeaderInput<double> in;
    in.scan = sc.view();
    in.v_cmd_B = s.vec(0.5);
    in.pose = pose(s.value(0.3), s.value(0.3), s.value(0.3));
    in.v_W = s.vec(0.5);
    const auto o = leader.step(in);
    ASSERT_TRUE(o.v_L_W.allFinite());
    ASSERT_TRUE(o.haptic.F_final_B.allFinite());
    ASSERT_TRUE(std::isfinite(o.D_lock) && std::isfinite(o.alpha) && std::isfinite(o.sigma));
    if (!is_ok(o.status)) {
      ASSERT_EQ(o.v_L_W, V2::Zero());
    }
    const bool bad = !in.v_cmd_B.allFinite() || !in.pose.p_W.allFinite() || !std::isfinite(in.pose.theta) ||
                     !in.v_W.allFinite() || std::isnan(sc.ranges[std::size_t(i % 90)]);
    if (bad) {
      ASSERT_EQ(o.status, Status::non_finite_input);
    }
    FollowerInput<double> fi;
    fi.scan = sc.view();
    fi.pose = in.pose;
    fi.leader.pose = pose(s.value(), s.value(), s.value());
    fi.leader.v_W = s.vec();
    fi.leader.sigma = s.value();
    const auto fo = follower.step_formation(fi);
    ASSERT_TRUE(fo.v_safe_W.allFinite());
    if (!is_ok(fo.status)) {
      ASSERT_EQ(fo.v_safe_W, V2::Zero());
    }
  }
}

}  // namespace
}  // namespace imavm::test
