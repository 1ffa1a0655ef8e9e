// “The robots are not obstacles of each other's scans” (team_filter.hpp): the returns on the teammates'
// footprints are dropped, and only them.
#include "imavm/perception/team_filter.hpp"

#include <array>
#include <random>

#include "test_util.hpp"

using namespace imavm;
using namespace imavm::test;

namespace {

// Signed distance of x from the convex polygon's edges (> 0 inside by that much, < 0 outside),
// the corners taken counter-clockwise: an independent test from the filter's body-frame one.
double inside_by(const std::array<V2, 4>& c, const V2& x) {
  double m = std::numeric_limits<double>::infinity();
  for (std::size_t k = 0; k < 4; ++k) {
    const V2 e = c[(k + 1) % 4] - c[k];
    m = std::min(m, cross2(e, V2(x - c[k])) / e.norm());
  }
  return m;
}

}  // namespace

// 10^4 random scenes (world segments and circles, one to four teammates of the URDF's footprint
// cast as rectangles, a random pose and margin): a return is dropped if and only if its hit lies
// inside a teammate's footprint grown by the margin (beams within 1e-9 m of that boundary are not
// judged); every other return, and every beam without one, is left as it was.
TEST(TeamFilter, DropsExactlyTheReturnsOnATeammate) {
  std::mt19937 rng(51);
  std::uniform_real_distribution<double> u(-1.0, 1.0), m01(0.0, 1.0);
  TeamFilter<double> filter(360);
  long dropped = 0, kept_near = 0;
  for (int trial = 0; trial < 10000; ++trial) {
    World w = random_walls_and_post(rng);
    std::vector<Pose2<double>> team(1 + std::size_t(m01(rng) * 3.999));
    for (auto& q : team) {
      q = pose(2.5 * u(rng), 2.5 * u(rng), kPi * u(rng));
      const auto c = footprint_corners(q, kHalfLength, kHalfWidth);
      for (std::size_t k = 0; k < 4; ++k) w.segments.push_back({c[k], c[(k + 1) % 4]});
    }
    const Pose2<double> self = pose(0.3 * u(rng), 0.3 * u(rng), kPi * u(rng));
    const double margin = 0.15 * m01(rng);
    const Scan s = make_scan(w, self, 360, 5.0);
    const ScanView<double> out =
        filter.apply(s.view(), self, team.data(), team.size(), {kHalfLength, kHalfWidth, margin});
    ASSERT_EQ(out.count, s.ranges.size());
    for (std::size_t i = 0; i < out.count; ++i) {
      const double r = s.ranges[i];
      if (!std::isfinite(r)) {
        ASSERT_EQ(out.ranges[i], r) << trial;
        continue;
      }
      const double a = self.theta + s.angle_min + double(i) * s.angle_increment;
      const V2 hit = self.p_W + r * V2(std::cos(a), std::sin(a));
      double best = -std::numeric_limits<double>::infinity();
      for (const auto& q : team)
        best =
            std::max(best, inside_by(footprint_corners(q, kHalfLength + margin, kHalfWidth + margin), hit));
      if (std::abs(best) < 1e-9) continue;
      if (best > 0) {
        ASSERT_EQ(out.ranges[i], std::numeric_limits<double>::infinity())
            << "trial " << trial << " beam " << i;
        ++dropped;
      } else {
        ASSERT_EQ(out.ranges[i], r) << "trial " << trial << " beam " << i;
        if (best > -0.05) ++kept_near;
      }
    }
  }
  EXPECT_GT(dropped, 100000);  // the sweep does exercise both outcomes, close to the boundary too
  EXPECT_GT(kept_near, 1000);
}

TEST(TeamFilter, WithoutTeammatesTheScanIsUnchanged) {
  const Scan s = make_scan(World::u_trap(1.5, 0.8, 2.0), pose(0.2, 0.1), 360);
  TeamFilter<double> filter(360), small(10);
  const Pose2<double> other = pose(0.9, 0.1);
  EXPECT_EQ(filter.apply(s.view(), pose(0.2, 0.1), nullptr, 0, {}).ranges, s.ranges.data());
  // more beams than the capacity: unfiltered (the perception then reports the capacity)
  EXPECT_EQ(small.apply(s.view(), pose(0.2, 0.1), &other, 1, {}).ranges, s.ranges.data());
  // a negative or NaN range is left for the perception to reject, even on a teammate
  Scan bad = make_scan(World{}, pose(0, 0), 360);
  for (auto& r : bad.ranges) r = -1.0;
  const auto v = filter.apply(bad.view(), pose(0, 0), &other, 1, {});
  for (std::size_t i = 0; i < v.count; ++i) ASSERT_EQ(v.ranges[i], -1.0);
}

// The policy of “The robots are not obstacles of each other's scans” in the follower: an IM-AVM follower
// whose only return is a teammate 0.7 m ahead sees no obstacle (its P_aug is empty) and is kept off the
// teammate by the safety filter's robot barrier instead; a baseline follower (as published) sees the teammate
// as an obstacle.
TEST(TeamFilter, AnImavmFollowerKeepsOffATeammateByItsStateNotItsReturns) {
  const Pose2<double> self = pose(0, 0), mate = pose(0.7, 0.0);
  World w;
  const auto c = footprint_corners(mate, kHalfLength, kHalfWidth);
  for (std::size_t k = 0; k < 4; ++k) w.segments.push_back({c[k], c[(k + 1) % 4]});
  const Scan s = make_scan(w, self, 360, 5.0);
  for (const StrategySpec& strategy : {strategies::imavm, strategies::modulation}) {
    FollowerParams<double> fp;
    fp.strategy = strategy;
    fp.offset = V2(-1.0, 0.0);
    FollowerController<double> f(fp);
    f.reset(self);
    FollowerInput<double> in;
    in.scan = s.view();
    in.pose = self;
    in.leader.pose = pose(3.0, 0.0);  // the slot (2, 0) lies beyond the teammate
    in.robots = &mate;
    in.robot_count = 1;
    const auto o = f.step_formation(in);
    ASSERT_TRUE(is_ok(o.status)) << to_string(o.status);
    if (strategy.has(Stage::team_filter)) {
      EXPECT_FALSE(o.field.has_obstacle());
      // footprint gap 0.2 m: the barrier allows gamma / 2 (0.2 - d_safe) towards the teammate
      EXPECT_LE(o.v_safe_W.x(), 0.5 * fp.safety.gamma * (0.2 - fp.safety.d_safe) + 1e-9);
      EXPECT_GT(o.v_raw_W.x(), 1.0);  // what it was asked: straight at the slot
    } else {
      EXPECT_TRUE(o.field.has_obstacle());
    }
  }
}
