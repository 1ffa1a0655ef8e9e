#include "imavm/perception/virtual_linking.hpp"

#include <random>

#include "imavm/perception/perception.hpp"

#include "test_util.hpp"

namespace imavm::test {
namespace {

PointBuffer<double> buffer(std::initializer_list<V2> pts, std::size_t cap = 1000) {
  PointBuffer<double> b(cap);
  for (const auto& p : pts) b.push(p);
  return b;
}

double max_spacing(const PointBuffer<double>& b) {
  double m = 0;
  for (std::size_t i = 0; i + 1 < b.size(); ++i) m = std::max(m, (b[i + 1] - b[i]).norm());
  return m;
}

TEST(VirtualLinking, ClosesAGapOf09WsafeAndKeeps11WsafeOpen) {
  VirtualLinkingParams<double> p;
  PointBuffer<double> out(1000);
  // 0.9 W_safe: closed with points no further apart than delta_res
  auto narrow = buffer({V2(0, 0), V2(0.9 * p.w_safe, 0)});
  ASSERT_EQ(link_points(narrow, false, p, out), Status::ok);
  EXPECT_GT(out.size(), 2u);
  EXPECT_LE(max_spacing(out), p.delta_res + 1e-12);
  for (std::size_t i = 0; i < out.size(); ++i) EXPECT_NEAR(out[i].y(), 0.0, 1e-15);  // on the segment
  // 1.1 W_safe: left open
  auto wide = buffer({V2(0, 0), V2(1.1 * p.w_safe, 0)});
  ASSERT_EQ(link_points(wide, false, p, out), Status::ok);
  EXPECT_EQ(out.size(), 2u);
}

TEST(VirtualLinking, InterpolationIsEquation14AndDoesNotDuplicateEndpoints) {
  VirtualLinkingParams<double> p;
  p.delta_res = 0.1;
  PointBuffer<double> out(100);
  auto b = buffer({V2(0, 0), V2(0.5, 0)});
  link_points(b, false, p, out);
  ASSERT_EQ(out.size(), 6u);  // p_j, 4 virtual points, p_{j+1}
  for (int k = 0; k < 6; ++k) EXPECT_NEAR(out[std::size_t(k)].x(), 0.1 * k, 1e-12);
}

// Eq. (14) point by point, bit for bit: two returns |d| apart give p_j, p_j + (m / N_step) d for
// m = 1 .. N_step - 1 with N_step = ceil(|d| / delta_res), then p_{j+1}. 20000 seeded pairs of any
// direction and spacing up to W_safe, a third of them within 1e-3 .. 1e-15 (relative) of a whole
// number of delta_res, where N_step changes and rounding decides it.
TEST(VirtualLinking, VirtualPointsAreEquation14BitForBitOverSeededSpacings) {
  VirtualLinkingParams<double> p;
  std::mt19937 rng(14);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  PointBuffer<double> out(1000);
  for (int trial = 0; trial < 20000; ++trial) {
    p.delta_res = 0.02 + 0.08 * u(rng);
    double len = p.delta_res + (0.999 * p.w_safe - p.delta_res) * u(rng);
    if (trial % 3 == 0) {  // near a multiple of delta_res
      const double k = std::floor(1.0 + u(rng) * std::min(3.0, p.w_safe / p.delta_res - 1.0));
      const double rel = std::pow(10.0, -3.0 - 12.0 * u(rng)) * (u(rng) < 0.5 ? -1.0 : 1.0);
      len = std::min(k * p.delta_res * (1.0 + rel), 0.999 * p.w_safe);
    }
    const double phi = 2 * kPi * u(rng);
    const V2 a(4 * u(rng) - 2, 4 * u(rng) - 2), d = len * V2(std::cos(phi), std::sin(phi));
    auto b = buffer({a, V2(a + d)});
    ASSERT_EQ(link_points(b, false, p, out), Status::ok);
    const V2 dd = b[1] - b[0];
    const double len2 = dd.squaredNorm();
    const int n_step = len2 > p.delta_res * p.delta_res ? int(std::ceil(std::sqrt(len2) / p.delta_res)) : 1;
    ASSERT_EQ(out.size(), std::size_t(n_step + 1))
        << "trial " << trial << " |d| / delta_res " << len / p.delta_res;
    EXPECT_EQ(out[0], b[0]);
    for (int m = 1; m < n_step; ++m) {
      const V2 want = b[0] + (double(m) / double(n_step)) * dd;
      ASSERT_EQ(out[std::size_t(m)], want) << "trial " << trial << " point " << m;
    }
    EXPECT_EQ(out[std::size_t(n_step)], b[1]);
  }
}

TEST(VirtualLinking, WrapsAroundAFullCircle) {
  VirtualLinkingParams<double> p;
  PointBuffer<double> out(1000);
  // seven points 50 degrees apart on a circle of 0.6 m: neighbours 0.51 m apart, the last and the
  // first 0.6 m (60 degrees), no chain ends anywhere
  PointBuffer<double> b(16);
  for (int k = 0; k < 7; ++k) b.push(0.6 * V2(std::cos(k * 50 * kPi / 180), std::sin(k * 50 * kPi / 180)));
  link_points(b, false, p, out);
  const std::size_t open = out.size();
  link_points(b, true, p, out);
  EXPECT_EQ(out.size(), open + std::size_t(std::ceil(0.6 / p.delta_res)) - 1);  // last -> first closed
}

TEST(VirtualLinking, ReportsTruncation) {
  VirtualLinkingParams<double> p;
  PointBuffer<double> out(5);
  auto b = buffer({V2(0, 0), V2(0.7, 0)});
  EXPECT_EQ(link_points(b, false, p, out), Status::truncated);
  EXPECT_EQ(out.size(), 5u);
}

TEST(VirtualLinking, ValidateRejectsResolutionAboveWsafe) {
  VirtualLinkingParams<double> p;
  p.delta_res = 2.0;
  EXPECT_THROW(p.validate(), Error);
}

}  // namespace
}  // namespace imavm::test

