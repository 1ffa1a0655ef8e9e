#include "imavm/formation/formation.hpp"

#include "test_util.hpp"

namespace imavm::test {
namespace {

using FP = FormationParams<double>;

TEST(Formation, CompressionIsLateralOnly) {
  const V2 l(-1.0, 0.8);
  const V2 pL(2.0, 1.0);
  const double th = 0.4;
  const V2 full = desired_position(pL, th, 1.0, l);
  const V2 half = desired_position(pL, th, 0.5, l);
  const Mat2<double> R = rotation(th);
  EXPECT_EIGEN_NEAR((R.transpose() * (full - pL)), l, 1e-12);
  EXPECT_EIGEN_NEAR((R.transpose() * (half - pL)), V2(-1.0, 0.4), 1e-12);
}

// Eq. (17) is the time derivative of Eq. (16) for constant sigma.
TEST(Formation, FeedforwardIsTheDerivativeOfTheDesiredPosition) {
  const V2 l(-1.0, -0.8);
  const double sigma = 0.7, h = 1e-6;
  const V2 vL(0.4, -0.2);
  const double wL = 0.3, th0 = 0.2;
  auto pd = [&](double t) { return desired_position(V2(vL * t), th0 + wL * t, sigma, l); };
  const V2 fd = (pd(h) - pd(-h)) / (2 * h);
  EXPECT_EIGEN_NEAR(feedforward_velocity(vL, wL, th0, sigma, l), fd, 1e-8);
}

TEST(Formation, CompliantGainEquation51) {
  FP p;
  EXPECT_DOUBLE_EQ(compliant_gain(p, V2::Zero()), p.k_p);
  EXPECT_DOUBLE_EQ(compliant_gain(p, V2(3, 4)), p.k_p / (1 + p.lambda_c * 5));
}

TEST(Formation, PassageWidthAndSigmaInACorridor) {
  FP p;
  World corridor;
  corridor.segments.push_back({{-5, 0.9}, {5, 0.9}});
  corridor.segments.push_back({{-5, -0.9}, {5, -0.9}});
  const auto s = make_scan(corridor, pose(0, 0.1));
  const double w = passage_width(s.view(), p);
  EXPECT_NEAR(w, 1.8, 1e-9);
  EXPECT_NEAR(sigma_raw(p, w), (1.8 - p.d_off) / p.w_nom, 1e-9);
  EXPECT_EQ(sigma_raw(p, 0.1), p.sigma_min);
  EXPECT_EQ(sigma_raw(p, 10.0), 1.0);
  // Eq. (50): geometric approach at rate beta, inside [sigma_min, 1], and back to 1 after
  FormationScaler<double> f(p);
  double prev = 1.0;
  for (int k = 0; k < 50; ++k) {
    const double sg = f.update(w);
    EXPECT_LE(sg, prev);
    EXPECT_GE(sg, p.sigma_min);
    prev = sg;
  }
  EXPECT_NEAR(f.sigma(), sigma_raw(p, w), 1e-6);
  for (int k = 0; k < 60; ++k) f.update(10.0);
  EXPECT_NEAR(f.sigma(), 1.0, 1e-6);
}

}  // namespace
}  // namespace imavm::test
