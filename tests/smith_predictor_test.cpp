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

// “The master leads the received force”: the slave's output filter, Eqs. (43)-(44), run by HapticFeedback
// itself; the master gets its samples some whole control steps late (the slave holds its force between
// steps). With the target held, n steps after the sample the slave renders exactly what the lead predicts,
// for random lambda, F_max, periods, targets and ages, with the default smoothing and shrink (a held target
// has no noise): the lead is exact under its model, and the received force is not.
TEST(ForceLead, IsExactForTheSlavesOutputFilterWhileItsTargetIsHeld) {
  std::mt19937_64 rng(6301);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  int received_off = 0;
  for (int trial = 0; trial < 200; ++trial) {
    HapticFeedbackParams<double> hp;
    hp.lambda = 0.05 + 0.9 * u(rng);
    hp.F_max = 1.0 + 3.0 * u(rng);
    HapticFeedback<double> slave(hp);
    ForceLeadParams<double> lp;
    lp.lambda = hp.lambda;
    lp.F_max = hp.F_max;
    lp.period = 0.02 + 0.08 * u(rng);
    ForceLead<double> lead(lp);
    // the slave converges to one target, then the target changes and is held (both inside F_max)
    const double a0 = 2 * kPi * u(rng), a1 = 2 * kPi * u(rng);
    const V2 u0 = 0.9 * hp.F_max * u(rng) * V2(std::cos(a0), std::sin(a0));
    const V2 u1 = 0.9 * hp.F_max * u(rng) * V2(std::cos(a1), std::sin(a1));
    std::vector<V2> F, target;
    for (int k = 0; k < 60; ++k) {
      const HapticOutput<double> o = slave.update_raw(k < 20 ? u0 : u1, 0.0);  // K_h = 1: u = F_env
      F.push_back(o.F_final_B);
      target.push_back(o.F_target_B);
    }
    const int k0 = 20 + int(10 * u(rng));  // the sample the master holds, after the change
    for (int k = 20; k <= k0; ++k) lead.arrive(target[std::size_t(k)]);
    const int n = 1 + int(12 * u(rng));  // whole control steps since that sample
    const double since = lp.period * n * u(rng), rtt = 2 * (lp.period * n - since) + 1e-9;
    const V2 led = lead.step(F[std::size_t(k0)], rtt, since);
    SCOPED_TRACE("trial " + std::to_string(trial) + ", n " + std::to_string(n));
    EXPECT_EIGEN_NEAR(led, F[std::size_t(k0 + n)], 1e-12);
    if ((F[std::size_t(k0)] - F[std::size_t(k0 + n)]).norm() > 1e-6) ++received_off;  // the delay matters
    ForceLeadParams<double> off = lp;
    off.share = 0.0;
    ForceLead<double> none(off);
    none.arrive(target[std::size_t(k0)]);
    EXPECT_EQ(none.step(F[std::size_t(k0)], rtt, since), F[std::size_t(k0)]);  // share 0: as it came
  }
  EXPECT_GT(received_off, 100);  // in most trials the received force is off by more than 1e-6 N
}

// The lead stays on the segment from the received force to the smoothed target (before
// saturation) and within F_max, for random target streams; a target that trends is led almost
// fully, one that only jitters about the received force is not (the shrink of “The master leads the received
// force”: with a ramp of b per step the gap is the filter's lag less the smoothing's, ((1 - lambda) / lambda
// - (1 - beta) / beta) b = 1.67 b, against a noise of b^2 / 2: s = 0.85 > 0.8; an alternating +-a about
// F_recv leaves a gap of beta / (2 - beta) a against a noise of 2 a^2: s = 0.084 < 0.1); an unknown target
// (NaN) is not led.
TEST(ForceLead, StaysBetweenTheForceAndTheTargetAndLeadsTrendsNotJitter) {
  std::mt19937_64 rng(6302);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  const ForceLeadParams<double> p;  // the defaults
  for (int trial = 0; trial < 500; ++trial) {
    ForceLead<double> lead(p);
    const int arrivals = 1 + int(20 * (u(rng) + 1));
    for (int k = 0; k < arrivals; ++k) lead.arrive(V2(1.5 * u(rng), 1.5 * u(rng)));
    const V2 F_recv(1.2 * u(rng), 1.2 * u(rng));
    const V2 led = lead.step(F_recv, 0.5 * (u(rng) + 1), 0.05 * (u(rng) + 1));
    EXPECT_LE(led.norm(), p.F_max + 1e-12);
    const V2 d = lead.target() - F_recv, m = led - F_recv;
    for (int i = 0; i < 2; ++i) {
      if (led.norm() < p.F_max - 1e-9) {  // unsaturated: on the segment, axis by axis
        EXPECT_GE(m(i) * d(i), -1e-15) << "trial " << trial;
        EXPECT_LE(std::abs(m(i)), std::abs(d(i)) + 1e-15) << "trial " << trial;
      }
    }
  }
  const double rtt = 0.4, n = std::floor(0.5 * rtt / p.period + 1e-6);
  const double moved = 1.0 - std::pow(1.0 - p.lambda, n);
  // a ramp: the slave's filter lags it; the lead moves most of (1 - (1 - lambda)^n) d
  HapticFeedbackParams<double> hp;
  HapticFeedback<double> slave(hp);
  ForceLead<double> ramp(p);
  V2 F_k = V2::Zero();
  for (int k = 0; k < 80; ++k) {
    const V2 target(0.01 * k, 0.0);
    F_k = slave.update_raw(target, 0.0).F_final_B;
    ramp.arrive(target);
  }
  const V2 d_ramp = ramp.target() - F_k;
  EXPECT_GT((ramp.step(F_k, rtt, 0.0) - F_k).x(), 0.8 * moved * d_ramp.x());
  // jitter: the target alternates about the received force
  ForceLead<double> jitter(p);
  const V2 F_mean(0.3, -0.2);
  for (int k = 0; k < 80; ++k) jitter.arrive(F_mean + V2(k % 2 ? 0.1 : -0.1, k % 2 ? -0.05 : 0.05));
  const V2 d_jit = jitter.target() - F_mean, m_jit = jitter.step(F_mean, rtt, 0.0) - F_mean;
  for (int i = 0; i < 2; ++i) EXPECT_LT(std::abs(m_jit(i)), 0.1 * moved * std::abs(d_jit(i)));
  // no target: F_recv as it came, and again after a sample without one
  ForceLead<double> blind(p);
  EXPECT_EQ(blind.step(F_mean, rtt, 0.0), F_mean);
  blind.arrive(V2(1.0, 1.0));
  blind.arrive(V2::Constant(std::nan("")));
  EXPECT_EQ(blind.step(F_mean, rtt, 0.0), F_mean);
  ForceLeadParams<double> bad = p;
  bad.target_smoothing = 0.0;
  EXPECT_THROW(bad.validate(), Error);
  bad = p;
  bad.noise_weight = -1.0;
  EXPECT_THROW(bad.validate(), Error);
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
