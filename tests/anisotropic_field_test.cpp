#include "imavm/perception/anisotropic_field.hpp"

#include "test_util.hpp"

namespace imavm::test {
namespace {

using Params = AnisotropicFieldParams<double>;

TEST(AnisotropicField, DistanceGradientMatchesFiniteDifferences) {
  Params p;
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> u(-2.0, 2.0);
  for (int i = 0; i < 500; ++i) {
    const double th = u(rng);
    const Mat2<double> A = field_metric(p, th);
    const V2 x(u(rng), u(rng)), pi(u(rng), u(rng));
    if ((x - pi).norm() < 0.1) continue;
    const double h = 1e-6;
    V2 fd;
    for (int k = 0; k < 2; ++k) {
      V2 e = V2::Zero();
      e(k) = h;
      fd(k) = (anisotropic_distance(A, V2(x + e), pi) - anisotropic_distance(A, V2(x - e), pi)) / (2 * h);
    }
    EXPECT_EIGEN_NEAR(anisotropic_distance_gradient(A, x, pi), fd, 1e-6);
  }
}

// F_env = -grad U_rep (the first equality of Eq. (15)), checked by central differences of U.
TEST(AnisotropicField, RepulsionIsMinusGradientOfPotential) {
  Params p;
  std::mt19937 rng(12);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  std::vector<V2> pts;
  for (int i = 0; i < 40; ++i) pts.emplace_back(1.0 + 0.5 * u(rng), 0.6 * u(rng));
  int checked = 0;
  for (int i = 0; i < 300; ++i) {
    const V2 x(0.2 * u(rng), 0.3 * u(rng));
    const double th = u(rng);
    const auto f = field(p, x, th, pts.data(), pts.size());
    bool near_floor = false;
    for (const auto& q : pts) near_floor |= anisotropic_distance(field_metric(p, th), x, q) < 2 * p.d_floor;
    if (!f.has_obstacle() || near_floor) continue;
    const double h = 1e-7;
    V2 grad;
    for (int k = 0; k < 2; ++k) {
      V2 e = V2::Zero();
      e(k) = h;
      grad(k) = (field(p, V2(x + e), th, pts.data(), pts.size()).U -
                 field(p, V2(x - e), th, pts.data(), pts.size()).U) /
                (2 * h);
    }
    EXPECT_LE((f.F_env_W + grad).norm(), 1e-5 * std::max(1.0, f.F_env_W.norm()));
    ++checked;
  }
  EXPECT_GT(checked, 100);
}

// FieldSample::constraints are the local minima of D_i along the point order (above neither
// neighbour) with D_i < rho_0, nearest first, at most kMaxConstraints:
// checked against that definition evaluated point by point, over 4000 seeded point sets (walls
// with corners, arcs, clusters, and runs of points near x between runs beyond rho_0, which field()
// passes over a chunk at a time; sets longer than one of field()'s chunks included).
TEST(AnisotropicField, ConstraintsAreTheNearestLocalMinimaAlongTheOrder) {
  Params p;
  std::mt19937_64 rng(13);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  std::vector<V2> pts;
  int with_two = 0;
  for (int trial = 0; trial < 4000; ++trial) {
    pts.clear();
    const int kind = trial % 4;
    const int run = 20 + trial % 45;  // kind 3: the length of the runs near and far
    const int n = 1 + int(150 * std::abs(u(rng))) + (trial % 7 == 0 ? 300 : 0);
    V2 q(u(rng), u(rng));
    for (int i = 0; i < n; ++i) {
      if (kind == 0)
        q += 0.03 * V2(1.0, 0.3 * u(rng));  // a wavy wall
      else if (kind == 1)
        q = 0.8 * V2(std::cos(0.05 * i), std::sin(0.05 * i));  // an arc
      else if (kind == 2)
        q = V2(u(rng), u(rng));  // a cluster
      else                       // near x, then 3 m away, by turns
        q = (i / run) % 2 == 0 ? V2(0.6 * u(rng), 0.6 * u(rng)) : V2(3.0 + u(rng), 3.0 * u(rng));
      pts.push_back(q);
    }
    const V2 x(0.5 * u(rng), 0.5 * u(rng));
    const double th = 3 * u(rng);
    const Mat2<double> A = field_metric(p, th);
    const bool closed = (trial / 4) % 2 == 1;  // the order wraps round (a full-circle scan)
    const auto f = field(p, x, th, pts.data(), pts.size(), closed);
    std::vector<std::pair<double, std::size_t>> ref;
    const std::size_t m = pts.size();
    for (std::size_t i = 0; i < m; ++i) {
      const double D = anisotropic_distance(A, x, pts[i]);
      const std::size_t ip = (i + m - 1) % m, in = (i + 1) % m;
      const bool has_prev = (i > 0 || (closed && m > 1)) && (pts[i] - pts[ip]).norm() < p.spacing_cap;
      const bool has_next = (i + 1 < m || (closed && m > 1)) && (pts[i] - pts[in]).norm() < p.spacing_cap;
      const bool below_prev = !has_prev || D <= anisotropic_distance(A, x, pts[(i + m - 1) % m]);
      const bool not_above_next = !has_next || D <= anisotropic_distance(A, x, pts[(i + 1) % m]);
      if (below_prev && not_above_next && D < p.rho_0) ref.emplace_back(D, i);
    }
    std::sort(ref.begin(), ref.end());  // by D, ties by index (as the field keeps them)
    const std::size_t expect = std::min(ref.size(), FieldSample<double>::kMaxConstraints);
    ASSERT_EQ(f.n_constraints, expect) << "trial " << trial;
    for (std::size_t k = 0; k < expect; ++k) {
      EXPECT_NEAR(f.constraints[k].D, ref[k].first, 1e-9) << "trial " << trial << " k " << k;
      const V2 g = anisotropic_distance_gradient(A, x, pts[f.constraints[k].index]).normalized();
      EXPECT_EIGEN_NEAR(f.constraints[k].n_W, g, 1e-12);
    }
    if (expect > 0) {
      EXPECT_NEAR(f.constraints[0].D, f.D_min, 1e-12);  // the nearest point is a local minimum
    }
    with_two += expect >= 2;
  }
  EXPECT_GT(with_two, 500);
}

TEST(AnisotropicField, IsotropicCaseIsEquation15WithUnitNormals) {
  Params p;
  p.lambda_long = p.lambda_lat = 1.0;
  const V2 pt(1.0, 0.0);
  const auto f = field(p, V2(0.4, 0.0), 0.0, &pt, 1);
  const double D = 0.6, w = p.spacing_cap / p.reference_length;  // an isolated point's weight
  EXPECT_NEAR(f.F_env_W.x(), -w * p.eta * (1 / D - 1 / p.rho_0) / (D * D), 1e-12);
  EXPECT_NEAR(f.F_env_W.y(), 0.0, 1e-12);
  EXPECT_EIGEN_NEAR(f.n_W, V2(-1, 0), 1e-12);
}

TEST(AnisotropicField, CutOffBeyondRho0) {
  Params p;
  const V2 pt(0.0, 1.21);  // abeam: D = 1.21 / lambda_lat > rho_0
  const auto f = field(p, V2::Zero(), 0.0, &pt, 1);
  EXPECT_EQ(f.contributors, 0u);
  EXPECT_EQ(f.F_env_W, V2::Zero());
  EXPECT_EQ(f.U, 0.0);
  // the same distance straight ahead is inside (elongated along the heading)
  const V2 ahead(1.21, 0.0);
  const auto g = field(p, V2::Zero(), 0.0, &ahead, 1);
  EXPECT_EQ(g.contributors, 1u);
  EXPECT_NEAR(g.D_min, 1.21 / p.lambda_long, 1e-12);
  EXPECT_LT(g.F_env_W.x(), 0.0);
}

TEST(AnisotropicField, HeadingRotatesTheEllipse) {
  Params p;
  const V2 pt(0.0, 1.5);
  // heading +x: the point is abeam and out of range; heading +y: it is ahead and in range
  EXPECT_EQ(field(p, V2::Zero(), 0.0, &pt, 1).contributors, 0u);
  EXPECT_EQ(field(p, V2::Zero(), kPi / 2, &pt, 1).contributors, 1u);
}

TEST(AnisotropicField, StraightWallNormalAndCorridorFallback) {
  Params p;
  std::vector<V2> wall;
  for (int i = -40; i <= 40; ++i) wall.emplace_back(1.0, 0.02 * i);
  const auto f = field(p, V2::Zero(), 0.0, wall.data(), wall.size());
  EXPECT_EIGEN_NEAR(f.n_W, V2(-1, 0), 1e-9);
  // centre of a symmetric corridor: the aggregate cancels, the nearest point's normal is used
  std::vector<V2> corridor;
  for (int i = -40; i <= 40; ++i) {
    corridor.emplace_back(0.05 * i, 0.5);
    corridor.emplace_back(0.05 * i, -0.5);
  }
  const auto c = field(p, V2::Zero(), 0.0, corridor.data(), corridor.size());
  EXPECT_LT(c.F_env_W.norm(), 1e-9);
  EXPECT_NEAR(std::abs(c.n_W.y()), 1.0, 1e-9);
}

TEST(AnisotropicField, HeadingTrackerFollowsTravelAndHoldsAtRest) {
  HeadingTracker<double> h;
  EXPECT_NEAR(h.update(V2::Zero(), 0.3), 0.3, 1e-15);  // starts at body yaw
  EXPECT_NEAR(h.update(V2(0.0, 0.5), 0.3), kPi / 2, 1e-12);
  EXPECT_NEAR(h.update(V2(0.001, 0.0), 0.3), kPi / 2, 1e-12);  // too slow: hold
}

TEST(AnisotropicField, ValidateRejectsBadValues) {
  Params p;
  p.rho_0 = -1;
  EXPECT_THROW(p.validate(), Error);
  Params q;
  q.lambda_long = 0.5;  // < lambda_lat
  EXPECT_THROW(q.validate(), Error);
}

}  // namespace
}  // namespace imavm::test

