#include "imavm/deadlock/free_flux.hpp"

#include <Eigen/LU>

#include <algorithm>
#include <limits>
#include <random>

#include "test_util.hpp"

namespace imavm::test {
namespace {

// Ranges over 360 beams: `deep` inside the given angular intervals [deg, body frame], `wall`
// elsewhere.
Scan openings(std::vector<std::pair<double, double>> deg, double deep, double wall) {
  Scan s;
  s.range_max = 5.0;
  s.angle_increment = 2 * kPi / 360;
  s.angle_min = -kPi;
  s.ranges.assign(360, wall);
  for (int i = 0; i < 360; ++i) {
    const double a = (s.angle_min + i * s.angle_increment) * 180 / kPi;
    for (auto [lo, hi] : deg) {
      const bool in = lo <= hi ? (a >= lo && a <= hi) : (a >= lo || a <= hi);
      if (in) s.ranges[std::size_t(i)] = deep;
    }
  }
  return s;
}

// A scan whose last beam repeats its first (beams at -180, -179, ..., +180 deg: 361 beams), as
// drivers that report both ends give it: the same world as openings() with the +180 beam appended.
Scan closed(const Scan& s) {
  Scan c = s;
  c.ranges.push_back(s.ranges.front());
  return c;
}

// wrap_angle runs per beam in the controllers; whichever branch it takes (in range, a few turns,
// far away) the result lies in [-pi, pi) and differs from the input by whole turns.
TEST(Angles, WrapAngleLandsInRangeWholeTurnsAway) {
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> near(-40 * kPi, 40 * kPi), far(-1e7, 1e7), in(-kPi, kPi);
  for (int trial = 0; trial < 100000; ++trial) {
    const double a = trial % 3 == 0 ? near(rng) : (trial % 3 == 1 ? far(rng) : in(rng));
    const double w = wrap_angle(a);
    ASSERT_GE(w, -kPi) << a;
    ASSERT_LT(w, kPi) << a;
    const double turns = (a - w) / (2 * kPi);
    ASSERT_NEAR(turns, std::round(turns), 1e-12 * std::max(1.0, std::abs(a))) << a;
    if (a >= -kPi && a < kPi) {
      ASSERT_EQ(w, a);  // already in range: unchanged, to the bit
    }
  }
  EXPECT_EQ(wrap_angle(kPi), -kPi);
  EXPECT_TRUE(std::isnan(wrap_angle(std::numeric_limits<double>::quiet_NaN())));
  EXPECT_TRUE(std::isnan(wrap_angle(std::numeric_limits<double>::infinity())));
}

// The beams for_each_beam_within visits are exactly those the full test over every beam keeps,
// in ascending order, for any scan layout (partial, full, several turns), heading and window; it
// stops where its function says so. for_each_beam_run_within passes the same beams as runs of
// consecutive beams, each as long as it can be (no two adjacent), and nearest_within is the smallest
// clipped range among them.
TEST(Angles, BeamsWithinAWindowAreThoseTheFullTestKeeps) {
  std::mt19937 rng(8);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  std::vector<double> ranges(2000, 1.0);
  int runs_checked = 0;
  for (int trial = 0; trial < 20000; ++trial) {
    for (double& r : ranges) r = u(rng) < 0.1 ? std::numeric_limits<double>::infinity() : 6.0 * u(rng);
    ScanView<double> scan;
    scan.ranges = ranges.data();
    scan.count = 1 + std::size_t(u(rng) * 1200);
    const double turns = trial % 3 == 0 ? 1.0 : u(rng) * 2.5;
    scan.angle_increment = turns * 2 * kPi / double(scan.count);
    scan.angle_min = (u(rng) - 0.5) * (trial % 5 == 0 ? 200.0 : 8.0);
    const double heading = (u(rng) - 0.5) * 20, half = u(rng) * (trial % 7 == 0 ? 4.0 : 1.5);
    std::vector<std::size_t> want, got, from_runs;
    double nearest = scan.range_max;
    for (std::size_t i = 0; i < scan.count; ++i)
      if (!(std::abs(wrap_angle(scan.angle(i) - heading)) > half)) {
        want.push_back(i);
        nearest = std::min(nearest, scan.clipped(i));
      }
    for_each_beam_within(scan, heading, half, [&](std::size_t i) {
      got.push_back(i);
      return true;
    });
    ASSERT_EQ(got, want) << "trial " << trial;
    std::size_t last_end = 0;
    bool first_run = true;
    for_each_beam_run_within(scan, heading, half, [&](std::size_t b, std::size_t e) {
      EXPECT_LT(b, e) << "trial " << trial;
      if (!first_run) {
        EXPECT_GT(b, last_end) << "trial " << trial;  // not adjacent to the run before
      }
      for (std::size_t i = b; i < e; ++i) from_runs.push_back(i);
      first_run = false;
      last_end = e;
      ++runs_checked;
      return true;
    });
    ASSERT_EQ(from_runs, want) << "trial " << trial;
    ASSERT_EQ(nearest_within(scan, heading, half), nearest) << "trial " << trial;
    if (!want.empty()) {  // stopped after the k-th beam: the first k, nothing after
      const std::size_t k = 1 + std::size_t(u(rng) * double(want.size() - 1));
      std::vector<std::size_t> stopped;
      for_each_beam_within(scan, heading, half, [&](std::size_t i) {
        stopped.push_back(i);
        return stopped.size() < k;
      });
      ASSERT_EQ(stopped, std::vector<std::size_t>(want.begin(), want.begin() + long(k))) << "trial " << trial;
    }
  }
  EXPECT_GT(runs_checked, 20000);
}

TEST(FreeFlux, AScanRepeatingItsFirstBeamIsAFullCircle) {
  EscapeParams<double> p;
  // the widest opening straddles +-180 deg (60 deg) and beats a 44 deg one at 0: only a search
  // that wraps round sees it whole; cut at the seam it counts as two 30 deg halves
  const Scan s = openings({{150, -150}, {-22, 22}}, 5.0, 0.5);
  const Scan c = closed(s);
  EXPECT_TRUE(s.view().is_full_circle());
  EXPECT_FALSE(c.view().is_full_circle());
  EXPECT_TRUE(c.view().repeats_first_beam());
  EXPECT_TRUE(c.view().canonical().is_full_circle());
  EXPECT_EQ(c.view().canonical().count, s.view().count);
  for (double yaw : {0.0, 1.0, -2.5}) {
    const auto a = max_flux_heading(s.view(), p, yaw);
    const auto b = max_flux_heading(c.view(), p, yaw);
    EXPECT_NEAR(std::abs(wrap_angle(b.theta_esc_W - yaw)), kPi, kPi / 360 + 1e-9) << yaw;  // half a beam
    EXPECT_EQ(a.k_max, b.k_max);
    EXPECT_DOUBLE_EQ(a.flux, b.flux);
    EXPECT_DOUBLE_EQ(a.theta_esc_W, b.theta_esc_W);
  }
  // a scan one beam short of the circle and one beam over it are not full circles
  Scan shorter = s;
  shorter.ranges.pop_back();
  EXPECT_FALSE(shorter.view().repeats_first_beam());
  Scan over = closed(c);
  EXPECT_FALSE(over.view().repeats_first_beam());
  EXPECT_EQ(over.view().canonical().count, over.view().count);
}

TEST(FreeFlux, PicksTheWidestDeepOpening) {
  EscapeParams<double> p;
  // a narrow deep gap at 90 deg (10 deg wide), a wide deep opening at -45 deg (60 deg wide),
  // and a wide but shallow one at 160 deg
  Scan s = openings({{85, 95}, {-75, -15}}, 5.0, 0.5);
  for (int i = 0; i < 360; ++i) {
    const double a = (s.angle_min + i * s.angle_increment) * 180 / kPi;
    if (a > 130 && a < 179) s.ranges[std::size_t(i)] = 1.0;
  }
  const auto h = max_flux_heading(s.view(), p, 0.0);
  EXPECT_NEAR(h.theta_esc_W, -45 * kPi / 180, 2 * kPi / 180);
  EXPECT_NEAR(h.u_esc_W.norm(), 1.0, 1e-12);
}

TEST(FreeFlux, OpeningAcrossPlusMinusPiScoresWhole) {
  EscapeParams<double> p;
  // the opening spans 150..180 and -180..-150 (60 deg centred on the back); a 40 deg one at 0
  Scan s = openings({{150, -150}, {-20, 20}}, 5.0, 0.5);
  const auto h = max_flux_heading(s.view(), p, 0.0);
  EXPECT_NEAR(std::abs(h.theta_esc_W), kPi, 2 * kPi / 180);
  // rotated robot: the heading is in the world frame (Eq. (34))
  const auto g = max_flux_heading(s.view(), p, kPi / 2);
  EXPECT_NEAR(wrap_angle(g.theta_esc_W - (-kPi / 2)), 0.0, 2 * kPi / 180);
}

TEST(FreeFlux, LimitedFieldOfViewCountsOutsideAsBlocked) {
  EscapeParams<double> p;
  Scan s;
  s.range_max = 5.0;
  s.angle_increment = kPi / 180;
  s.angle_min = -kPi / 2;
  s.ranges.assign(181, 0.5);
  for (int i = 0; i < 30; ++i) s.ranges[std::size_t(i)] = 5.0;    // open at the right edge
  for (int i = 80; i < 120; ++i) s.ranges[std::size_t(i)] = 5.0;  // open ahead, wider
  const auto h = max_flux_heading(s.view(), p, 0.0);
  EXPECT_NEAR(h.theta_esc_W, s.angle_min + 99.5 * s.angle_increment, 2 * kPi / 180);
}

// A seeded scan for the cut_at_links sweeps: by trial, 271 beams over 270 deg, 360 or 1080 over a
// full circle (starting at -pi or 0.3 rad); each beam returns (at 0.5-4.5 m) when a draw exceeds
// `no_return`, else sees nothing (6 m, beyond range_max).
Scan links_sweep_scan(int trial, std::mt19937& rng, double no_return) {
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  Scan s;
  const int beams = trial % 3 == 0 ? 271 : trial % 3 == 1 ? 360 : 1080;
  s.range_max = 5.0;
  s.angle_increment = (trial % 3 == 0 ? 1.5 * kPi : 2 * kPi) / beams;
  s.angle_min = trial % 3 == 0 ? -0.75 * kPi : (trial % 2 ? -kPi : 0.3);
  s.ranges.assign(std::size_t(beams), 6.0);
  for (auto& r : s.ranges)
    if (u(rng) > no_return) r = 2.5 + 2 * u(rng);
  return s;
}

// Beam k's range cut at every link, with cut_at_links' arithmetic (the reference: every beam tested).
double cut_every_link(const Scan& s, const BeamDirections<double>& dirs, const Pose2<double>& pose,
                      const std::vector<V2>& from, const std::vector<V2>& to, int k,
                      const std::vector<int>* from_beam = nullptr,
                      const std::vector<int>* to_beam = nullptr) {
  const Mat2<double> Rt = rotation(pose.theta).transpose();
  double out = s.ranges[std::size_t(k)];
  const V2& uk = dirs[std::size_t(k)];
  for (std::size_t l = 0; l < from.size(); ++l) {
    // with the ends' beams given (both known, less than 0.9 pi apart the shorter way round), a
    // link is not tested on its ends' own beams
    if (from_beam != nullptr && (*from_beam)[l] >= 0 && (*to_beam)[l] >= 0 &&
        (k == (*from_beam)[l] || k == (*to_beam)[l])) {
      const ScanView<double> v = s.view();
      const long n = long(v.count), d = std::abs((*from_beam)[l] - (*to_beam)[l]);
      if (double(v.is_full_circle() ? std::min(d, n - d) : d) * v.angle_increment < 0.9 * kPi) continue;
    }
    const V2 a = Rt * V2(from[l] - pose.p_W), b = Rt * V2(to[l] - pose.p_W), e = b - a;
    const double den = uk.x() * e.y() - uk.y() * e.x();
    if (std::abs(den) < 1e-12) continue;
    const double r = (a.x() * e.y() - a.y() * e.x()) / den, lambda = (a.x() * uk.y() - a.y() * uk.x()) / den;
    if (r >= 0 && lambda >= 0 && lambda <= 1 && !(out <= r)) out = r;
  }
  return out;
}

// cut_at_links: every beam ends at the nearest of its return and its crossings with the links,
// whatever the links and the pose: the beams a link tests are found from its ends' bearings, and
// the result is exactly (bit for bit) that of testing every beam with the same arithmetic, and
// within 1e-9 of the crossing solved independently. Full circles (the run of indices) and partial
// scans (the window search); long links, links between neighbouring beams, and links passing close
// by the sensor, where the bearings span nearly half a turn.
TEST(FreeFlux, LinksCutEveryBeamThatCrossesThem) {
  std::mt19937 rng(21);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  for (int trial = 0; trial < 3000; ++trial) {
    const Scan s = links_sweep_scan(trial, rng, 0.5);
    const int beams = int(s.ranges.size());
    const ScanView<double> view = s.view();
    BeamDirections<double> dirs(static_cast<std::size_t>(beams));
    ASSERT_TRUE(dirs.update(view));
    const Pose2<double> pose{V2(u(rng), u(rng)), kPi * u(rng)};
    std::vector<V2> from, to;
    for (int l = 0; l < 12; ++l) {
      from.push_back(pose.p_W + 3 * V2(u(rng), u(rng)));
      const double len = l % 3 == 0 ? 0.8 : l % 3 == 1 ? 0.05 : 2.5;
      to.push_back(from.back() + len * V2(u(rng), u(rng)));
    }
    // a link passing within a few millimetres of the sensor
    const V2 d(u(rng), u(rng));
    from.push_back(pose.p_W + 0.4 * d + 0.003 * V2(-d.y(), d.x()));
    to.push_back(pose.p_W - 0.4 * d + 0.003 * V2(-d.y(), d.x()));
    std::vector<double> out(static_cast<std::size_t>(beams));
    cut_at_links(view, dirs, pose, from.data(), to.data(), from.size(), out.data());
    for (int k = 0; k < beams; ++k) {
      double want = s.ranges[std::size_t(k)];
      ASSERT_EQ(out[std::size_t(k)], cut_every_link(s, dirs, pose, from, to, k))
          << "trial " << trial << " beam " << k;
      // and the crossing solved independently (s + r d = from + t (to - from))
      const double phi = view.angle(std::size_t(k)) + pose.theta;
      const V2 dk(std::cos(phi), std::sin(phi));
      for (std::size_t l = 0; l < from.size(); ++l) {
        Eigen::Matrix2d A;
        A.col(0) = dk;
        A.col(1) = from[l] - to[l];
        if (std::abs(A.determinant()) < 1e-9) continue;
        const V2 rt = A.inverse() * (from[l] - pose.p_W);
        if (rt.x() >= 0 && rt.y() >= 0 && rt.y() <= 1) want = std::min(want, rt.x());
      }
      ASSERT_NEAR(out[std::size_t(k)], want, 1e-9) << "trial " << trial << " beam " << k;
    }
  }
}

// Links between returns of the scan, with the beams of their ends given (as the leader's
// virtual links are): the run strictly between one end's beam and the other's, the shorter way
// round, gives bit for bit what testing every other beam gives, and what the bearings give (and
// testing every beam) to within round-off on the ends' own beams, where the link meets the beam at
// its return: those beams keep their range, to 1e-12 m. Neighbouring returns,
// returns across no-return beams, pairs more than half a turn apart in scan order (the shorter way
// crosses the seam or, on a partial scan, the blind sector), full circles and partial scans, and
// ends with no beam (-1) mixed in.
TEST(FreeFlux, LinksBetweenReturnsCutTheSameGivenTheirBeams) {
  std::mt19937 rng(22);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  for (int trial = 0; trial < 3000; ++trial) {
    const Scan s = links_sweep_scan(trial, rng, -0.6);
    const int beams = int(s.ranges.size());
    const ScanView<double> view = s.view();
    BeamDirections<double> dirs(static_cast<std::size_t>(beams));
    const Pose2<double> pose{V2(u(rng), u(rng)), kPi * u(rng)};
    PointBuffer<double> pts(static_cast<std::size_t>(beams));
    ASSERT_EQ(scan_to_points(view, pose, dirs, pts), Status::ok);
    ASSERT_GT(pts.size(), 10u);
    std::vector<V2> from, to;
    std::vector<int> from_beam, to_beam;
    std::uniform_int_distribution<std::size_t> pick(0, pts.size() - 1);
    for (int l = 0; l < 40; ++l) {
      const std::size_t i = pick(rng);
      // a neighbour, a return a few further on, or any return (possibly more than half a turn away)
      const std::size_t k = l % 3 == 0 ? (i + 1) % pts.size() : l % 3 == 1 ? (i + 5) % pts.size() : pick(rng);
      if (k == i) continue;
      // a link through the sensor crosses every beam at the sensor itself: none is made within
      // W_safe / 2 of it (link_points), none is drawn within 5 cm here
      const V2 e = pts[k] - pts[i];
      const double t = std::clamp(V2(pose.p_W - pts[i]).dot(e) / e.squaredNorm(), 0.0, 1.0);
      if ((pts[i] + t * e - pose.p_W).norm() < 0.05) continue;
      from.push_back(pts[i]);
      to.push_back(pts[k]);
      from_beam.push_back(l % 17 == 0 ? -1 : pts.beam(i));
      to_beam.push_back(pts.beam(k));
    }
    std::vector<double> by_bearing(static_cast<std::size_t>(beams)), by_beam(by_bearing);
    cut_at_links(view, dirs, pose, from.data(), to.data(), from.size(), by_bearing.data());
    cut_at_links(view, dirs, pose, from.data(), to.data(), from.size(), by_beam.data(), from_beam.data(),
                 to_beam.data());
    for (int k = 0; k < beams; ++k) {
      const double others = cut_every_link(s, dirs, pose, from, to, k, &from_beam, &to_beam);
      ASSERT_EQ(by_beam[std::size_t(k)], others) << "trial " << trial << " beam " << k;
      const double every = cut_every_link(s, dirs, pose, from, to, k);
      ASSERT_EQ(every, by_bearing[std::size_t(k)]) << "trial " << trial << " beam " << k;
      ASSERT_NEAR(by_beam[std::size_t(k)], every, 1e-12) << "trial " << trial << " beam " << k;
    }
  }
}

// The bearing approximation that finds the beams near a link: within its stated error over a
// million seeded points of every octant and scale, exact on the axes, 0 at the origin.
TEST(FreeFlux, FastAtan2IsWithinItsStatedError) {
  std::mt19937 rng(22);
  std::uniform_real_distribution<double> u(-1.0, 1.0), e(-12.0, 12.0);
  double worst = 0;
  for (int i = 0; i < 1000000; ++i) {
    const double scale = std::pow(10.0, e(rng)), y = scale * u(rng), x = scale * u(rng);
    worst = std::max(worst, std::abs(detail::fast_atan2(y, x) - std::atan2(y, x)));
  }
  EXPECT_LE(worst, detail::kFastAtan2Error<double>);
  EXPECT_GT(worst, 0.0);  // an approximation: the bound is what the callers rely on
  for (const auto& [y, x] : std::vector<std::pair<double, double>>{{0, 1}, {1, 0}, {0, -1}, {-1, 0}})
    EXPECT_NEAR(detail::fast_atan2(y, x), std::atan2(y, x), 1e-12) << y << ", " << x;
  EXPECT_EQ(detail::fast_atan2(0.0, 0.0), 0.0);
}

// A dead end whose far wall has a slot narrower than W_safe, open beyond it: the raw returns see
// the most free space through the slot, P_aug (the slot closed by Eq. (14)) sees it back down the
// corridor, and the leader's escape heading takes the way out (“The free flux is that of P_aug”).
TEST(FreeFlux, AGapClosedByVirtualLinkingIsNotFreeFlux) {
  World w;
  w.segments = {{{-4.0, 1.0}, {2.0, 1.0}},
                {{-4.0, -1.0}, {2.0, -1.0}},  // the corridor's sides
                {{2.0, 0.3}, {2.0, 1.0}},
                {{2.0, -1.0}, {2.0, -0.3}}};  // its end, a 0.6 m slot
  const Pose2<double> at{V2(1.2, 0.0), 0.0};
  const Scan s = make_scan(w, at, 360);
  LeaderParams<double> lp;
  const FluxHeading<double> raw = max_flux_heading(s.view(), lp.escape, at.theta);
  ASSERT_LT(std::abs(raw.theta_esc_W), 0.3)
      << "the raw scan must favour the slot for this test to discriminate";
  LeaderController<double> leader(lp);
  LeaderInput<double> in;
  in.scan = s.view();
  in.pose = at;
  in.v_cmd_B = V2(0.5, 0.0);
  const LeaderOutput<double> o = leader.step(in);
  ASSERT_TRUE(is_ok(o.status));
  EXPECT_LT(std::abs(wrap_angle(o.theta_esc - kPi)), 0.3) << o.theta_esc;
}

TEST(FreeFlux, EscapeVelocityEquation36) {
  EscapeParams<double> p;
  const V2 v = escape_velocity(p, V2(0, 1));
  EXPECT_NEAR(v.y(), p.eta_boost * p.v_base, 1e-15);
  EXPECT_EQ(v.x(), 0.0);
}

// way_ahead_open against the world it scans: a wall across the heading, pierced by a gap, in front
// of a robot at a random pose. Open exactly when the wall is beyond the strip's length or the gap
// holds the strip's width (samples within 5 cm of either edge are skipped: the beams are 0.5 deg
// apart). Nothing behind the robot closes the way.
TEST(WayAhead, OpenExactlyWhenTheStripAheadHoldsNoReturn) {
  std::mt19937_64 rng(20261217);
  std::uniform_real_distribution<double> U(0.0, 1.0);
  const double L = 1.0, hw = 0.25;
  int open = 0, closed = 0;
  for (int k = 0; k < 3000; ++k) {
    const Pose2<double> p = pose(-2 + 4 * U(rng), -2 + 4 * U(rng), kPi * (2 * U(rng) - 1));
    const double phi = kPi * (2 * U(rng) - 1);  // heading, world frame
    const double d = 0.3 + 2.0 * U(rng), g = 0.1 + 1.2 * U(rng), c = -0.6 + 1.2 * U(rng);
    const V2 u(std::cos(phi), std::sin(phi)), n(-u.y(), u.x());
    const V2 m = p.p_W + d * u;  // the wall's foot on the heading line
    World w;
    w.segments.push_back({m + (c + g / 2) * n, m + 6.0 * n});
    w.segments.push_back({m + (c - g / 2) * n, m - 6.0 * n});
    w.circles.push_back({p.p_W - 0.6 * u, 0.2});  // behind: never in the way
    const double lo = c - g / 2, hi = c + g / 2;  // the gap's lateral extent
    const bool near_edge = std::abs(d - L) < 0.05 || std::abs(lo + hw) < 0.05 || std::abs(hi - hw) < 0.05;
    if (near_edge) continue;
    const bool expect_open = d > L || (lo < -hw && hi > hw);
    const auto scan = make_scan(w, p, 720);
    BeamDirections<double> dirs(720);
    ASSERT_TRUE(dirs.update(scan.view()));
    EXPECT_EQ(way_ahead_open(scan.view(), dirs, wrap_angle(phi - p.theta), L, hw), expect_open)
        << "k " << k << " d " << d << " gap [" << lo << ", " << hi << "]";
    (expect_open ? open : closed) += 1;
  }
  EXPECT_GT(open, 500);
  EXPECT_GT(closed, 500);
  // length 0 turns the gate off
  const auto empty = make_scan(World{}, pose(0, 0));
  BeamDirections<double> dirs(360);
  ASSERT_TRUE(dirs.update(empty.view()));
  EXPECT_TRUE(way_ahead_open(empty.view(), dirs, 0.0, L, hw));
  EXPECT_FALSE(way_ahead_open(empty.view(), dirs, 0.0, 0.0, hw));
}

}  // namespace
}  // namespace imavm::test
