#include "imavm/tracking/anftsmc.hpp"

#include <random>

#include "imavm/tracking/velocity_tracker.hpp"
#include "test_util.hpp"

namespace imavm::test {
namespace {

using V3 = Vec3<double>;

struct LoopRun {
  double t_reach = -1;  // first time |s| <= Phi
  double tv = 0;        // total variation of tau
  double max_tau = 0;
  double final_e = 0;
  double final_s = 0;
  double V0 = 0;
  double delta_hat = 0;
};

// Closed loop of the ANFTSMC with the plant of Eq. (6) (exact nominal model) and a bounded,
// smoothly rotating disturbance |tau_d| = d_max.
LoopRun run(const AnftsmcParams<double>& p, double d_max, double seconds, const V3& e0) {
  MecanumParams<double> rp;
  MecanumDynamics<double> dyn(rp);
  Anftsmc<double> c(p, dyn);
  const double dt = 1e-3;
  V3 q = V3::Zero(), qd = e0;  // reference is zero: e = qdot
  LoopRun r;
  r.V0 = 0.5 * e0.dot(dyn.M() * e0) + d_max * d_max / (2 * p.mu);
  V3 prev = V3::Zero();
  for (int k = 0; k < int(seconds / dt); ++k) {
    const double t = k * dt;
    const V3 tau = c.step(q, qd, V3::Zero(), V3::Zero(), dt);
    if (k > 0) r.tv += (tau - prev).cwiseAbs().sum();
    prev = tau;
    r.max_tau = std::max(r.max_tau, tau.cwiseAbs().maxCoeff());
    if (r.t_reach < 0 && c.s().norm() <= p.Phi) r.t_reach = t;
    const V3 tau_d = d_max * V3(std::cos(0.5 * t), std::sin(0.5 * t), 0.0);
    qd += dt * dyn.acceleration(q, qd, tau, tau_d);
    q += dt * qd;
  }
  r.final_e = qd.norm();
  r.final_s = c.s().norm();
  r.delta_hat = c.delta_hat();
  return r;
}

TEST(Anftsmc, ExponentMustSatisfyTheFiniteTimeCondition) {
  AnftsmcParams<double> p;
  EXPECT_LT(p.rho(), 1.0);
  EXPECT_GT((1 + p.rho()) / 2, 0.5);
  p.p = 6;
  p.q = 5;  // Table 2 as printed: rho = 1.2 > 1 breaks Eq. (84)
  EXPECT_THROW(p.validate(), Error);
}

// Lemma 1 with dV/dt + kappa V^(1/2) <= 0, kappa = eta sqrt(2 / lambda_max(M)) (Eq. (80)):
// T_r <= V(0)^(1/2) / (kappa / 2).
TEST(Anftsmc, ReachesTheBoundaryLayerWithinTheLemma1Bound) {
  AnftsmcParams<double> p;
  MecanumParams<double> rp;
  const double d_max = 1.0;
  const LoopRun r = run(p, d_max, 20.0, V3(0.5, 0.0, 0.0));
  const double kappa = p.eta * std::sqrt(2.0 / rp.mass);
  const double bound = std::sqrt(r.V0) / (kappa / 2);
  ASSERT_GE(r.t_reach, 0.0) << "never reached the boundary layer";
  EXPECT_LE(r.t_reach, bound);
  EXPECT_LE(r.final_s, 2 * p.Phi);  // stays near the layer (UUB)
  EXPECT_LT(r.final_e, 0.05);       // velocity error converged
  EXPECT_GE(r.delta_hat, 0.0);
  EXPECT_LE(r.delta_hat, p.delta_max);
}

// Theorem 3 as it holds: inside the boundary layer sat(s, Phi) = s / Phi is linear, so on the exact
// plant M sdot = -(delta^ + eta) s / Phi (delta^ frozen there): the surface decays exponentially at
// r = (delta^ + eta) / (Phi m), never reaching s = 0 in finite time. The velocity error is driven
// by sdot through e = s - int w: edot = -(c1 e + c2 sig(e)^rho) - r s, so once the finite-time
// dynamics of Eq. (84) have settled |e| follows s, between (r |s| / c1) and (r |s| / c2)^(1/rho),
// and decays at a rate between r and r / rho. Over 50 seeded initial errors inside the layer, s(t)
// is that exponential within 0.5 % for 8 s, and over [6, 8] s, well after the time T84 by which
// Lemma 1 would have Eq. (84) at zero, |e| is still positive and falls at a rate in [r, r / rho]:
// exponential, not finite-time.
TEST(Anftsmc, InsideTheBoundaryLayerTheSurfaceDecaysExponentially) {
  AnftsmcParams<double> p;
  MecanumParams<double> rp;
  MecanumDynamics<double> dyn(rp);
  const double dt = 2e-4, rate = p.eta / (p.Phi * rp.mass);
  const double rho = p.rho(), alpha = (1 + rho) / 2;
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  for (int trial = 0; trial < 50; ++trial) {
    Anftsmc<double> c(p, dyn);
    V3 e0(u(rng), u(rng), 0.0);
    e0 *= 0.9 * p.Phi * std::abs(u(rng)) / std::max(e0.norm(), 1e-9);
    if (e0.norm() < 1e-4) continue;
    // Lemma 1 on Eq. (84): T84 <= V_e(0)^(1 - alpha) / (c (1 - alpha)), c = c2 2^alpha
    const double T84 =
        std::pow(0.5 * e0.squaredNorm(), 1 - alpha) / (p.c2 * std::pow(2.0, alpha) * (1 - alpha));
    V3 q = V3::Zero(), qd = e0;
    double e6 = 0, e8 = 0;
    for (int k = 0; k < int(8.0 / dt); ++k) {
      const double t = k * dt;
      const V3 tau = c.step(q, qd, V3::Zero(), V3::Zero(), dt);
      ASSERT_LT(c.s().norm(), p.Phi) << "left the layer";
      const double want = e0.norm() * std::exp(-rate * (t + dt));
      ASSERT_NEAR(c.s().norm(), want, 5e-3 * want) << "trial " << trial << " t " << t;
      qd += dt * dyn.acceleration(q, qd, tau, V3::Zero());
      q += dt * qd;
      if (k + 1 == int(6.0 / dt)) e6 = qd.norm();
    }
    e8 = qd.norm();
    ASSERT_LT(T84, 6.0) << "the finite-time bound of (84) is not before the measured window";
    ASSERT_GT(e8, 0.0) << "trial " << trial;
    const double measured = -std::log(e8 / e6) / 2.0;  // [1/s]
    EXPECT_GE(measured, 0.98 * rate) << "trial " << trial;
    EXPECT_LE(measured, 1.02 * rate / rho) << "trial " << trial;
  }
}

TEST(Anftsmc, BoundaryLayerRemovesChattering) {
  AnftsmcParams<double> smooth;
  AnftsmcParams<double> sign = smooth;
  sign.Phi = 1e-6;  // practically sgn(s)
  const LoopRun a = run(smooth, 1.0, 10.0, V3(0.5, -0.3, 0.1));
  const LoopRun b = run(sign, 1.0, 10.0, V3(0.5, -0.3, 0.1));
  // smooth: total variation a few times the torque range (plus the slowly rotating disturbance)
  EXPECT_LT(a.tv, 10 * a.max_tau + 10.0);
  // signum version chatters: an order of magnitude more variation
  EXPECT_GT(b.tv, 10 * a.tv);
}

TEST(Anftsmc, ErrorDecaysWithTheRederivedSigns) {
  AnftsmcParams<double> p;
  const V3 e0(0.5, 0.5, 0.2);
  const LoopRun r = run(p, 0.0, 5.0, e0);
  EXPECT_LT(r.final_e, 0.01 * e0.norm());  // with the printed +c1 e the error would grow
}

TEST(Anftsmc, IntegralResetEquation37) {
  AnftsmcParams<double> p;
  MecanumDynamics<double> dyn{MecanumParams<double>{}};
  Anftsmc<double> c(p, dyn);
  for (int k = 0; k < 100; ++k) c.step(V3::Zero(), V3(0.3, 0, 0), V3::Zero(), V3::Zero(), 1e-3);
  EXPECT_GT(c.integral().norm(), 0.0);
  c.reset_integral();
  EXPECT_EQ(c.integral(), V3::Zero());
}

TEST(VelocityTracker, TracksAStepReferenceOnTheDynamicModel) {
  VelocityTrackerParams<double> tp;
  MecanumParams<double> rp;
  VelocityTracker<double> vt(tp, rp);
  MecanumDynamics<double> dyn(rp);
  vt.reset(0.0);
  vt.set_reference(V2(0.5, 0.2), 0.0);
  V3 q = V3::Zero(), qd = V3::Zero();
  for (int k = 0; k < 4000; ++k) {
    const auto o = vt.step(q, qd);
    ASSERT_TRUE(is_ok(o.status));
    EXPECT_LE(o.tau_wheels.cwiseAbs().maxCoeff(), rp.max_wheel_torque + 1e-12);
    const V3 tau_B = body_force(rp, o.tau_wheels);
    qd += 1e-3 * dyn.acceleration(q, qd, V3(rotation3(q(2)) * tau_B), V3::Zero());
    q += 1e-3 * qd;
  }
  EXPECT_NEAR(qd(0), 0.5, 0.01);
  EXPECT_NEAR(qd(1), 0.2, 0.01);
  EXPECT_NEAR(q(2), 0.0, 0.01);
}

}  // namespace
}  // namespace imavm::test
