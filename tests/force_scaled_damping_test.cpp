// The force_scaled_damping stage (force_scaled_damping.hpp): the delay term of Eq. (47) in
// proportion to the force rendered.
#include "imavm/haptics/force_scaled_damping.hpp"

#include <random>

#include "imavm/haptics/damping_injection.hpp"
#include "test_util.hpp"

namespace imavm::test {
namespace {

// The paper's values of Eq. (47), the delay term as printed.
DampingInjectionParams<double> equation47_as_printed() {
  DampingInjectionParams<double> p;
  p.force_scale = 0.0;
  return p;
}

// Over 10^5 seeded forces, scales and round trips: the share is min(1, |F*| / force_scale) in [0, 1],
// non-decreasing in the force, 1 from |F*| = force_scale on, and B_inj lies between b_base and
// Eq. (47) as printed, growing with the force and the round trip.
TEST(ForceScaledDamping, BinjLiesBetweenBbaseAndEquation47AndGrowsWithTheForce) {
  std::mt19937_64 rng(47);
  std::uniform_real_distribution<double> pos(0.0, 1.0);
  for (int trial = 0; trial < 100000; ++trial) {
    DampingInjectionParams<double> p = equation47_as_printed();
    p.force_scale = 0.05 + 3 * pos(rng);
    const double f = 4 * pos(rng), df = 0.5 * pos(rng), rtt = pos(rng);
    const double share = delay_share(f, p.force_scale);
    ASSERT_GE(share, 0.0) << trial;
    ASSERT_LE(share, 1.0) << trial;
    ASSERT_NEAR(share, std::min(1.0, f / p.force_scale), 1e-15) << trial;
    ASSERT_LE(share, delay_share(f + df, p.force_scale)) << trial;
    const double b = injected_damping(p, rtt, f), printed = injected_damping(equation47_as_printed(), rtt, f);
    ASSERT_GE(b, p.b_base) << trial;
    ASSERT_LE(b, printed * (1 + 1e-15)) << trial;
    ASSERT_LE(b, injected_damping(p, rtt, f + df)) << trial;
    ASSERT_LE(b, injected_damping(p, rtt + 0.1, f) * (1 + 1e-15)) << trial;
    if (f >= p.force_scale) {
      ASSERT_EQ(b, printed) << trial;
    }
  }
  EXPECT_EQ(delay_share(1.0, 0.0), 1.0);  // force_scale 0: Eq. (47) as printed
  EXPECT_EQ(delay_share(std::nan(""), 2.0), 1.0);
}

// “The delay term of Eq. (47) in proportion to the force”: with force_scale F_s the delay term of (47) is in
// proportion to |F*|: b_base alone in free space at any round trip, Eq. (47) as printed from |F*| = F_s on,
// monotone in between, and F_s = 0 is Eq. (47) at any force.
TEST(ForceScaledDamping, IsBbaseInFreeSpaceAndEquation47UnderForce) {
  DampingInjectionParams<double> p = equation47_as_printed();
  p.force_scale = 0.2;
  DampingInjectionParams<double> printed = equation47_as_printed();
  for (int i = 0; i <= 20; ++i) {
    const double rtt = 0.05 * i;
    EXPECT_DOUBLE_EQ(injected_damping(p, rtt, 0.0), p.b_base) << rtt;
    EXPECT_DOUBLE_EQ(injected_damping(p, rtt, 0.2), injected_damping(printed, rtt)) << rtt;
    EXPECT_DOUBLE_EQ(injected_damping(p, rtt, 1.7), injected_damping(printed, rtt)) << rtt;
    EXPECT_DOUBLE_EQ(injected_damping(printed, rtt, 0.0), injected_damping(printed, rtt)) << rtt;
    double prev = 0;
    for (int k = 0; k <= 10; ++k) {
      const double b = injected_damping(p, rtt, 0.03 * k);
      EXPECT_GE(b, prev);
      prev = b;
    }
  }
  EXPECT_DOUBLE_EQ(injected_damping(p, 0.4, std::nan("")), injected_damping(printed, 0.4));
  p.force_scale = -0.1;
  EXPECT_THROW(p.validate(), Error);
}

}  // namespace
}  // namespace imavm::test
