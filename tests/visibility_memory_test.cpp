// Unknown is not free (visibility_memory.hpp, the unseen_space stage): what was seen is remembered
// as the robot moves and forgotten after `memory`; what was not seen bounds the free space; and the
// safety filter, given the unseen points, never sends the robot into what it has not seen.
#include "imavm/perception/visibility_memory.hpp"

#include <random>

#include "imavm/safety/safety_filter.hpp"
#include "test_util.hpp"

using namespace imavm;
using namespace imavm::test;

namespace {

/// A merged-style scan of world w from `q`: 360 beams round the centre, covered where `seen(a)`
/// holds for the body-frame bearing a (a blind beam reads +inf).
struct BlindScan {
  std::vector<double> ranges;
  std::vector<unsigned char> covered;
  ScanView<double> view() const {
    ScanView<double> v;
    v.ranges = ranges.data();
    v.count = ranges.size();
    v.angle_min = -kPi;
    v.angle_increment = 2 * kPi / double(ranges.size());
    v.range_max = 5.0;
    v.covered = covered.data();
    return v;
  }
};

template <typename Seen>
BlindScan blind_scan(const World& w, const Pose2<double>& q, Seen&& seen) {
  BlindScan s;
  s.ranges.resize(360);
  s.covered.resize(360);
  for (std::size_t b = 0; b < 360; ++b) {
    const double a = -kPi + double(b) * 2 * kPi / 360;
    s.covered[b] = seen(a) ? 1 : 0;
    s.ranges[b] = s.covered[b] ? w.cast(q.p_W, V2(std::cos(q.theta + a), std::sin(q.theta + a)), 5.0)
                               : std::numeric_limits<double>::infinity();
  }
  return s;
}

/// A blind sector of half width `half` about body bearing `centre`.
auto sector(double centre, double half) {
  return [=](double a) { return std::abs(wrap_angle(a - centre)) > half; };
}

VisibilityParams<double> params() { return VisibilityParams<double>{}; }

}  // namespace

// A scan with every beam covered is the perception's as it is: unchanged, no unseen point, the free
// space unbounded.
TEST(VisibilityMemory, AFullyCoveredScanIsUnchanged) {
  std::mt19937 rng(5);
  VisibilityMemory<double> mem(params(), 360, 1000, true);
  for (int trial = 0; trial < 200; ++trial) {
    const World w = random_walls_and_post(rng);
    const BlindScan s = blind_scan(w, pose(0, 0), [](double) { return true; });
    const ScanView<double> out = mem.update(s.view(), pose(0, 0), kDt, kHalfLength, kHalfWidth, 0.1);
    EXPECT_TRUE(mem.unknown_points().empty());
    for (std::size_t b = 0; b < out.count; ++b) {
      ASSERT_EQ(out.ranges[b], s.ranges[b]);
      ASSERT_EQ(mem.known()[b], std::numeric_limits<double>::infinity());
    }
  }
}

// A robot that has seen nothing behind it: every blind beam away from the sector's edges (where a
// covered beam's cells may be its too) ends in unseen space at the footprint's edge, its points none
// closer than the margin, and its known free space ends at the footprint's edge.
TEST(VisibilityMemory, NeverSeenIsUnknownAtTheFootprint) {
  VisibilityMemory<double> mem(params(), 360, 1000, true);
  const World empty;
  const BlindScan s = blind_scan(empty, pose(0, 0), sector(kPi, 0.25 * kPi));  // the rear quarter
  mem.update(s.view(), pose(0, 0), kDt, kHalfLength, kHalfWidth, 0.1);
  std::size_t inner = 0;
  for (std::size_t b = 0; b < 360; ++b) {
    bool edge = false;
    for (int k = -3; k <= 3; ++k) edge = edge || s.covered[(b + 360 + std::size_t(k + 3) - 3) % 360];
    if (s.covered[b] || edge) continue;
    ++inner;
    EXPECT_LE(mem.known()[b],
              footprint_exit(kHalfLength, kHalfWidth, beam_direction(s.view(), b)) + 0.1 * std::sqrt(2.0))
        << b;
  }
  EXPECT_GT(inner, 80u);
  EXPECT_GE(mem.unknown_points().size(), inner);
  for (std::size_t i = 0; i < mem.unknown_points().size(); ++i) {
    const V2 p = mem.unknown_points()[i];
    const double dx = std::max(std::abs(p.x()) - kHalfLength, 0.0),
                 dy = std::max(std::abs(p.y()) - kHalfWidth, 0.0);
    EXPECT_GE(std::hypot(dx, dy), 0.1 - 1e-9) << i;  // never inside the margin
    EXPECT_LT(p.x(), 0.0);
  }
}

