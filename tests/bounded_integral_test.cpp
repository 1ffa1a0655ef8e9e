// The bounded_integral stage (bounded_integral.hpp): the integral of Eq. (56) held within
// +-integral_max by conditional integration, and what that does for a robot held back.
#include "imavm/tracking/bounded_integral.hpp"

#include <limits>
#include <random>

#include "imavm/tracking/anftsmc.hpp"
#include "test_util.hpp"

namespace imavm::test {
namespace {

using V3 = Vec3<double>;

// Over 2000 seeded sequences of 200 integrands and bounds: every component stays within the
// bound; a step that stays within it is the plain Euler step of (56) exactly; a component at its
// bound with an integrand pointing outwards stays on the bound; and with the largest bound the
// integral is the plain one, bit for bit.
TEST(BoundedIntegral, IsTheIntegralOfEquation56HeldWithinTheBound) {
  std::mt19937_64 rng(56);
  std::uniform_real_distribution<double> u(-1.0, 1.0), pos(0.0, 1.0);
  long held = 0, free_steps = 0;
  for (int seq = 0; seq < 2000; ++seq) {
    const double bound = 0.01 + 0.5 * pos(rng), dt = 1e-3 + 0.05 * pos(rng), scale = 5.0 * pos(rng);
    V3 z = V3::Zero(), plain = V3::Zero(), plain_ref = V3::Zero();
    for (int k = 0; k < 200; ++k) {
      const V3 w = scale * V3(u(rng), u(rng), u(rng));
      const V3 before = z;
      integrate_bounded(z, w, dt, bound);
      integrate_bounded(plain, w, dt, std::numeric_limits<double>::max());
      plain_ref += dt * w;
      ASSERT_EQ(plain, plain_ref) << "sequence " << seq << " step " << k;
      for (int i = 0; i < 3; ++i) {
        ASSERT_LE(std::abs(z(i)), bound) << "sequence " << seq << " step " << k;
        const double step = before(i) + dt * w(i);
        if (std::abs(step) <= bound) {
          ASSERT_EQ(z(i), step) << "sequence " << seq << " step " << k;
          ++free_steps;
        } else {
          ASSERT_EQ(z(i), step > 0 ? bound : -bound) << "sequence " << seq << " step " << k;
          if (std::abs(before(i)) == bound && before(i) * w(i) > 0) ++held;
        }
      }
    }
  }
  EXPECT_GT(held, 10000);  // the sweep reaches the bounds and pushes against them
  EXPECT_GT(free_steps, 100000);
}

// “The ANFTSMC's integral is bounded”, anti-windup: a robot held at rest (by a teammate it touches, by an
// obstacle) for 1-6 s while its reference asks for 0.1-0.6 m/s, then released as the reference drops to zero,
// over 60 seeded holds, directions and disturbances. The integral of (56) stays within +-integral_max in
// every component, and after the release the robot never runs faster than its (zero) reference by
// more than |s| just after the release plus sqrt(2) integral_max: with the bound dV/dt <= s^T
// (tau_rob - tau_d), so |s| does not grow while delta^ + eta exceeds the disturbance, and e = s -
// integral. Without the bound the integral winds up to c1 |v_ref| T and the robot pays it back at
// several times that speed.
TEST(BoundedIntegral, AHeldBackRobotDoesNotPayBackItsLagOnRelease) {
  MecanumParams<double> rp;
  MecanumDynamics<double> dyn(rp);
  const double dt = 1e-3;
  struct Hold {
    double worst_overshoot = 0, bound = 0, max_integral = 0;
  };
  auto run_hold = [&](const AnftsmcParams<double>& p, std::mt19937_64& rng) {
    std::uniform_real_distribution<double> u(0.0, 1.0);
    Anftsmc<double> c(p, dyn);
    const double speed = 0.1 + 0.5 * u(rng), dir = 6.283 * u(rng), hold = 1.0 + 5.0 * u(rng);
    const double d_max = 0.4 * u(rng), phase = 6.283 * u(rng);
    const V3 v_ref(speed * std::cos(dir), speed * std::sin(dir), 0.0);
    V3 q = V3::Zero(), qd = V3::Zero();
    Hold h;
    for (int k = 0; k < int(hold / dt); ++k) {  // held at rest: the plant does not move
      c.step(q, qd, v_ref, V3::Zero(), dt);
      h.max_integral = std::max(h.max_integral, c.integral().cwiseAbs().maxCoeff());
    }
    for (int k = 0; k < 4000; ++k) {  // released, the reference now zero
      const double t = k * dt;
      const V3 tau = c.step(q, qd, V3::Zero(), V3::Zero(), dt);
      if (k == 0) h.bound = c.s().norm() + std::sqrt(2.0) * p.integral_max;
      h.max_integral = std::max(h.max_integral, c.integral().cwiseAbs().maxCoeff());
      const V3 tau_d = d_max * V3(std::cos(0.7 * t + phase), std::sin(0.7 * t + phase), 0.0);
      qd += dt * dyn.acceleration(q, qd, tau, tau_d);
      q += dt * qd;
      h.worst_overshoot = std::max(h.worst_overshoot, qd.head<2>().norm());
    }
    return h;
  };
  const AnftsmcParams<double> p;
  AnftsmcParams<double> unbounded = p;
  unbounded.integral_max = 1e9;
  std::mt19937_64 rng(11), rng_unbounded(11);
  double worst = 0, worst_unbounded = 0;
  for (int trial = 0; trial < 60; ++trial) {
    const Hold h = run_hold(p, rng);
    ASSERT_LE(h.max_integral, p.integral_max + 1e-12) << trial;
    ASSERT_LE(h.worst_overshoot, h.bound + 1e-3) << trial;  // 1 mm/s: the Euler steps' slack
    ASSERT_LE(h.bound, (std::sqrt(3.0) + std::sqrt(2.0)) * p.integral_max + 1e-9) << trial;  // s = integral
    worst = std::max(worst, h.worst_overshoot);
    worst_unbounded = std::max(worst_unbounded, run_hold(unbounded, rng_unbounded).worst_overshoot);
  }
  EXPECT_GT(worst_unbounded, 5 * worst);  // the windup the bound removes
  RecordProperty("worst_overshoot_mps", std::to_string(worst));
  RecordProperty("worst_overshoot_unbounded_mps", std::to_string(worst_unbounded));
}

}  // namespace
}  // namespace imavm::test
