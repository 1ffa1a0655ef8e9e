#include "imavm/shaping/half_planes.hpp"

#include <random>

#include "test_util.hpp"

namespace imavm::test {
namespace {

// The enumeration returns the optimum: over 2000 seeded problems (1-6 half-planes, some with
// standing still infeasible, with and without a speed disc) the answer is feasible, and no point
// of a fine polar grid over the feasible set is nearer to v_des. Infeasible problems say so.
TEST(HalfPlanes, ClosestPointIsFeasibleAndNoFeasiblePointIsNearer) {
  std::mt19937_64 rng(31);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  std::uniform_int_distribution<int> count(1, 6);
  int solved = 0, infeasible = 0;
  for (int trial = 0; trial < 2000; ++trial) {
    HalfPlane<double> c[6];
    const int m = count(rng);
    const bool zero_feasible = trial % 2 == 0;
    for (int i = 0; i < m; ++i) {
      c[i].a = V2(u(rng), u(rng)).normalized();
      c[i].b = zero_feasible ? std::abs(u(rng)) : u(rng);
    }
    const V2 v_des = 2.0 * V2(u(rng), u(rng));
    const double r =
        trial % 3 == 0 ? std::numeric_limits<double>::infinity() : v_des.norm() + 2 * std::abs(u(rng));
    bool feasible = false;
    const V2 v = closest_in_half_planes(v_des, c, m, r, feasible);
    // the grid: 80 rings to radius min(r, 5), 360 directions each
    double grid_best = std::numeric_limits<double>::infinity();
    const double r_grid = std::min(r, 5.0);
    for (int ring = 0; ring <= 80; ++ring)
      for (int d = 0; d < 360; ++d) {
        const double rho = r_grid * ring / 80.0, th = 2 * 3.14159265358979 * d / 360.0;
        const V2 y(rho * std::cos(th), rho * std::sin(th));
        if (half_plane_violation(y, c, m) <= 0) grid_best = std::min(grid_best, (y - v_des).norm());
      }
    if (!feasible) {
      ++infeasible;
      EXPECT_FALSE(std::isfinite(grid_best)) << "trial " << trial << ": a feasible grid point exists";
      continue;
    }
    ++solved;
    EXPECT_LE(half_plane_violation(v, c, m), 1e-9) << "trial " << trial;
    EXPECT_LE(v.norm(), r + 1e-9);
    EXPECT_LE((v - v_des).norm(), grid_best + 1e-9) << "trial " << trial;
    if (zero_feasible && std::isinf(r)) {
      EXPECT_LE(v.norm(), v_des.norm() + 1e-9);  // a projection
    }
  }
  EXPECT_GT(solved, 1500);
  EXPECT_GT(infeasible, 5);
}

}  // namespace
}  // namespace imavm::test
