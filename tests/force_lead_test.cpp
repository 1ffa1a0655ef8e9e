// The force_lead stage (force_lead.hpp): the received force led along the slave's output filter by
// the sample's age.
#include "imavm/haptics/force_lead.hpp"

#include <random>

#include "imavm/haptics/haptic_feedback.hpp"
#include "test_util.hpp"

namespace imavm::test {
namespace {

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

}  // namespace
}  // namespace imavm::test