namespace imavm::test {
namespace {
// min_spacing merges dense returns; the point weights keep the repulsion what it was.
TEST(VirtualLinking, MergingDenseReturnsKeepsTheRepulsion) {
  World w;
  w.segments.push_back({{0.8, -3}, {0.8, 3}});
  const auto s = make_scan(w, pose(0, 0), 1440);
  PointBuffer<double> pts(4096), a(16384), b(16384);
  ASSERT_EQ(scan_to_points(s.view(), pose(0, 0), pts), Status::ok);
  EXPECT_NEAR(pts.range(0), (pts[0] - V2(0, 0)).norm(), 1e-12);  // ranges travel with the points
  VirtualLinkingParams<double> p;
  link_points(pts, true, p, a);
  p.min_spacing = 0.025;
  link_points(pts, true, p, b);
  EXPECT_LT(b.size(), a.size() * 3 / 4);
  for (std::size_t i = 1; i + 1 < b.size(); ++i) EXPECT_GE((b[i] - b[i - 1]).norm(), 0.025 - 1e-12);
  AnisotropicFieldParams<double> fp;
  const V2 Fa = field(fp, V2(0, 0), 0.0, a.data(), a.size()).F_env_W;
  const V2 Fb = field(fp, V2(0, 0), 0.0, b.data(), b.size()).F_env_W;
  EXPECT_NEAR(Fb.norm(), Fa.norm(), 0.05 * Fa.norm());
}
}  // namespace
}  // namespace imavm::test

namespace imavm::test {
namespace {
TEST(Scan, CheckScanAndScanToPointsAgreeOnBadInput) {
  Scan s = make_scan(World{}, pose(0, 0), 36);
  PointBuffer<double> pts(64);
  EXPECT_EQ(check_scan(s.view()), Status::ok);
  s.ranges[3] = std::nan("");
  EXPECT_EQ(check_scan(s.view()), Status::non_finite_input);
  EXPECT_EQ(scan_to_points(s.view(), pose(0, 0), pts), Status::non_finite_input);
  EXPECT_TRUE(pts.empty());
  s.ranges[3] = -0.5;
  EXPECT_EQ(check_scan(s.view()), Status::invalid_input);
  EXPECT_EQ(scan_to_points(s.view(), pose(0, 0), pts), Status::invalid_input);
  s.ranges[3] = 1.0;
  auto v = s.view();
  v.angle_increment = 0.0;
  EXPECT_EQ(check_scan(v), Status::invalid_input);
  EXPECT_EQ(scan_to_points(v, pose(0, 0), pts), Status::invalid_input);
}
}  // namespace
}  // namespace imavm::test

