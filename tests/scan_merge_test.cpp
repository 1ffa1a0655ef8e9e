// Several mounted LiDARs as one centre scan (scan_merge.hpp): every merged return is a real surface
// point at its bearing, the layouts cover what their geometry sees, the chassis hides what it hides,
// and bad input is reported the way the controllers expect.
#include "imavm/perception/scan_merge.hpp"

#include <random>

#include "test_util.hpp"

using namespace imavm;
using namespace imavm::test;

namespace {

ScanMergeParams<double> merge_params() {
  ScanMergeParams<double> p;
  p.half_length = kHalfLength;
  p.half_width = kHalfWidth;
  return p;
}

LidarMount<double> mount(double x, double y, double yaw, double fov, std::size_t beams, bool over = false) {
  LidarMount<double> m;
  m.x = x;
  m.y = y;
  m.yaw = yaw;
  m.fov = fov;
  m.beams = beams;
  m.range_max = 5.0;
  m.over_chassis = over;
  return m;
}

/// Mount m's scan of world w from a robot at `pose`, cast independently of the merger.
std::vector<double> cast_mount(const World& w, const Pose2<double>& pose, const LidarMount<double>& m) {
  const V2 o = pose.p_W + rotation(pose.theta) * V2(m.x, m.y);
  std::vector<double> r(m.beams);
  for (std::size_t j = 0; j < m.beams; ++j) {
    const double a = pose.theta + m.yaw - 0.5 * m.fov + double(j) * m.fov / double(m.beams);
    r[j] = w.cast(o, V2(std::cos(a), std::sin(a)), m.range_max);
  }
  return r;
}

ScanView<double> merge(ScanMerger<double>& merger, const std::vector<std::vector<double>>& scans) {
  std::vector<const double*> data;
  std::vector<std::size_t> counts;
  for (const auto& s : scans) {
    data.push_back(s.data());
    counts.push_back(s.size());
  }
  return merger.merge(data.data(), counts.data());
}

/// Distance from p to the nearest surface of w.
double surface_distance(const World& w, const V2& p) {
  double d = std::numeric_limits<double>::infinity();
  for (const auto& s : w.segments) {
    const V2 e = s.b - s.a;
    const double t = clamp((p - s.a).dot(e) / e.squaredNorm(), 0.0, 1.0);
    d = std::min(d, (s.a + t * e - p).norm());
  }
  for (const auto& c : w.circles) d = std::min(d, std::abs((p - c.c).norm() - c.r));
  return d;
}

const std::vector<LidarMount<double>> kTwo270 = {
    mount(kHalfLength, kHalfWidth, 0.25 * kPi, 1.5 * kPi, 270),
    mount(-kHalfLength, -kHalfWidth, -0.75 * kPi, 1.5 * kPi, 270)};

}  // namespace

// One full-circle LiDAR at the centre with the merged scan's beams: the merge is the scan itself,
// beam for beam, over 1000 random scenes.
TEST(ScanMerge, ACentreLidarMergesToItsOwnScan) {
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  ScanMerger<double> merger({mount(0, 0, 0, 2 * kPi, 360)}, merge_params());
  for (int trial = 0; trial < 1000; ++trial) {
    const World w = random_walls_and_post(rng);
    const Pose2<double> q = pose(0.3 * u(rng), 0.3 * u(rng), kPi * u(rng));
    const Scan s = make_scan(w, q, 360, 5.0);
    const ScanView<double> m = merge(merger, {s.ranges});
    ASSERT_EQ(m.count, 360u);
    for (std::size_t b = 0; b < m.count; ++b) {
      if (!std::isfinite(s.ranges[b])) continue;  // hole filling may bridge a beam between two returns
      ASSERT_NEAR(m.ranges[b], s.ranges[b], 1e-9) << trial << " beam " << b;
    }
  }
}

