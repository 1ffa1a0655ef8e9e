// The slew_limit stage (slew_limit.hpp): the follower's reference changes by at most accel_max dt.
#include "imavm/formation/slew_limit.hpp"

#include <random>

#include "test_util.hpp"

namespace imavm::test {
namespace {

// Over 10^5 seeded pairs (last reference, new one) and limits: the step from the last reference
// is at most accel_max dt long and points where the new reference lies; a new reference within
// reach is taken as it is (to round-off).
TEST(SlewLimit, StepsAtMostAccelMaxDtTowardsTheNewReference) {
  std::mt19937 rng(51);
  std::uniform_real_distribution<double> u(-1.0, 1.0), pos(0.0, 1.0);
  for (int trial = 0; trial < 100000; ++trial) {
    const V2 last(u(rng), u(rng)),
        v = trial % 5 == 0 ? V2(last + 0.01 * V2(u(rng), u(rng))) : V2(u(rng), u(rng));
    const double a = 0.1 + 8 * pos(rng), dt = 0.01 + 0.09 * pos(rng);
    const V2 out = slew_limited(last, v, a, dt);
    const V2 step = out - last, want = v - last;
    ASSERT_LE(step.norm(), a * dt * (1 + 1e-12) + 1e-15) << "trial " << trial;
    if (want.norm() <= a * dt) {
      ASSERT_LE((out - v).norm(), 1e-12) << "trial " << trial;
    } else {
      ASSERT_NEAR(step.norm(), a * dt, 1e-12) << "trial " << trial;
      ASSERT_NEAR(step.dot(want), step.norm() * want.norm(), 1e-9)
          << "trial " << trial;  // the same direction
    }
  }
}

// From rest towards a step of the reference to V: the speed ramps by accel_max dt per step and
// reaches V after ceil(|V| / (accel_max dt)) steps, then holds it.
TEST(SlewLimit, AStepIsRampedAtAccelMax) {
  const double a = 4.0, dt = 0.05;
  const V2 V(0.3, -0.4);  // 0.5 m/s: 2.5 steps of 0.2 m/s
  V2 ref = V2::Zero();
  for (int k = 1; k <= 5; ++k) {
    ref = slew_limited(ref, V, a, dt);
    EXPECT_NEAR(ref.norm(), std::min(k * a * dt, V.norm()), 1e-12) << "step " << k;
  }
  EXPECT_LE((ref - V).norm(), 1e-15);
}

}  // namespace
}  // namespace imavm::test
