// The directional_gain stage (directional_gain.hpp): Eq. (51)'s compliance relaxes only the pull
// into the obstacles.
#include "imavm/formation/directional_gain.hpp"

#include <random>

#include "test_util.hpp"

namespace imavm::test {
namespace {

using FP = FormationParams<double>;

// Eq. (52) with directional compliance: the relaxed gain acts on the error except on its part
// against the motion (ahead of the slot), which keeps k_p; at k = k_p it is Eq. (18).
TEST(DirectionalGain, CompliantReferenceNeverRelaxesFallingBack) {
  FP p;
  const V2 v_ff(0.5, 0.0);
  const double k = 0.25 * p.k_p;
  // ahead of the slot and off to the side: the backward part gets k_p, the lateral part k
  const V2 ahead(-0.3, 0.2);
  const V2 v = compliant_reference(p, v_ff, ahead, k);
  EXPECT_NEAR(v.x(), 0.5 - p.k_p * 0.3, 1e-12);
  EXPECT_NEAR(v.y(), k * 0.2, 1e-12);
  // behind the slot: all of it relaxed
  const V2 behind(0.3, 0.2);
  EXPECT_NEAR((compliant_reference(p, v_ff, behind, k) - (v_ff + k * behind)).norm(), 0.0, 1e-12);
  // full gain: Eq. (18) exactly, also at rest
  EXPECT_NEAR((compliant_reference(p, v_ff, ahead, p.k_p) - (v_ff + p.k_p * ahead)).norm(), 0.0, 1e-12);
  EXPECT_NEAR((compliant_reference(p, V2::Zero(), ahead, k) - k * ahead).norm(), 0.0, 1e-12);
  // saturated once, keeping the direction
  const V2 fast = compliant_reference(p, V2(10.0, 0.0), V2(0.0, 1.0), k);
  EXPECT_NEAR(fast.norm(), p.max_speed, 1e-12);
}

// Over 10^5 seeded states (field normal and force, formation error, on the trail or not): the
// gain is k_p exactly when the correction leads away from the obstacles (e_p . n >= 0 with an
// obstacle in range) or the follower steers for a trail point, and k_p* of Eq. (51) otherwise; so
// the correction's component along n is never weaker than Eq. (51) makes it, and a follower
// pressed against a wall (F_env large) is pulled off it at the full gain.
TEST(DirectionalGain, OnlyThePullIntoTheObstacleIsRelaxed) {
  std::mt19937 rng(61);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  FP p;
  for (int trial = 0; trial < 100000; ++trial) {
    FieldSample<double> f;
    const double phi = kPi * u(rng);
    f.n_W = V2(std::cos(phi), std::sin(phi));
    f.F_env_W = (5 + 5 * u(rng)) * f.n_W;
    f.contributors = trial % 7 == 0 ? 0 : 1;
    const V2 e(u(rng), u(rng));
    const bool on_trail = trial % 5 == 0;
    const double k = directional_gain(p, e, f, on_trail);
    const bool away = e.dot(f.n_W) >= 0 && f.has_obstacle();
    ASSERT_EQ(k, on_trail || away ? p.k_p : compliant_gain(p, f.F_env_W)) << "trial " << trial;
    ASSERT_GE(k, compliant_gain(p, f.F_env_W));
    if (away) {
      ASSERT_GT(k, compliant_gain(p, f.F_env_W));  // off the wall at the full gain
    }
  }
}

}  // namespace
}  // namespace imavm::test
