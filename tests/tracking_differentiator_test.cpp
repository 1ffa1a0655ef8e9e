#include "imavm/tracking/tracking_differentiator.hpp"

#include "test_util.hpp"

namespace imavm::test {
namespace {

TEST(TrackingDifferentiator, TracksAStepWithBoundedAcceleration) {
  TrackingDifferentiatorParams<double> p;
  const double h = 1e-3;
  TrackingDifferentiator<1, double> td(p, h);
  Eigen::Matrix<double, 1, 1> v;
  v << 0.5;
  double prev_x2 = 0, max_acc = 0;
  for (int k = 0; k < 3000; ++k) {
    td.update(v);
    max_acc = std::max(max_acc, std::abs(td.derivative()(0) - prev_x2) / h);
    prev_x2 = td.derivative()(0);
  }
  EXPECT_NEAR(td.value()(0), 0.5, 1e-6);
  EXPECT_NEAR(td.derivative()(0), 0.0, 1e-6);
  EXPECT_LE(max_acc, p.r * (1 + 1e-9));
  // time-optimal with acceleration r: 2 sqrt(0.5 / r) seconds, give or take the filter factor
  TrackingDifferentiator<1, double> td2(p, h);
  int k = 0;
  while (std::abs(td2.value()(0) - 0.5) > 1e-3 && k < 10000) {
    td2.update(v);
    ++k;
  }
  EXPECT_NEAR(k * h, 2 * std::sqrt(0.5 / p.r), 0.1);
}

TEST(TrackingDifferentiator, DerivativeOfASine) {
  TrackingDifferentiatorParams<double> p;
  p.r = 50;
  const double h = 1e-3;
  TrackingDifferentiator<1, double> td(p, h);
  double err = 0;
  for (int k = 0; k < 6000; ++k) {
    Eigen::Matrix<double, 1, 1> v;
    v << std::sin(k * h);
    td.update(v);
    if (k > 2000) err = std::max(err, std::abs(td.derivative()(0) - std::cos(k * h)));
  }
  EXPECT_LT(err, 0.05);
}

}  // namespace
}  // namespace imavm::test