// Two 270 deg scanners on opposite corners, 2000 random scenes and poses: every return of the
// merged scan lies on a surface of the world (within the bearing's half beam at its range, plus
// the interpolation of a filled hole), so the merge invents no obstacle and moves none.
TEST(ScanMerge, EveryMergedReturnLiesOnASurface) {
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  ScanMerger<double> merger(kTwo270, merge_params());
  long checked = 0;
  for (int trial = 0; trial < 2000; ++trial) {
    World w = random_walls_and_post(rng);
    const Pose2<double> q = pose(0.3 * u(rng), 0.3 * u(rng), kPi * u(rng));
    // keep the robot's own footprint clear of the world
    bool clear = true;
    for (const auto& c : footprint_corners(q, kHalfLength + 0.05, kHalfWidth + 0.05))
      clear = clear && surface_distance(w, c) > 0.05;
    if (!clear || surface_distance(w, q.p_W) < 0.6) continue;
    const ScanView<double> m = merge(merger, {cast_mount(w, q, kTwo270[0]), cast_mount(w, q, kTwo270[1])});
    for (std::size_t b = 0; b < m.count; ++b) {
      const double r = m.ranges[b];
      if (!std::isfinite(r)) continue;
      const double a = q.theta + m.angle(b);
      const V2 p = q.p_W + r * V2(std::cos(a), std::sin(a));
      // half a beam of bearing at range r, and a filled run of up to 4 beams bridging fill_jump
      const double tol = 0.5 * m.angle_increment * r + 4 * m.angle_increment * r + 0.3;
      ASSERT_LE(surface_distance(w, p), tol) << trial << " beam " << b;
      ++checked;
    }
  }
  EXPECT_GT(checked, 100000);
}

// The same scenes, the returns not filled: each is within half a beam of bearing of a surface.
TEST(ScanMerge, UnfilledReturnsAreExactToHalfABeam) {
  std::mt19937 rng(13);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  ScanMergeParams<double> p = merge_params();
  p.max_fill = 0;
  ScanMerger<double> merger(kTwo270, p);
  for (int trial = 0; trial < 2000; ++trial) {
    const World w = random_walls_and_post(rng);
    const Pose2<double> q = pose(0.3 * u(rng), 0.3 * u(rng), kPi * u(rng));
    const ScanView<double> m = merge(merger, {cast_mount(w, q, kTwo270[0]), cast_mount(w, q, kTwo270[1])});
    for (std::size_t b = 0; b < m.count; ++b) {
      const double r = m.ranges[b];
      if (!std::isfinite(r)) continue;
      const double a = q.theta + m.angle(b);
      const V2 pt = q.p_W + r * V2(std::cos(a), std::sin(a));
      ASSERT_LE(surface_distance(w, pt), 0.5 * m.angle_increment * r + 1e-9) << trial << " beam " << b;
    }
  }
}

// Coverage follows the geometry: one scanner over the chassis at the front edge sees all but the
// rear (every beam within 110 deg of ahead covered, none within 10 deg of astern); a scanner at the
// centre sees over the chassis it stands on; the two corner
// scanners at bumper height see all round; one at bumper height at the front edge sees only ahead
// (the chassis hides the rest).
TEST(ScanMerge, CoverageFollowsTheMounts) {
  const ScanMerger<double> front({mount(kHalfLength, 0, 0, 1.5 * kPi, 270, true)}, merge_params());
  const ScanView<double> f = front.view();
  for (std::size_t b = 0; b < f.count; ++b) {
    const double a = std::abs(f.angle(b));
    if (a <= 110 * kPi / 180) {
      EXPECT_EQ(f.covered[b], 1) << b;
    }
    if (a >= 170 * kPi / 180) {
      EXPECT_EQ(f.covered[b], 0) << b;
    }
  }
  // from the centre the front scanner's 270 deg look narrower: it sits ahead of the centre
  EXPECT_LT(double(front.covered_beams()) / double(f.count), 0.75);

  const ScanMerger<double> centre({mount(0, 0, 0, 2 * kPi, 360)}, merge_params());
  EXPECT_EQ(centre.covered_beams(), centre.view().count);

  const ScanMerger<double> two(kTwo270, merge_params());
  EXPECT_EQ(two.covered_beams(), two.view().count);

  const ScanMerger<double> bumper({mount(kHalfLength, 0, 0, 2 * kPi, 360, false)}, merge_params());
  const ScanView<double> g = bumper.view();
  for (std::size_t b = 0; b < g.count; ++b) {
    const double a = std::abs(g.angle(b));
    if (a <= 60 * kPi / 180) {
      EXPECT_EQ(g.covered[b], 1) << b;
    }
    if (a >= 110 * kPi / 180) {
      EXPECT_EQ(g.covered[b], 0) << b;
    }
  }
}