namespace imavm::test {
namespace {
// The beam table gives the points direct trigonometry gives, follows geometry changes (one
// table reused over a seeded sweep of scans), and refuses a scan with more beams than it holds.
TEST(Scan, BeamTableGivesTheSamePointsAsDirectTrigonometry) {
  std::mt19937 rng(41);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  BeamDirections<double> table(1080);
  PointBuffer<double> a(1080), b(1080);
  for (int trial = 0; trial < 200; ++trial) {
    const std::size_t count = 1 + std::size_t(u(rng) * 1079);
    std::vector<double> ranges(count);
    for (auto& r : ranges) r = u(rng) < 0.2 ? std::numeric_limits<double>::infinity() : 0.05 + 6.0 * u(rng);
    ScanView<double> s;
    s.ranges = ranges.data();
    s.count = count;
    s.angle_min = -3.2 + 6.4 * u(rng);
    s.angle_increment = 1e-3 + 0.05 * u(rng);
    s.range_max = 5.0;
    const Pose2<double> at = pose(-5 + 10 * u(rng), -5 + 10 * u(rng), -4 + 8 * u(rng));
    ASSERT_EQ(scan_to_points(s, at, table, a), Status::ok);
    ASSERT_EQ(scan_to_points(s, at, b), Status::ok);
    ASSERT_EQ(a.size(), b.size());
    std::size_t k = 0;
    for (std::size_t i = 0; i < count; ++i) {
      if (!(ranges[i] < s.range_max)) continue;
      EXPECT_EQ(a[k], b[k]);
      const double ang = at.theta + s.angle(i);
      EXPECT_EIGEN_NEAR(a[k], V2(at.p_W + ranges[i] * V2(std::cos(ang), std::sin(ang))), 1e-12);
      EXPECT_EQ(a.range(k), ranges[i]);
      ++k;
    }
    EXPECT_EQ(k, a.size());
  }
  const Scan big = make_scan(World{}, pose(0, 0), 36);
  BeamDirections<double> small(10);
  EXPECT_EQ(scan_to_points(big.view(), pose(0, 0), small, a), Status::invalid_input);
  EXPECT_TRUE(a.empty());
}

// A perception sized for fewer beams than a scan has refuses it (the beam table's capacity is the
// one check) and leaves P_aug empty, not holding the previous scan's points.
TEST(Perception, AScanWiderThanItsCapacityIsInvalidAndClearsPaug) {
  ObstaclePerception<double> perception(VirtualLinkingParams<double>{}, 36, 4000);
  const World w = World::u_trap(1.0, 0.8, 1.0);
  const Scan fits = make_scan(w, pose(0, 0), 36);
  ASSERT_TRUE(is_ok(perception.sense(fits.view(), pose(0, 0))));
  ASSERT_FALSE(perception.augmented().empty());
  const Scan wide = make_scan(w, pose(0, 0), 37);
  EXPECT_EQ(perception.sense(wide.view(), pose(0, 0)), Status::invalid_input);
  EXPECT_TRUE(perception.augmented().empty());
}
}  // namespace
}  // namespace imavm::test