// Odometry-compensated memory: driving 1.5 m forward with the rear quarter blind, the space the
// robot passed through was seen ahead of it, so nothing behind it within the horizon is unknown;
// once `memory` seconds pass without a look, it is unknown again.
TEST(VisibilityMemory, WhatWasSeenAheadIsKnownBehindUntilForgotten) {
  VisibilityParams<double> p = params();
  p.memory = 5.0;
  VisibilityMemory<double> mem(p, 360, 1000, true);
  const World empty;
  const auto rear = sector(kPi, 0.25 * kPi);
  for (int k = 0; k <= 30; ++k) {  // 1.5 m at 1 m/s
    const Pose2<double> q = pose(0.05 * k, 0.0, 0.0);
    mem.update(blind_scan(empty, q, rear).view(), q, kDt, kHalfLength, kHalfWidth, 0.1);
  }
  EXPECT_TRUE(mem.unknown_points().empty()) << mem.unknown_points().size() << " unseen points behind";
  // standing still for longer than `memory`: the cells behind were last seen 5 s ago and more
  const Pose2<double> q = pose(1.5, 0.0, 0.0);
  for (int k = 0; k < int(5.5 / kDt); ++k)
    mem.update(blind_scan(empty, q, rear).view(), q, kDt, kHalfLength, kHalfWidth, 0.1);
  EXPECT_FALSE(mem.unknown_points().empty());
}

// A wall seen ahead is remembered when the robot turns its back on it: the blind beams facing the
// wall read its distance (within a cell), so the field, the indices and the escape see it.
TEST(VisibilityMemory, AWallSeenIsRememberedInTheBlindSector) {
  VisibilityMemory<double> mem(params(), 360, 1000, true);
  World w;
  w.segments.push_back({V2(1.5, -3.0), V2(1.5, 3.0)});
  const auto rear = sector(kPi, 0.25 * kPi);
  for (int k = 0; k <= 60; ++k) {  // turn on the spot from facing the wall to facing away, pi in 3 s
    const Pose2<double> q = pose(0, 0, kPi * k / 60.0);
    const BlindScan scan = blind_scan(w, q, rear);  // outlives `out`, which points into it
    const ScanView<double> out = mem.update(scan.view(), q, kDt, kHalfLength, kHalfWidth, 0.1);
    if (k < 60) continue;
    std::size_t checked = 0;
    for (std::size_t b = 0; b < out.count; ++b) {
      if (out.covered[b]) continue;
      const double a = kPi + out.angle(b);  // world bearing
      const double truth = 1.5 / std::cos(a);
      if (std::abs(wrap_angle(a)) > 0.2 * kPi) continue;
      EXPECT_NEAR(out.ranges[b], truth, 0.1 / std::cos(a) + 0.05) << b;
      ++checked;
    }
    EXPECT_GT(checked, 50u);
  }
}

