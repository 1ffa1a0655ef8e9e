#include "imavm/haptics/smith_predictor.hpp"

#include "imavm/haptics/damping_injection.hpp"
#include "imavm/haptics/force_lead.hpp"
#include "imavm/haptics/haptic_feedback.hpp"
#include "imavm/haptics/passivity_observer.hpp"
#include "imavm/haptics/teleop_mapping.hpp"
#include "imavm/haptics/time_domain_passivity.hpp"
#include "imavm/teleop/delay_line.hpp"
#include "test_util.hpp"

#include <random>

namespace imavm::test {
namespace {

// The paper's values of Eqs. (45) and (47) (the defaults are measured by imavm_bench_haptic).
DampingInjectionParams<double> paper_damping() {
  DampingInjectionParams<double> p;
  p.b_base = 1.0;
  p.gamma_T = 5.0;
  p.force_scale = 0.0;  // Eq. (47) as printed
  return p;
}
SmithPredictorParams<double> paper_smith() { return SmithPredictorParams<double>::paper(); }

TEST(DampingInjection, BinjIsMonotoneInRtt) {
  DampingInjectionParams<double> p = paper_damping();
  double prev = -1;
  for (int i = 0; i <= 100; ++i) {
    const double b = injected_damping(p, 0.01 * i);
    EXPECT_GT(b, prev);
    prev = b;
  }
  EXPECT_DOUBLE_EQ(injected_damping(p, 0.0), p.b_base);
  EXPECT_DOUBLE_EQ(injected_damping(p, 0.2), p.b_base * (1 + p.gamma_T * 0.2));
}

TEST(SmithPredictor, ModelHasTheDcGainAndPoleOfEquation45) {
  SmithPredictorParams<double> sp = paper_smith();
  MasterDeviceParams<double> m;
  const double dt = 1e-3;
  SmithPredictor<double> s(sp, m, dt);
  const double K = sp.k_assist, tau = m.m_x / (m.b_x + K);
  int k63 = -1;
  for (int k = 0; k < 5000; ++k) {
    s.step(V2(1.0, 0.0), V2::Zero(), Mode::assist, 0.0);
    if (k63 < 0 && s.model_output().x() >= (1 - std::exp(-1.0)) * K / (m.b_x + K)) k63 = k + 1;
  }
  EXPECT_NEAR(s.model_output().x(), K / (m.b_x + K), 1e-9);
  EXPECT_NEAR(k63 * dt, tau, 2 * dt);
  // ESCAPE switches the model gain to the guidance channel
  SmithPredictor<double> e(sp, m, dt);
  for (int k = 0; k < 5000; ++k) e.step(V2(1.0, 0.0), V2::Zero(), Mode::escape, 0.0);
  EXPECT_NEAR(e.model_output().x(), sp.k_escape / (m.b_x + sp.k_escape), 1e-9);
}

TEST(SmithPredictor, LeadsTheDelayedForceAndIsTransparentAtSteadyState) {
  SmithPredictorParams<double> sp = paper_smith();
  MasterDeviceParams<double> m;
  SmithPredictor<double> s(sp, m, 1e-3);
  const V2 F_recv(-0.4, 0.1);
  V2 F;
  // the operator starts pushing: before the round trip has passed, F* already resists the push
  for (int k = 0; k < 100; ++k) F = s.step(V2(1.0, 0.0), F_recv, Mode::assist, 0.3);
  EXPECT_LT(F.x(), F_recv.x() - 0.1);
  // holding the push for longer than the RTT: the correction vanishes, F* = F_recv
  for (int k = 0; k < 3000; ++k) F = s.step(V2(1.0, 0.0), F_recv, Mode::assist, 0.3);
  EXPECT_EIGEN_NEAR(F, F_recv, 1e-9);
}

// Closed loop of Fig. 1 on one axis pair: an operator hand (spring-damper to a moving target)
// holds the device; the mapped rate command drives a slave into a stiff wall; the wall force
// returns over the delayed channel through the Smith predictor and the damping injection.
struct LoopResult {
  double min_margin;
  double E_in;
  double balance_gap;
  double E_diss;
  double max_b;
};

LoopResult run_master_loop(double rtt, DampingInjectionParams<double> dp,
                           SmithPredictorParams<double> sp = SmithPredictorParams<double>{},
                           double seconds = 20.0) {
  const double dt = 1e-3;
  MasterDeviceParams<double> mp;
  MasterDevice<double> dev(mp);
  TeleopMapping<double> map;
  SmithPredictor<double> smith(sp, mp, dt);
  DampingInjection<double> inj(dp, mp);
  PassivityObserver<double> obs(mp);
  obs.reset();
  const std::size_t cap = std::size_t(2.0 / dt);
  DelayLine<V2> fwd(cap), bwd(cap);
  V2 p_slave = V2::Zero();
  const double wall = 1.0, k_wall = 400.0;
  const double V_start = dev.energy();
  double max_b = 0;
  for (int k = 0; k < int(seconds / dt); ++k) {
    const double t = k * dt;
    const V2 target(0.05 + 0.02 * std::sin(2 * kPi * 0.7 * t), 0.03 * std::sin(2 * kPi * 0.3 * t));
    const V2 f_h = 150.0 * (target - dev.x()) - 1.0 * dev.xdot();
    // slave side
    fwd.push(t, map.map_task(dev.x()));
    const V2 v_cmd = fwd.read(t, rtt / 2);
    p_slave += v_cmd * dt;
    V2 F_env = V2::Zero();
    if (p_slave.x() > wall) F_env.x() = -k_wall * (p_slave.x() - wall);
    bwd.push(t, saturate_norm(F_env, 3.0));
    const V2 F_recv = bwd.read(t, rtt / 2);
    // master side
    const V2 F_star = smith.step(f_h, F_recv, Mode::assist, rtt);
    const auto& c = inj.step(F_star, dev.xdot(), f_h, rtt, dt);
    dev.step(f_h, c.F, c.b, dt);
    obs.update(dev.xdot(), f_h, c.F, c.b, dt);
    max_b = std::max(max_b, c.b.maxCoeff());
  }
  // energy balance of Eq. (66), integrated: V(t) - V(0) <= E_in - E_diss + E_active, the gap being
  // the (dissipative) integrator's own loss and the workspace stops
  const double gap = (obs.E_in() - obs.E_diss() + obs.E_active()) - (dev.energy() - V_start);
  return {obs.min_passivity_margin(), obs.E_in(), gap, obs.E_diss(), max_b};
}

TEST(Passivity, OperatorPortStaysPassiveForRoundTripsUpTo700ms) {
  DampingInjectionParams<double> dp;
  for (double rtt : {0.0, 0.05, 0.1, 0.2, 0.3, 0.5, 0.7})
    for (const auto& sp : {SmithPredictorParams<double>{}, paper_smith()}) {
      const auto r = run_master_loop(rtt, dp, sp);
      EXPECT_GE(r.min_margin, -1e-9) << "RTT " << rtt;
      EXPECT_GE(r.balance_gap, -1e-9) << "RTT " << rtt;                  // the discrete device is passive
      EXPECT_LT(r.balance_gap, 0.2 * r.E_diss + 1e-6) << "RTT " << rtt;  // and the books are close
      EXPECT_LE(r.max_b, dp.b_max);
      EXPECT_GT(r.E_in, 0.0);  // the operator did work: the loop was not frozen
    }
}

TEST(Passivity, ObserverDetectsTheViolationWithoutDampingInjection) {
  DampingInjectionParams<double> none;
  none.b_base = 0.0;
  none.passivity_control = PassivityControl::off;
  // the paper's chain of (45)-(46) without a passivity layer: the predicted force of the delayed
  // stiff wall returns energy to the hand
  const auto r = run_master_loop(0.7, none, paper_smith());
  EXPECT_LT(r.min_margin, -1e-2);
}

// Ryu & Hannaford's observer/controller: while the controller is not limited, the observed energy
// never goes below zero, the controller acts only on a deficit and then dissipates exactly it.
TEST(TimeDomainPassivity, ObserverStaysNonNegativeAndTheControllerDissipatesTheDeficit) {
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> u(-1.0, 1.0), gain(-5.0, 15.0);
  TimeDomainPassivity<double> pc(TimeDomainPassivityParams<double>{1e12, 1e-9});
  const double dt = 1e-3;
  int acted = 0;
  for (int k = 0; k < 20000; ++k) {
    // mostly an active one-port (F along v gives energy out), with noise
    const V2 v(0.2 * u(rng), 0.2 * u(rng));
    const V2 F = gain(rng) * v + V2(0.1 * u(rng), 0.1 * u(rng));
    const V2 W0 = pc.observed_energy();
    const V2 out = pc.step(F, v, dt);
    for (int i = 0; i < 2; ++i) {
      const double W_nominal = W0(i) - F(i) * v(i) * dt;
      EXPECT_GE(pc.observed_energy()(i), -1e-15);
      if (W_nominal >= 0) {
        EXPECT_EQ(pc.alpha()(i), 0.0);
        EXPECT_EQ(out(i), F(i));
      } else {
        ++acted;
        EXPECT_NEAR(pc.observed_energy()(i), 0.0, 1e-15);
        EXPECT_NEAR(out(i), F(i) - pc.alpha()(i) * v(i), 1e-15);
      }
    }
  }
  EXPECT_GT(acted, 10000);  // of 40000 axis-steps: the controller's branch is exercised
}

}  // namespace
}  // namespace imavm::test