namespace imavm::test {
namespace {
// Random scenes around a U-shaped trap (mouth 1.2-3.6 m, so both closed and open ones, some with a
// gap in the back wall), wall ends with a narrow gap and posts, seen from a random pose.
World random_scene(std::mt19937_64& rng, Pose2<double>& at) {
  std::uniform_real_distribution<double> u(0.0, 1.0);
  auto in = [&](double lo, double hi) { return lo + (hi - lo) * u(rng); };
  World w;
  const double half = in(0.6, 1.8), depth = in(1.0, 3.0), phi = in(-kPi, kPi);
  const V2 c(in(-1, 1), in(-1, 1));
  const Eigen::Matrix2d Rm = rotation(phi);
  auto add = [&](V2 a, V2 b) { w.segments.push_back({c + Rm * a, c + Rm * b}); };
  const double back_gap = u(rng) < 0.3 ? in(0.3, 1.0) : 0.0;
  add({depth, -half}, {depth, -0.5 * back_gap});
  add({depth, 0.5 * back_gap}, {depth, half});
  add({0, half}, {depth, half});
  add({0, -half}, {depth, -half});
  // two wall ends 0.3-1.2 m apart with a wall 1-3 m behind them
  const double gy = in(-4, 4), gw = in(0.3, 1.2), gx = in(-5, -3), back = in(1, 3);
  w.segments.push_back({{gx, gy + 0.5 * gw}, {gx, gy + 3}});
  w.segments.push_back({{gx, gy - 0.5 * gw}, {gx, gy - 3}});
  w.segments.push_back({{gx - back, gy - 4}, {gx - back, gy + 4}});
  for (int i = 0, k = int(in(0, 5)); i < k; ++i) w.circles.push_back({{in(-5, 5), in(-5, 5)}, in(0.1, 0.6)});
  // a pose outside the trap, in front of its mouth or beside it
  const double r = in(0.8, 3.5), a = in(-kPi, kPi);
  at =
      pose(c.x() + r * std::cos(a) - Rm(0, 0) * 1.0, c.y() + r * std::sin(a) - Rm(1, 0) * 1.0, in(-kPi, kPi));
  return w;
}

// Perception is mirror-invariant: the mirrored world seen from the mirrored pose gives the mirrored
// field (Eqs. (13)-(15) over P_aug), at every query point. A full-circle scan over [-pi, pi) maps
// beam i to beam (N - i) mod N under the mirror, so the mirrored scan is the same scan read
// backwards: any dependence of the linking on scan order shows here.
TEST(Perception, AMirroredWorldGivesTheMirroredField) {
  std::mt19937_64 rng(20261215);
  const auto lk = formation_linking<double>();
  auto open_lk = lk;
  open_lk.pocket_width = 0;
  ObstaclePerception<double> a(lk, 360, 20000), b(lk, 360, 20000), c(open_lk, 360, 20000);
  AnisotropicFieldParams<double> fp;
  int closed_pockets = 0, compared = 0, with_break = 0;
  for (int trial = 0; trial < 2000; ++trial) {
    Pose2<double> at;
    const World w = random_scene(rng, at);
    const World m = w.mirrored();
    Pose2<double> am = pose(at.p_W.x(), -at.p_W.y(), -at.theta);
    const Scan s = make_scan(w, at), sm = make_scan(m, am);
    ASSERT_TRUE(is_ok(a.sense(s.view(), at)));
    ASSERT_TRUE(is_ok(b.sense(sm.view(), am)));
    ASSERT_EQ(a.augmented().size(), b.augmented().size()) << "trial " << trial;
    ASSERT_TRUE(is_ok(c.sense(s.view(), at)));
    if (a.augmented().size() > c.augmented().size()) ++closed_pockets;
    // the property holds where the returns have a break of W_safe somewhere (not enclosed on all
    // sides, where the point buffer's seam has to cut the boundary: docs/equations.md, “Which points Eq. (14)
    // links”)
    PointBuffer<double> pts(400);
    scan_to_points(s.view(), at, pts);
    bool has_break = false;
    for (std::size_t i = 0; i < pts.size() && !has_break; ++i)
      has_break = (pts[i] - pts[i == 0 ? pts.size() - 1 : i - 1]).norm() >= lk.w_safe;
    if (!has_break) continue;
    ++with_break;
    for (const V2& q : {at.p_W, V2(at.p_W + V2(0.3, -0.2)), V2(0.5, 0.5)}) {
      const V2 qm(q.x(), -q.y());
      const auto fa = a.field_at(fp, q, 0.7), fb = b.field_at(fp, qm, -0.7);
      ASSERT_NEAR(fa.D_min, fb.D_min, 1e-9 * (1 + fa.D_min)) << "trial " << trial;
      ASSERT_NEAR(fa.F_env_W.x(), fb.F_env_W.x(), 1e-9 * (1 + fa.F_env_W.norm())) << "trial " << trial;
      ASSERT_NEAR(fa.F_env_W.y(), -fb.F_env_W.y(), 1e-9 * (1 + fa.F_env_W.norm())) << "trial " << trial;
      ++compared;
    }
  }
  EXPECT_EQ(compared, 3 * with_break);
  EXPECT_GT(with_break, 1800);     // enclosed scenes are the exception
  EXPECT_GT(closed_pockets, 100);  // the sweep exercises the pocket closing, not only open scenes
}

// A gap narrower than W_safe between two wall ends is closed although the beams through it see a
// wall behind (no consecutive returns across it); one wider than W_safe stays open.
TEST(VirtualLinking, ClosesAGapNarrowerThanWsafeWhateverLiesBehindIt) {
  VirtualLinkingParams<double> p;  // W_safe 0.8
  auto across = [&](double gap, double behind) {
    World w;
    w.segments.push_back({{2.0, 0.5 * gap}, {2.0, 4.0}});
    w.segments.push_back({{2.0, -0.5 * gap}, {2.0, -4.0}});
    w.segments.push_back({{2.0 + behind, -4.0}, {2.0 + behind, 4.0}});
    const auto s = make_scan(w, pose(0, 0));
    PointBuffer<double> pts(4096), aug(16384);
    scan_to_points(s.view(), pose(0, 0), pts);
    EXPECT_EQ(link_points(pts, true, p, aug), Status::ok);
    int n = 0;
    for (std::size_t i = 0; i < aug.size(); ++i)
      if (std::abs(aug[i].x() - 2.0) < 1e-9 && std::abs(aug[i].y()) < 0.5 * gap - 1e-6) ++n;
    return n;
  };
  for (double behind : {0.5, 2.0, 10.0}) {
    // a wall 0.5 m behind is linked to the wall ends by Eq. (14) itself (a notch, no see-through
    // gap); the pocket closing of the controllers then closes its mouth
    p = behind < 0.8 ? formation_linking<double>() : VirtualLinkingParams<double>{};
    EXPECT_GE(across(0.7, behind), int(0.7 / p.delta_res) - 2) << behind;
    EXPECT_GE(across(0.5, behind), int(0.5 / p.delta_res) - 2) << behind;
    if (behind >= 0.8) {
      EXPECT_EQ(across(0.9, behind), 0) << behind;
    }
  }
}
}  // namespace
}  // namespace imavm::test