// The stage's guarantee with the safety filter, over 5000 random scenes: a robot that has seen only
// one scan, with a random blind sector (30 to 180 deg wide), a random obstacle world in the seen
// part (the robot clear of it by more than d_safe) and a random desired velocity. The filter is
// feasible. Stopping from the filtered velocity v, at a deceleration
// a = gamma |v|_max / 2 + 0.2 m/s^2 and after one more period, never brings the footprint closer
// than min(now, d_safe) to an unseen point within the horizon (points sampled every 2 cm along each
// blind beam more than 3 beams from a covered one, from its first unseen cell out to the horizon),
// to within 5 mm: the blind beams, 1 deg
// apart, sample the grown footprint's rounded corners every 7 mm of arc, and the filter holds
// exactly only at its points (the margin d_safe covers what lies between them, safety_filter.hpp).
TEST(VisibilityMemory, TheFilteredVelocityNeverEntersUnseenSpaceWithinTheStoppingDistance) {
  std::mt19937 rng(97);
  std::uniform_real_distribution<double> u(-1.0, 1.0), m01(0.0, 1.0);
  SafetyFilterParams<double> sp;
  sp.half_length = kHalfLength;
  sp.half_width = kHalfWidth;
  SafetyFilter<double> filter(sp, kDt);
  const double v_max = 1.2, a_stop = 0.5 * sp.gamma * v_max + 0.2;
  long samples = 0, moving = 0;
  for (int trial = 0; trial < 5000; ++trial) {
    VisibilityMemory<double> mem(params(), 360, 1000, true);
    World w = random_walls_and_post(rng);
    const Pose2<double> q = pose(0, 0, kPi * u(rng));
    const auto blind = sector(kPi * u(rng), (kPi / 12) + (kPi / 2 - kPi / 12) * m01(rng));
    const BlindScan s = blind_scan(w, q, blind);
    const ScanView<double> seen = mem.update(s.view(), q, kDt, kHalfLength, kHalfWidth, sp.d_safe);
    // the robot starts clear of what it sees (the scan and the
    // returns the memory fills in, a cell nearer at most) by more than the margin (standing still is then
    // feasible: the unseen points are no closer than the margin either)
    bool clear = true;
    const double ct = std::cos(q.theta), st = std::sin(q.theta);
    for (std::size_t b = 0; b < 360; ++b) {
      if (!(seen.ranges[b] < 5.0)) continue;
      const double a = q.theta + seen.angle(b);
      const V2 p = q.p_W + seen.ranges[b] * V2(std::cos(a), std::sin(a));
      clear = clear && footprint_distance(footprint_offset(p, q.p_W, ct, st, kHalfLength, kHalfWidth), ct, st,
                                          kHalfLength, kHalfWidth)
                               .d > sp.d_safe + 0.02;
    }
    if (!clear) continue;
    std::vector<V2> pts;
    for (std::size_t b = 0; b < seen.count; ++b)
      if (seen.ranges[b] < 5.0) {
        const double a = q.theta + seen.angle(b);
        pts.push_back(q.p_W + seen.ranges[b] * V2(std::cos(a), std::sin(a)));
      }
    for (std::size_t i = 0; i < mem.unknown_points().size(); ++i) pts.push_back(mem.unknown_points()[i]);
    const V2 v_des = v_max * m01(rng) * V2(std::cos(kPi * u(rng)), std::sin(kPi * u(rng)));
    const SafetyOutput<double> out = filter.filter(v_des, q, pts.data(), pts.size(), nullptr, 0);
    ASSERT_TRUE(out.feasible) << trial;
    const V2 v = saturate_norm(out.v_W, v_max);
    const double speed = v.norm();
    if (speed < 1e-9) continue;
    ++moving;
    const double s_stop = speed * speed / (2 * a_stop) + speed * kDt;
    Pose2<double> q_end = q;
    q_end.p_W += s_stop * v / speed;
    const double c = std::cos(q.theta), sn = std::sin(q.theta);
    for (std::size_t b = 0; b < seen.count; ++b) {
      const double k = mem.known()[b];
      bool edge = false;  // the cells of a beam next to a covered one may have been seen
      for (int j = -3; j <= 3; ++j) edge = edge || s.covered[(b + 360 + std::size_t(j + 3) - 3) % 360];
      if (!std::isfinite(k) || edge) continue;
      const V2 dir = beam_direction(seen, b);
      const V2 u_W(c * dir.x() - sn * dir.y(), sn * dir.x() + c * dir.y());
      for (double d = k; d <= footprint_exit(kHalfLength, kHalfWidth, dir) + params().horizon; d += 0.02) {
        const V2 p = q.p_W + d * u_W;
        const double now = footprint_distance(footprint_offset(p, q.p_W, c, sn, kHalfLength, kHalfWidth), c,
                                              sn, kHalfLength, kHalfWidth)
                               .d;
        const double after =
            footprint_distance(footprint_offset(p, q_end.p_W, c, sn, kHalfLength, kHalfWidth), c, sn,
                               kHalfLength, kHalfWidth)
                .d;
        ASSERT_GE(after, std::min(now, sp.d_safe) - 5e-3)
            << "trial " << trial << " beam " << b << " d " << d << " v " << v.transpose() << " feasible "
            << out.feasible;
        ++samples;
      }
    }
  }
  EXPECT_GT(moving, 2000);
  EXPECT_GT(samples, 100000);
}

