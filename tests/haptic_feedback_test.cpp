#include "imavm/haptics/haptic_feedback.hpp"

#include "test_util.hpp"

namespace imavm::test {
namespace {

TEST(Haptic, WorldToBodyEquation40) {
  EXPECT_EIGEN_NEAR(world_to_body(V2(1, 0), kPi / 2), V2(0, -1), 1e-15);
  EXPECT_EIGEN_NEAR(world_to_body(V2(0, 1), kPi / 2), V2(1, 0), 1e-15);
}

TEST(Haptic, AvoidanceIsLogScaledAlongTheRepulsion) {
  const V2 F(-3, 4);  // |F| = 5
  const V2 a = avoidance_force(F, 1.0);
  EXPECT_NEAR(a.norm(), std::log(6.0), 1e-12);
  EXPECT_NEAR(a.normalized().dot(F.normalized()), 1.0, 1e-12);
  EXPECT_EQ(avoidance_force(V2::Zero(), 1.0), V2::Zero());
  // sub-linear: ten times the repulsion is far less than ten times the force
  EXPECT_LT(avoidance_force(V2(100, 0), 1.0).norm(), 3 * avoidance_force(V2(10, 0), 1.0).norm());
}

TEST(Haptic, EscapeBlocksAvoidanceAndGuidesWithKguide) {
  HapticFeedbackParams<double> p;
  HapticFeedback<double> h(p);
  HapticOutput<double> o;
  for (int k = 0; k < 100; ++k) o = h.update(Mode::escape, V2(-50, 0), V2(0, -0.75), 0.0);
  EXPECT_EQ(o.F_avoid_B, V2::Zero());
  EXPECT_NEAR(o.F_guide_B.norm(), p.k_guide, 1e-12);
  EXPECT_NEAR(o.F_final_B.norm(), p.k_guide, 1e-9);  // the low-pass has converged
  EXPECT_LT(o.F_final_B.y(), 0.0);
}

TEST(Haptic, LowPassAndSaturation) {
  HapticFeedbackParams<double> p;
  HapticFeedback<double> h(p);
  const auto first = h.update(Mode::assist, V2(-1, 0), V2::Zero(), 0.0);
  EXPECT_NEAR(first.F_final_B.x(), -p.lambda * std::log(2.0), 1e-12);  // Eq. (43) one step
  HapticOutput<double> o;
  for (int k = 0; k < 200; ++k) o = h.update(Mode::assist, V2(-1e6, 0), V2::Zero(), 0.0);
  EXPECT_NEAR(o.F_final_B.norm(), p.F_max, 1e-12);  // Eq. (44)
}

}  // namespace
}  // namespace imavm::test