namespace imavm::test {
namespace {
// The point weights make F_env a property of the boundary, not of the scan resolution.
TEST(AnisotropicField, RepulsionIsIndependentOfScanResolution) {
  AnisotropicFieldParams<double> p;
  World w;
  w.segments.push_back({{0.9, -3}, {0.9, 3}});
  const auto coarse = make_scan(w, pose(0, 0), 360);
  const auto fine = make_scan(w, pose(0, 0), 1440);
  auto F = [&](const Scan& s) {
    PointBuffer<double> pts(4096);
    scan_to_points(s.view(), pose(0, 0), pts);
    return field(p, V2(0, 0), 0.0, pts.data(), pts.size()).F_env_W;
  };
  const V2 a = F(coarse), b = F(fine);
  EXPECT_GT(a.norm(), 0.1);
  EXPECT_NEAR(a.norm(), b.norm(), 0.03 * b.norm());
}
}  // namespace
}  // namespace imavm::test

namespace imavm::test {
namespace {
// field() sums in chunks; it must equal Eq. (15) written point by point (U, F_env, D_min,
// nearest, contributors), for sets that end inside, at and across chunk boundaries, including
// points beyond the cut-off, inside the floor and at x itself.
TEST(AnisotropicField, ChunkedSumsMatchAPointByPointReference) {
  AnisotropicFieldParams<double> p;
  std::mt19937 rng(31);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  for (const std::size_t n : {1u, 2u, 127u, 128u, 129u, 256u, 300u, 611u}) {
    // a boundary with spacings around spacing_cap (so the capped and the uncapped weights both
    // occur), spiralling out through the cut-off
    std::vector<V2> pts;
    double ang = 0.0, rad = 0.3;
    for (std::size_t i = 0; i < n; ++i) {
      pts.emplace_back(rad * std::cos(ang), rad * std::sin(ang));
      const double step = 0.01 + 0.14 * (0.5 + 0.5 * u(rng));
      ang += step / rad;
      rad += 0.004;
    }
    const V2 x(0.1 * u(rng), 0.1 * u(rng));
    pts[n / 2] = x;  // a point at x: no direction, floored distance
    const double th = 3.0 * u(rng);
    const Mat2<double> A = field_metric(p, th);
    double U = 0;
    V2 F = V2::Zero();
    std::size_t contributors = 0, nearest = 0;
    double D_min = std::numeric_limits<double>::infinity();
    for (std::size_t i = 0; i < n; ++i) {
      const double D = anisotropic_distance(A, x, pts[i]);
      if (D < D_min) {
        D_min = D;
        nearest = i;
      }
      if (!(D < p.rho_0)) continue;
      ++contributors;
      const double Df = std::max(D, p.d_floor), a = 1.0 / Df - 1.0 / p.rho_0;
      const double w = point_weight(p, pts.data(), n, i);
      U += 0.5 * w * p.eta * a * a;
      F += w * p.eta * a / (Df * Df) * anisotropic_distance_gradient(A, x, pts[i]);
    }
    const auto f = field(p, x, th, pts.data(), n);
    EXPECT_EQ(f.contributors, contributors) << n;
    EXPECT_EQ(f.nearest, nearest) << n;
    EXPECT_NEAR(f.D_min, D_min, 1e-12) << n;
    EXPECT_NEAR(f.U, U, 1e-9 * std::max(1.0, U)) << n;
    EXPECT_EIGEN_NEAR(f.F_env_W, F, 1e-9 * std::max(1.0, F.norm()));
    EXPECT_TRUE(f.F_env_W.allFinite());
  }
}
}  // namespace
}  // namespace imavm::test