// A scanner at bumper height sees nothing through the chassis: a wall behind the robot gives the
// front scanner's 360 deg scan returns on its rear beams, and none of them reaches the merged scan.
TEST(ScanMerge, TheChassisHidesWhatIsBehindIt) {
  World w;
  w.segments.push_back({V2(-1.0, -3.0), V2(-1.0, 3.0)});  // behind the robot
  const LidarMount<double> m = mount(kHalfLength, 0, 0, 2 * kPi, 360, false);
  ScanMerger<double> merger({m}, merge_params());
  const std::vector<double> raw = cast_mount(w, pose(0, 0), m);
  long raw_returns = 0;
  for (double r : raw) raw_returns += std::isfinite(r);
  ASSERT_GT(raw_returns, 50);
  const ScanView<double> s = merge(merger, {raw});
  for (std::size_t b = 0; b < s.count; ++b) EXPECT_FALSE(std::isfinite(s.ranges[b])) << b;
  // over the chassis the same scanner sees the wall
  LidarMount<double> top = m;
  top.over_chassis = true;
  ScanMerger<double> over({top}, merge_params());
  const ScanView<double> t = merge(over, {raw});
  long seen = 0;
  for (std::size_t b = 0; b < t.count; ++b) seen += std::isfinite(t.ranges[b]);
  EXPECT_GT(seen, 50);
}

// Bad input: a NaN or negative range, or a scan of the wrong size, makes the merged scan unusable
// (its first beam NaN: check_scan() reports it and the controllers stop); a bad mount is refused
// when configured, naming it.
TEST(ScanMerge, BadInputIsReported) {
  ScanMerger<double> merger(kTwo270, merge_params());
  std::vector<double> a(270, 2.0), b(270, 2.0);
  EXPECT_EQ(check_scan(merge(merger, {a, b})), Status::ok);
  a[17] = std::numeric_limits<double>::quiet_NaN();
  EXPECT_EQ(check_scan(merge(merger, {a, b})), Status::non_finite_input);
  a[17] = -1.0;
  EXPECT_FALSE(is_ok(check_scan(merge(merger, {a, b}))));
  a[17] = 2.0;
  b.resize(100);
  EXPECT_FALSE(is_ok(check_scan(merge(merger, {a, b}))));
  try {
    ScanMerger<double> bad({mount(0, 0, 0, 0.0, 10)}, merge_params());
    FAIL() << "a zero field of view was accepted";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("mount 0"), std::string::npos) << e.what();
  }
  EXPECT_THROW(ScanMerger<double>({}, merge_params()), Error);
}

// footprint_exit: on the rectangle grown by the margin, for 10^4 random directions and margins.
TEST(ScanMerge, FootprintExitLiesOnTheGrownRectangle) {
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> a(-kPi, kPi), m(0.0, 0.5);
  for (int i = 0; i < 10000; ++i) {
    const double angle = a(rng);
    const V2 u(std::cos(angle), std::sin(angle));
    const double margin = i % 5 == 0 ? 0.0 : m(rng);
    const V2 p = footprint_exit(kHalfLength, kHalfWidth, u, margin) * u;
    const double dx = std::max(std::abs(p.x()) - kHalfLength, 0.0),
                 dy = std::max(std::abs(p.y()) - kHalfWidth, 0.0);
    ASSERT_NEAR(std::hypot(dx, dy), margin, 1e-9) << i;
  }
}
