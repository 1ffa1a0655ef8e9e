#include "imavm/shaping/modulation.hpp"

#include "imavm/control/strategy.hpp"
#include "test_util.hpp"

namespace imavm::test {
namespace {

using MP = ModulationParams<double>;

FieldSample<double> sample(double D_min, V2 n) {
  FieldSample<double> f;
  f.D_min = D_min;
  f.n_W = n.normalized();
  f.n_nearest_W = f.n_W;
  f.contributors = 1;
  return f;
}

TEST(Modulation, IdentityFarFromObstacles) {
  MP p;
  for (double D : {p.rho_0, p.rho_0 + 0.01, 10.0}) {
    const auto m = modulation_matrix(p, sample(D, V2(1, 2)), 1, V2(-1, 0));
    EXPECT_EQ(m.M, Mat2<double>::Identity());
  }
  FieldSample<double> none;  // no obstacle at all
  EXPECT_EQ(modulation_matrix(p, none, 1, V2(1, 0)).M, Mat2<double>::Identity());
  // and continuity: just inside the radius M is close to I
  const auto near = modulation_matrix(p, sample(p.rho_0 - 1e-4, V2(1, 0)), 1, V2(-1, 0));
  EXPECT_LT((near.M - Mat2<double>::Identity()).norm(), 1e-6);
}

// The lemma Theorem 2 rests on: the normal row of M is lambda_n n^T (for any tilt), so n^T M v = 0
// on the boundary; with the default tail-effect-off rule n^T M v = 0 approaching and = n^T v >= 0
// leaving. (Algebra of Eq. (21) only: the next test checks that it is the rate of D_min.)
TEST(Modulation, NormalRowIsLambdaNOnTheBoundary) {
  MP on;
  on.tail_effect = true;
  MP off;
  std::mt19937 rng(21);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  for (int i = 0; i < 2000; ++i) {
    const V2 n = V2(u(rng), u(rng)).normalized();
    const V2 v(u(rng), u(rng));
    const int k = u(rng) > 0 ? 1 : -1;
    const auto m1 = modulation_matrix(on, sample(on.r_safe, n), k, v);
    EXPECT_NEAR(n.dot(m1.M * v), 0.0, 1e-12);
    const auto m2 = modulation_matrix(off, sample(off.r_safe, n), k, v);
    if (n.dot(v) < 0) {
      EXPECT_NEAR(n.dot(m2.M * v), 0.0, 1e-12);
    } else {
      EXPECT_NEAR(n.dot(m2.M * v), n.dot(v), 1e-12);  // Nagumo: D' >= 0
    }
  }
}

// Theorem 2 on real point sets: at a position on the boundary (D_min = r_safe, the anisotropic
// distance of Eq. (13) to the nearest of the points), moving along the modulated velocity does not
// decrease D_min to first order, for 10^4 seeded point sets (arcs, walls, clusters; random metric
// heading), commands and chiralities. The same check with the normal taken as the direction of the
// summed repulsion (the paper's reading of n_i in Eq. (15), and this library's before) fails in a
// large share of the cases, so the test can tell the two apart.
TEST(Modulation, ModulatedVelocityNeverDecreasesDminOnTheBoundary) {
  AnisotropicFieldParams<double> fp;
  MP mp;
  std::mt19937_64 rng(2024);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  const double eps = 1e-6;
  int checked = 0, summed_violations = 0;
  std::vector<V2> pts;
  for (int trial = 0; trial < 10000; ++trial) {
    pts.clear();
    const int kind = trial % 3;
    if (kind == 0) {  // an arc of a circle (a cylinder seen from outside)
      const V2 c(u(rng), u(rng));
      const double r = 0.2 + std::abs(u(rng)), a0 = 3 * u(rng), span = 1 + 2 * std::abs(u(rng));
      for (int i = 0; i < 40; ++i)
        pts.push_back(c + r * V2(std::cos(a0 + span * i / 39), std::sin(a0 + span * i / 39)));
    } else if (kind == 1) {  // a wall with a corner
      const V2 a(u(rng), u(rng)), b = a + V2(u(rng), u(rng)), c2 = b + V2(u(rng), u(rng));
      for (int i = 0; i < 30; ++i) pts.push_back(a + (b - a) * (i / 29.0));
      for (int i = 1; i < 30; ++i) pts.push_back(b + (c2 - b) * (i / 29.0));
    } else {  // a cluster
      for (int i = 0; i < 25; ++i) pts.emplace_back(u(rng), u(rng));
    }
    const double theta_h = 3.2 * u(rng);
    const Mat2<double> A = field_metric(fp, theta_h);
    // a position, then the point set scaled about it so that D_min = r_safe exactly
    const V2 x(2 * u(rng), 2 * u(rng));
    double D0 = 1e9;
    for (const auto& q : pts) D0 = std::min(D0, anisotropic_distance(A, x, q));
    if (D0 < 1e-3) continue;
    for (auto& q : pts) q = x + (q - x) * (mp.r_safe / D0);
    auto D_min = [&](const V2& y) {
      double d = 1e9;
      for (const auto& q : pts) d = std::min(d, anisotropic_distance(A, y, q));
      return d;
    };
    const auto f = field(fp, x, theta_h, pts.data(), pts.size());
    ASSERT_NEAR(f.D_min, mp.r_safe, 1e-9);
    const V2 v = 0.5 * V2(u(rng), u(rng));
    const int k = u(rng) > 0 ? 1 : -1;
    // every variant on the normal of Theorem 2: IM-AVM's, and the straight one of a follower
    // steering for a trail point
    for (const ModulationVariant variant : {ModulationVariant::chiral, ModulationVariant::straight}) {
      const V2 w = modulation_matrix(mp, f, k, v, variant).M * v;
      const double rate = (D_min(x + eps * w) - D_min(x)) / eps;
      EXPECT_GE(rate, -1e-4) << "trial " << trial
                             << (variant == ModulationVariant::chiral ? " chiral" : " straight");
    }
    ++checked;
    FieldSample<double> summed = f;  // the normal taken from F_env alone
    summed.n_nearest_W = f.n_W;
    const V2 ws = modulation_matrix(mp, summed, k, v).M * v;
    if ((D_min(x + eps * ws) - D_min(x)) / eps < -1e-3) ++summed_violations;
  }
  EXPECT_GE(checked, 9900);
  EXPECT_GT(summed_violations, checked / 20) << "the check would not catch the summed-repulsion normal";
}

// A concave corner: two walls of length `length` from `apex` at headings mid +- alpha / 2, sampled
// every 0.02 m in boundary order (the far end of wall A to the apex, then the apex to the far end
// of wall B), as a scan round the inside of the corner orders them. `split` is where wall B starts.
struct Wedge {
  std::vector<V2> pts;
  std::size_t split = 0;
};
Wedge wedge(const V2& apex, double mid, double alpha, double length = 3.0) {
  Wedge w;
  const V2 a(std::cos(mid + alpha / 2), std::sin(mid + alpha / 2));
  const V2 b(std::cos(mid - alpha / 2), std::sin(mid - alpha / 2));
  const int n = int(length / 0.02);
  for (int i = n; i >= 0; --i) w.pts.push_back(apex + 0.02 * i * a);
  w.split = w.pts.size();
  for (int i = 1; i <= n; ++i) w.pts.push_back(apex + 0.02 * i * b);
  return w;
}
double min_distance(const Mat2<double>& A, const V2& x, const V2* q, std::size_t n) {
  double d = 1e9;
  for (std::size_t i = 0; i < n; ++i) d = std::min(d, anisotropic_distance(A, x, q[i]));
  return d;
}

// Theorem 2 where D_min is not smooth: at a concave corner (wedges of 30-150 deg, random
// orientation, metric heading, command and chirality) and on the boundary of one wall or of both
// at once (a tie, found by bisection and scaled onto the boundary), moving along the modulated
// velocity decreases neither wall's distance to first order, for both variants on the normal of
// Theorem 2. M v alone (the nearest wall's normal only) closes on the other wall in a large share
// of the ties, so the test can tell the two apart.
TEST(Modulation, EveryActiveConstraintHoldsOnTheBoundaryOfAConcaveCorner) {
  AnisotropicFieldParams<double> fp;
  MP mp;
  std::mt19937_64 rng(4242);
  std::uniform_real_distribution<double> u(-1.0, 1.0), u01(0.0, 1.0);
  const double eps = 1e-7, pi = 3.14159265358979;
  int ties = 0, m_alone_closes = 0;
  for (int trial = 0; trial < 5000; ++trial) {
    const double alpha = (30 + 120 * u01(rng)) * pi / 180, mid = pi * u(rng);
    Wedge w = wedge(V2::Zero(), mid, alpha);
    const double theta_h = pi * u(rng);
    const Mat2<double> A = field_metric(fp, theta_h);
    const std::size_t nA = w.split, nB = w.pts.size() - w.split;
    auto DA = [&](const V2& y) { return min_distance(A, y, w.pts.data(), nA); };
    auto DB = [&](const V2& y) { return min_distance(A, y, w.pts.data() + nA, nB); };
    // a position inside the corner: on the bisector's side of wall A (DA < DB), of wall B, or on
    // the tie between them (bisection along the arc at radius r from the apex)
    const double r = 0.3 + 1.5 * u01(rng);
    auto at = [&](double s) {
      return V2(r * std::cos(mid + s * alpha / 2), r * std::sin(mid + s * alpha / 2));
    };
    const int where = trial % 3;  // 0: tie, 1: nearer A, 2: nearer B
    V2 x;
    if (where == 0) {
      double lo = -0.95, hi = 0.95;  // DA - DB < 0 towards A (s > 0)
      if ((DA(at(hi)) - DB(at(hi))) * (DA(at(lo)) - DB(at(lo))) > 0) continue;
      for (int it = 0; it < 60; ++it) {
        const double m = 0.5 * (lo + hi);
        ((DA(at(m)) - DB(at(m))) < 0) == ((DA(at(hi)) - DB(at(hi))) < 0) ? hi = m : lo = m;
      }
      x = at(0.5 * (lo + hi));
    } else {
      x = at((where == 1 ? 1 : -1) * (0.1 + 0.85 * u01(rng)));
    }
    const double D0 = std::min(DA(x), DB(x));
    if (D0 < 1e-3) continue;
    for (auto& q : w.pts) q = x + (q - x) * (mp.r_safe / D0);  // onto the boundary
    const auto f = field(fp, x, theta_h, w.pts.data(), w.pts.size());
    ASSERT_NEAR(f.D_min, mp.r_safe, 1e-9);
    const V2 v = 0.5 * V2(u(rng), u(rng));
    const int k = u(rng) > 0 ? 1 : -1;
    const bool tie = std::abs(DA(x) - DB(x)) < 1e-9;
    for (const ModulationVariant variant : {ModulationVariant::chiral, ModulationVariant::straight}) {
      const auto m = modulation_matrix(mp, f, k, v, variant);
      const V2 out = modulated_velocity(mp, f, m, v, variant);
      EXPECT_LE(out.norm(), (m.M * v).norm() + 1e-12);
      for (int wall = 0; wall < 2; ++wall) {
        auto D = [&](const V2& y) { return wall == 0 ? DA(y) : DB(y); };
        if (D(x) > mp.r_safe + 1e-9) continue;  // not on this wall's boundary
        EXPECT_GE((D(x + eps * out) - D(x)) / eps, -1e-4)
            << "trial " << trial << " wall " << wall << " alpha " << alpha * 180 / pi;
        if (tie && variant == ModulationVariant::chiral && (D(x + eps * (m.M * v)) - D(x)) / eps < -1e-3)
          ++m_alone_closes;
      }
    }
    if (tie) ++ties;
  }
  EXPECT_GE(ties, 1200);
  EXPECT_GT(m_alone_closes, ties / 10) << "the check would not catch M v alone";
}

// Theorem 2 in closed loop at a concave corner: a point robot commanded into wedges of 30-150 deg
// (random orientation, start, command and chirality; the field's heading follows the command, as
// the leader's does) and moved along the modulated velocity with nothing else between them (no
// safety filter). Theorem 2 is a statement in continuous time; integrated at a step dt, sliding
// along a wall sampled every 0.02 m loses a little at each hop of the nearest point (the point's
// normal is not the wall's), so the check is that the deepest excursion inside the boundary
// D_min = r_safe vanishes with dt: from 50 Hz to 400 Hz it shrinks by more than the factor 8 of
// the step. Along M v alone more than a quarter of the runs end more than 5 cm inside at 50 Hz
// (most of them at the apex), four times the deepest excursion of the modulated velocity there.
TEST(Modulation, APointRobotDrivenIntoAConcaveCornerStaysOnTheFreeSide) {
  AnisotropicFieldParams<double> fp;
  MP mp;
  std::mt19937_64 rng(77);
  std::uniform_real_distribution<double> u(-1.0, 1.0), u01(0.0, 1.0);
  const double pi = 3.14159265358979;
  const double steps[] = {0.02, 0.0025};
  double deepest[2] = {0, 0};
  int runs = 0, entered_without = 0;
  for (int trial = 0; trial < 100; ++trial) {
    const double alpha = (30 + 120 * u01(rng)) * pi / 180, mid = pi * u(rng);
    const Wedge w = wedge(V2::Zero(), mid, alpha, 6.0);
    const V2 bisector(std::cos(mid), std::sin(mid));
    // from 0.3-1.3 m beyond the boundary of both walls, up to 0.3 m off the bisector
    const double d0 = (mp.r_safe + 0.3 + u01(rng)) / std::sin(alpha / 2) + 0.3;
    const V2 x0 = d0 * bisector + 0.3 * u(rng) * V2(-bisector.y(), bisector.x());
    const V2 v_cmd = 0.5 * rotation(0.35 * u(rng)) * Vec2<double>(-bisector);  // into the corner
    const double theta_h = std::atan2(v_cmd.y(), v_cmd.x());
    const Mat2<double> A = field_metric(fp, theta_h);
    if (min_distance(A, x0, w.pts.data(), w.pts.size()) < mp.r_safe + 0.2) continue;
    const int k = u(rng) > 0 ? 1 : -1;
    auto lowest = [&](double dt, bool constrained) {  // over 10 s
      V2 x = x0;
      double low = 1e9;
      for (int step = 0; step < int(10.0 / dt); ++step) {
        const auto f = field(fp, x, theta_h, w.pts.data(), w.pts.size());
        low = std::min(low, f.D_min);
        const auto m = modulation_matrix(mp, f, k, v_cmd, ModulationVariant::chiral);
        x += dt *
             (constrained ? modulated_velocity(mp, f, m, v_cmd, ModulationVariant::chiral) : V2(m.M * v_cmd));
      }
      return low;
    };
    for (int i = 0; i < 2; ++i) deepest[i] = std::max(deepest[i], mp.r_safe - lowest(steps[i], true));
    if (lowest(steps[0], false) < mp.r_safe - 0.05) ++entered_without;
    ++runs;
  }
  EXPECT_GE(runs, 95);
  EXPECT_LT(4 * deepest[0], 0.05);
  EXPECT_GT(deepest[0], 0.0) << "no excursion at all: the runs do not slide along the walls";
  EXPECT_LE(deepest[1], deepest[0] / 8) << deepest[0] << " m at 50 Hz, " << deepest[1] << " m at 400 Hz";
  EXPECT_GT(entered_without, runs / 4) << "M v alone should enter the corner";
  RecordProperty("deepest_50Hz", std::to_string(deepest[0]));
  RecordProperty("deepest_400Hz", std::to_string(deepest[1]));
}

// With one wall in range nothing changes: the modulated velocity is M v exactly (the constraints
// only act where a second local minimum of D_i is in range), and the symmetric baseline is M v
// always.
TEST(Modulation, OneWallInRangeLeavesMvUnchanged) {
  AnisotropicFieldParams<double> fp;
  MP mp;
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  std::vector<V2> wall;
  for (int i = -100; i <= 100; ++i) wall.emplace_back(0.02 * i, 0.0);
  for (int i = 0; i < 2000; ++i) {
    const V2 x(u(rng), mp.r_safe + (mp.rho_0 - mp.r_safe) * (0.5 + 0.5 * u(rng)));
    const double theta_h = 3 * u(rng);
    const auto f = field(fp, x, theta_h, wall.data(), wall.size());
    ASSERT_EQ(f.n_constraints, 1u);
    const V2 v = V2(u(rng), u(rng));
    for (const auto variant :
         {ModulationVariant::chiral, ModulationVariant::straight, ModulationVariant::symmetric}) {
      const auto m = modulation_matrix(mp, f, 1, v, variant);
      EXPECT_EQ(modulated_velocity(mp, f, m, v, variant), V2(m.M * v));
    }
  }
}

TEST(Modulation, ClosedFormEqualsEigenDecomposition) {
  MP p;
  std::mt19937 rng(22);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  for (int i = 0; i < 500; ++i) {
    const V2 n = V2(u(rng), u(rng)).normalized();
    const double D = p.r_safe + (p.rho_0 - p.r_safe) * (0.5 + 0.5 * u(rng));
    const int k = u(rng) > 0 ? 1 : -1;
    const V2 v_in = -n + 0.3 * V2(u(rng), u(rng));  // approaching
    if (n.dot(v_in) >= 0) continue;
    const auto m = modulation_matrix(p, sample(D, n), k, v_in);
    const V2 t = chiral_tangent(n, k);
    const V2 r = std::cos(m.phi) * n + std::sin(m.phi) * t;
    Mat2<double> E;
    E << r, t;
    const Mat2<double> M = E * Vec2<double>(m.lambda_n, m.lambda_t).asDiagonal() * E.inverse();
    EXPECT_EIGEN_NEAR(m.M, M, 1e-10);
    EXPECT_EIGEN_NEAR((m.M * r), (m.lambda_n * r), 1e-10);  // eigenpairs of Eq. (21)
    EXPECT_EIGEN_NEAR((m.M * t), (m.lambda_t * t), 1e-10);
  }
}

TEST(Modulation, EigenvalueSchedulesSatisfyTheorem2Requirements) {
  MP p;
  double prev_n = -1, prev_t = 1e9;
  for (int i = 0; i <= 100; ++i) {
    const double D = p.r_safe + (p.rho_0 - p.r_safe) * i / 100.0;
    const auto m = modulation_matrix(p, sample(D, V2(1, 0)), 1, V2(-1, 0));
    EXPECT_GE(m.lambda_n, prev_n);  // lambda_n rises from 0 to 1
    EXPECT_LE(m.lambda_t, prev_t);  // lambda_t falls from 1 + kappa_t to 1
    EXPECT_GE(m.lambda_t, 1.0);
    prev_n = m.lambda_n;
    prev_t = m.lambda_t;
    if (i == 0) {
      EXPECT_EQ(m.lambda_n, 0.0);
      EXPECT_NEAR(m.lambda_t, 1 + p.kappa_t, 1e-12);
    }
    if (i < 100) {
      EXPECT_GT(m.lambda_t, 1.0);
    }
  }
  EXPECT_NEAR(prev_n, 1.0, 1e-12);
  EXPECT_NEAR(prev_t, 1.0, 1e-12);
}

TEST(Modulation, SymmetricVariantIsSymmetricAndChiralIsNot) {
  MP p;
  const auto f = sample(0.6, V2(-1, 0.2));
  const auto s = modulation_matrix(p, f, 1, V2(1, 0), ModulationVariant::symmetric);
  EXPECT_EIGEN_NEAR(s.M, Mat2<double>(s.M.transpose()), 1e-14);
  const auto st = modulation_matrix(p, f, 1, V2(1, 0), ModulationVariant::straight);
  EXPECT_EIGEN_NEAR(st.M, Mat2<double>(st.M.transpose()), 1e-14);
  const auto c = modulation_matrix(p, f, 1, V2(1, 0), ModulationVariant::chiral);
  EXPECT_GT((c.M - c.M.transpose()).norm(), 1e-3);
}

// A symmetric obstacle (a wall segment centred on the x axis) and a command straight at it: along
// the approach the APF field v_cmd + k F_env has a zero (a stationary point), the vortex field
// M v_cmd has none; its lowest speed stays a clear fraction of the command.
TEST(Modulation, VortexFieldHasNoStationaryPointWhereApfHasOne) {
  AnisotropicFieldParams<double> fp;
  MP mp;
  std::vector<V2> wall;
  for (int i = -30; i <= 30; ++i) wall.emplace_back(2.0, 0.02 * i);
  const V2 v_cmd(0.5, 0.0);
  double apf_prev = 1, min_vortex = 1e9;
  bool apf_zero = false;
  for (double x = 0.0; x < 2.0 - mp.r_safe; x += 0.001) {
    for (double y : {0.0, 0.01, -0.01}) {
      const auto f = field(fp, V2(x, y), 0.0, wall.data(), wall.size());
      const V2 apf = apf_velocity(v_cmd, f.F_env_W, 0.05, 10.0);
      if (y == 0.0) {
        if (apf_prev > 0 && apf.x() <= 0) apf_zero = true;
        apf_prev = apf.x();
      }
      const auto m = modulation_matrix(mp, f, 1, v_cmd);
      min_vortex = std::min(min_vortex, (m.M * v_cmd).norm());
    }
  }
  EXPECT_TRUE(apf_zero);
  EXPECT_GT(min_vortex, 0.2);
}

TEST(Chirality, HysteresisHoldsBelowDeltaAndFollowsIntentAbove) {
  MP p;
  ChiralitySelector<double> c(p);
  const V2 n(-1, 0);  // obstacle ahead
  EXPECT_EQ(c.k_chi(), p.initial_k_chi);
  // |cross| below delta_hyst for any sign: no flip
  for (double lat : {0.05, -0.05, 0.07, -0.07}) {
    EXPECT_EQ(c.update(n, V2(0.5, lat), true), p.initial_k_chi);
  }
  // lean left strongly: the tangent turns left (t . v_cmd > 0)
  const V2 left(0.5, 0.25);
  const int k = c.update(n, left, true);
  EXPECT_GT(chiral_tangent(n, k).dot(left), 0.0);
  EXPECT_GT(chiral_tangent(n, k).y(), 0.0);
  // back to straight: k held
  EXPECT_EQ(c.update(n, V2(0.5, 0.0), true), k);
  const V2 right(0.5, -0.25);
  const int k2 = c.update(n, right, true);
  EXPECT_EQ(k2, -k);
  EXPECT_LT(chiral_tangent(n, k2).y(), 0.0);
  // no obstacle or no command: held
  EXPECT_EQ(c.update(n, left, false), k2);
  EXPECT_EQ(c.update(n, V2::Zero(), true), k2);
}

// Sliding along a wall towards its end, the normal rotates; a straight command must not read as a
// lean to the other side.
TEST(Chirality, RotatingNormalWithAStraightCommandKeepsTheSide) {
  MP p;
  ChiralitySelector<double> c(p);
  ASSERT_EQ(c.update(V2(-1, 0), V2(0.5, 0.0), true), p.initial_k_chi);  // engaged head-on
  for (int i = 0; i <= 60; ++i) {
    const double a = kPi + (i - 30) * kPi / 180;  // the normal swings +-30 deg around -x
    ASSERT_EQ(c.update(V2(std::cos(a), std::sin(a)), V2(0.5, 0.0), true), p.initial_k_chi) << i;
  }
  // leaving the obstacle releases the reference: a new obstacle is judged afresh
  c.update(V2(-1, 0), V2(0.5, 0), false);
  EXPECT_EQ(c.update(V2(0, 1), V2(0.5, 0.0), true), -p.initial_k_chi);
}

TEST(Chirality, NeverFlipsUnderNoiseBelowThreshold) {
  MP p;
  ChiralitySelector<double> c(p);
  std::mt19937 rng(23);
  std::uniform_real_distribution<double> ang(-0.9 * std::asin(p.delta_hyst), 0.9 * std::asin(p.delta_hyst));
  for (int i = 0; i < 10000; ++i) {
    const double a = ang(rng);
    ASSERT_EQ(c.update(V2(-1, 0), V2(std::cos(a), -std::sin(a)), true), p.initial_k_chi);
  }
}

}  // namespace
}  // namespace imavm::test
