#include "imavm/deadlock/arbitration.hpp"

#include "test_util.hpp"

namespace imavm::test {
namespace {

TEST(Arbitration, FilterConvergesToWeightedIndices) {
  ArbitrationParams<double> p;
  Arbitrator<double> a(p);
  for (int k = 0; k < 400; ++k) a.update(0.5, 0.2, 1.0, Mode::assist, 0.05);
  EXPECT_NEAR(a.alpha(), p.w1 * 0.5 + p.w2 * 0.2 + p.w3 * 1.0, 1e-9);
  // first-order: after one time constant 63 % of a step
  Arbitrator<double> b(p);
  const int n = int(std::lround(p.tau_alpha / 0.001));
  for (int k = 0; k < n; ++k) b.update(1, 1, 1, Mode::assist, 0.001);
  EXPECT_NEAR(b.alpha(), 1 - std::exp(-1.0), 0.01);
}

TEST(Arbitration, AlphaIsOneInEscapeAndBelowOneInAssist) {
  ArbitrationParams<double> p;
  Arbitrator<double> a(p);
  for (int k = 0; k < 1000; ++k) a.update(1, 1, 1, Mode::assist, 0.05);
  EXPECT_LE(a.alpha(), 1.0);
  for (int k = 0; k < 10; ++k) a.update(0.2, 0.1, 0.3, Mode::assist, 0.05);
  EXPECT_LT(a.alpha(), 1.0);
  EXPECT_EQ(a.update(0, 0, 0, Mode::escape, 0.05), 1.0);
}

TEST(Arbitration, LeaderReferenceEquation39) {
  ArbitrationParams<double> p;
  Arbitrator<double> a(p);
  for (int k = 0; k < 400; ++k) a.update(1, 0, 0, Mode::assist, 0.05);  // alpha -> w1
  const V2 vv(0.4, 0.1), ve(-0.75, 0);
  EXPECT_EIGEN_NEAR(a.reference(Mode::assist, vv, ve), ((1 - p.k_alpha * a.alpha()) * vv), 1e-12);
  EXPECT_EIGEN_NEAR(a.reference(Mode::escape, vv, ve), ve, 0.0);
}

TEST(Arbitration, ValidateRequiresWeightsSummingToOne) {
  ArbitrationParams<double> p;
  p.w3 = 0.9;
  try {
    p.validate();
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("w1 + w2 + w3"), std::string::npos);
  }
}

}  // namespace
}  // namespace imavm::test