// Turn first, then back up: over random coverage masks (one to three blind sectors of random width)
// and random blind targets, turn_to_see() turns the robot so that the target direction lands on a
// beam with look_margin covered beams on either side, by the least turn that does so; a covered
// target asks for no turn.
TEST(VisibilityMemory, TurnToSeeBringsTheTargetIntoViewByTheLeastTurn) {
  std::mt19937 rng(71);
  constexpr std::size_t n = 360;
  const double inc = 2 * kPi / double(n);
  int turns = 0;
  for (int trial = 0; trial < 5000; ++trial) {
    std::vector<unsigned char> cov(n, 1);
    const int sectors = 1 + int(rng() % 3);
    for (int k = 0; k < sectors; ++k) {
      const long c = long(rng() % n), half = 5 + long(rng() % 60);
      for (long j = -half; j <= half; ++j) cov[std::size_t(((c + j) % long(n) + long(n)) % long(n))] = 0;
    }
    const long m = long(rng() % 25);
    const double yaw = std::uniform_real_distribution<double>(-kPi, kPi)(rng);
    std::size_t t = rng() % n;  // one trial in ten any beam, else a blind one
    if (trial % 10 != 0)
      while (cov[t]) t = (t + 1) % n;
    const double look = turn_to_see(cov.data(), n, t, m, yaw, inc);
    auto inside = [&](long k) {
      for (long j = -m; j <= m; ++j)
        if (!cov[std::size_t(((k + j) % long(n) + long(n)) % long(n))]) return false;
      return true;
    };
    if (cov[t]) {
      EXPECT_TRUE(std::isnan(look)) << trial;
      continue;
    }
    long best = -1;  // the least |offset| at which the target would be inside a covered run
    for (long off = 0; off <= long(n) / 2 && best < 0; ++off)
      if (inside(long(t) + off) || inside(long(t) - off)) best = off;
    if (best < 0) {
      EXPECT_TRUE(std::isnan(look)) << trial;
      continue;
    }
    ASSERT_TRUE(std::isfinite(look)) << trial;
    ++turns;
    const double turn = wrap_angle(look - yaw);
    EXPECT_NEAR(std::abs(turn), double(best) * inc, 1e-9) << trial;
    // after the turn the target's body bearing is that of a beam inside a covered run
    const long k = long(t) - std::lround(turn / inc);
    EXPECT_TRUE(inside(k)) << trial;
  }
  EXPECT_GT(turns, 4000);
}

// Turning in place is clear only when nothing lies within the margin of the circle the footprint's
// corners sweep: over random point sets, a "clear" answer means no point is within the margin of the
// footprint at any of 720 yaws, and a "not clear" one that some point is within the circle grown by
// the margin (so the answer is the circle's, exactly).
TEST(VisibilityMemory, TurnClearMeansNoPointMeetsTheSweptFootprint) {
  std::mt19937 rng(72);
  std::uniform_real_distribution<double> u(-0.6, 0.6);
  const double radius = std::hypot(kHalfLength, kHalfWidth), margin = 0.05;
  int clear = 0, blocked = 0;
  for (int trial = 0; trial < 3000; ++trial) {
    PointBuffer<double> pts(8);
    {
      PointBuffer<double>::Appender out(pts);
      const int k = 1 + int(rng() % 8);
      for (int i = 0; i < k; ++i) {
        const V2 p(u(rng), u(rng));
        out.push(p, p.norm());
      }
    }
    const V2 x(0.0, 0.0);
    const bool ok = turn_clear(pts, static_cast<const Pose2<double>*>(nullptr), 0, x, radius, margin);
    double nearest = 1e9;
    for (std::size_t i = 0; i < pts.size(); ++i) nearest = std::min(nearest, pts[i].norm());
    if (ok) {
      ++clear;
      for (int a = 0; a < 720; ++a) {
        const double th = a * kPi / 360, c = std::cos(th), s = std::sin(th);
        for (std::size_t i = 0; i < pts.size(); ++i) {
          const V2 b(c * pts[i].x() + s * pts[i].y(), -s * pts[i].x() + c * pts[i].y());
          const double dx = std::max(std::abs(b.x()) - kHalfLength, 0.0),
                       dy = std::max(std::abs(b.y()) - kHalfWidth, 0.0);
          ASSERT_GE(std::hypot(dx, dy), margin - 1e-9) << trial;
        }
      }
    } else {
      ++blocked;
      EXPECT_LT(nearest, radius + margin) << trial;
    }
  }
  EXPECT_GT(clear, 300);
  EXPECT_GT(blocked, 300);
  // another robot as near as two footprint radii blocks the turn; one further away does not
  PointBuffer<double> none(1);
  Pose2<double> other;
  other.p_W = V2(2 * radius + margin - 1e-3, 0.0);
  EXPECT_FALSE(turn_clear(none, &other, 1, V2(0.0, 0.0), radius, margin));
  other.p_W = V2(2 * radius + margin + 1e-3, 0.0);
  EXPECT_TRUE(turn_clear(none, &other, 1, V2(0.0, 0.0), radius, margin));
}