namespace imavm::test {
namespace {
// Each virtual link records the beams of its ends (LinkScratch::link_from_beam, link_to_beam):
// the return on that beam is the link's end, over 2000 seeded worlds of walls and posts seen by
// full and partial scans, with the formation's pocket closing on.
TEST(VirtualLinking, EachLinkRecordsTheBeamsOfItsEnds) {
  std::mt19937 rng(14);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  std::size_t checked = 0;
  for (int trial = 0; trial < 2000; ++trial) {
    World w;
    for (int i = 0; i < 6; ++i) {
      const V2 a(4 * u(rng), 4 * u(rng));
      w.segments.push_back({a, a + 2.5 * V2(u(rng), u(rng))});
      w.circles.push_back({V2(4 * u(rng), 4 * u(rng)), 0.1 + 0.2 * std::abs(u(rng))});
    }
    const Pose2<double> at{V2(0.2 * u(rng), 0.2 * u(rng)), kPi * u(rng)};
    const bool full = trial % 2 == 0;
    const Scan s = make_scan(w, at, full ? 360 : 271, 5.0, full ? 2 * kPi : 1.5 * kPi);
    PointBuffer<double> pts(4096), aug(16384);
    ASSERT_EQ(scan_to_points(s.view(), at, pts), Status::ok);
    LinkScratch<double> scratch(pts.size());
    ASSERT_EQ(link_points(pts, s.view().is_full_circle(), formation_linking<double>(), aug, at.p_W, scratch),
              Status::ok);
    std::vector<int> point_of(s.ranges.size(), -1);
    for (std::size_t i = 0; i < pts.size(); ++i) point_of[std::size_t(pts.beam(i))] = int(i);
    for (std::size_t l = 0; l < scratch.links; ++l) {
      const int b_from = scratch.link_from_beam[l], b_to = scratch.link_to_beam[l];
      ASSERT_GE(b_from, 0);
      ASSERT_GE(b_to, 0);
      ASSERT_GE(point_of[std::size_t(b_from)], 0) << "trial " << trial;
      ASSERT_GE(point_of[std::size_t(b_to)], 0) << "trial " << trial;
      EXPECT_EQ(scratch.link_from[l], pts[std::size_t(point_of[std::size_t(b_from)])]) << "trial " << trial;
      EXPECT_LT((scratch.link_to[l] - pts[std::size_t(point_of[std::size_t(b_to)])]).norm(), 1e-12)
          << "trial " << trial;
      ++checked;
    }
  }
  EXPECT_GT(checked, 20000u);  // the sweep has links to check
}
}  // namespace
}  // namespace imavm::test
