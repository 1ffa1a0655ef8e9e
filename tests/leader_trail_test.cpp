// The leader's trail and the slots laid along it (docs/equations.md, “The followers' slots lie along the
// leader's trail”).
#include "imavm/formation/leader_trail.hpp"

#include <random>

#include "imavm/control/follower_controller.hpp"
#include "imavm/formation/formation.hpp"
#include "test_util.hpp"

namespace imavm::test {
namespace {

constexpr double kSpacing = 0.2, kErase = 0.3, kTail = 6.0;

/// The leader's straight run from p0 along heading th, `steps` formation steps of `step` metres.
LeaderTrail<double> straight_trail(const V2& p0, double th, int steps, double step) {
  LeaderTrail<double> t;
  const V2 u(std::cos(th), std::sin(th));
  for (int k = 0; k <= steps; ++k) t.update(V2(p0 + k * step * u), th, 1.0, false, kSpacing, kErase, kTail);
  return t;
}

// A point of the trail at arc length s lies exactly s along the polyline: on a leader's random walk,
// the chord to it is never longer than s, and two points ds apart along the trail are never
// further apart than ds (the trail is parametrized by arc length, continuous, with no jumps).
TEST(LeaderTrail, IsParametrizedByArcLength) {
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> turn(-0.6, 0.6), step(0.0, 0.06), arc(0.0, 12.0);
  int checked = 0;
  for (int trial = 0; trial < 200; ++trial) {
    LeaderTrail<double> t;
    V2 p = V2::Zero();
    double th = 0.0;
    for (int k = 0; k < 300; ++k) {
      th += turn(rng) * 0.2;
      p += step(rng) * V2(std::cos(th), std::sin(th));
      t.update(p, 0.0, 1.0, false, kSpacing, kErase, kTail);
    }
    for (int j = 0; j < 20; ++j) {
      const double s = arc(rng), ds = 0.05;
      const V2 a = t.sample(s, 0.5).p_W, b = t.sample(s + ds, 0.5).p_W;
      ASSERT_LE((a - p).norm(), s + 1e-9) << "trial " << trial;
      ASSERT_LE((b - a).norm(), ds + 1e-9) << "trial " << trial;
      ASSERT_NEAR(t.sample(s, 0.5).t_W.norm(), 1.0, 1e-9);
      ++checked;
    }
  }
  EXPECT_EQ(checked, 4000);
}

// On a straight trail the slot is Eq. (16) exactly: a follower in free space, its leader having
// driven straight along its heading, gets p_d = p_L + R(theta_L) l_i0 for any offset and heading.
TEST(LeaderTrail, OnAStraightRunTheSlotIsEquation16) {
  std::mt19937 rng(12);
  std::uniform_real_distribution<double> ox(-4.0, -0.2), oy(-2.0, 2.0), ang(-3.1, 3.1), dist(0.0, 6.0);
  const Scan empty = make_scan(World{}, pose(0, 0));
  for (int trial = 0; trial < 500; ++trial) {
    FollowerParams<double> fp;
    fp.offset = V2(ox(rng), oy(rng));
    FollowerController<double> f(fp);
    const double th = ang(rng), run = dist(rng);
    const V2 u(std::cos(th), std::sin(th));
    const int steps = 40;
    f.reset(pose(0, 0));
    FollowerOutput<double> o;
    for (int k = 0; k <= steps; ++k) {
      FollowerInput<double> in;
      in.scan = empty.view();
      in.leader.pose = pose(0, 0, th);
      in.leader.pose.p_W = V2(10, -3) + (run * k / steps) * u;
      in.leader.v_W = 0.5 * u;
      in.pose = pose(50, 50);  // far away: only the reference matters here
      o = f.step_formation(in);
    }
    const V2 pL = V2(10, -3) + run * u;
    ASSERT_TRUE(is_ok(o.status));
    ASSERT_LE((o.p_d_W - desired_position(pL, th, 1.0, fp.offset)).norm(), 1e-9) << "trial " << trial;
  }
}

// Loop erasure: a leader that drives out along a line and comes back along it leaves a trail that
// runs straight back from where it is, as if it had never gone further; without the erasure the
// point just behind it would lie ahead, on the way it came back by.
TEST(LeaderTrail, ComingBackErasesTheWayOut) {
  std::mt19937 rng(13);
  std::uniform_real_distribution<double> ang(-3.1, 3.1), out(2.0, 8.0), frac(0.1, 0.9);
  for (int trial = 0; trial < 500; ++trial) {
    const double th = ang(rng), L = out(rng), back = frac(rng) * L;
    const V2 u(std::cos(th), std::sin(th));
    LeaderTrail<double> t = straight_trail(V2::Zero(), th, int(L / 0.025), 0.025);
    const V2 far = (int(L / 0.025) * 0.025) * u;
    for (int k = 1; k * 0.025 <= back; ++k)
      t.update(V2(far - k * 0.025 * u), th, 1.0, false, kSpacing, kErase, kTail);
    const V2 p = far - int(back / 0.025) * 0.025 * u;
    for (double s : {0.3, 0.5 * (L - back), L - back - 0.3}) {
      if (s < 0.3) continue;
      const V2 q = t.sample(s, 0.1).p_W;
      ASSERT_LE((q - (p - s * u)).norm(), kSpacing + 1e-9) << "trial " << trial << " s = " << s;
    }
  }
}

// The column: every follower gets its own place, k column_spacing behind the leader for the k-th,
// and one whose slot is further behind never stands ahead of one whose slot is nearer.
TEST(LeaderTrail, ColumnPlacesAreDistinctAndKeepTheOrder) {
  std::mt19937 rng(14);
  std::uniform_real_distribution<double> ox(-6.0, 0.0), oy(-3.0, 3.0);
  std::uniform_int_distribution<int> count(1, 50);
  for (int trial = 0; trial < 300; ++trial) {
    std::vector<V2> off(std::size_t(count(rng)));
    for (auto& o : off) o = V2(std::round(ox(rng)), oy(rng));  // rounded x: rows of several
    const auto arc = column_arcs(off, 0.9);
    std::vector<double> sorted = arc;
    std::sort(sorted.begin(), sorted.end());
    for (std::size_t k = 0; k < sorted.size(); ++k) ASSERT_NEAR(sorted[k], 0.9 * double(k + 1), 1e-12);
    for (std::size_t i = 0; i < off.size(); ++i)
      for (std::size_t j = 0; j < off.size(); ++j)
        if (off[i].x() < off[j].x()) {
          ASSERT_GT(arc[i], arc[j]);
        }
  }
}

/// Obstacle points along the segment [a, b], one every 2 cm.
void add_points(std::vector<V2>& pts, const V2& a, const V2& b) {
  const int n = int((b - a).norm() / 0.02) + 1;
  for (int k = 0; k <= n; ++k) pts.push_back(a + (double(k) / n) * (b - a));
}

// The passage ahead: a gap of width g in a wall across the way is measured as g (to the points'
// spacing), at any heading; a wall with no gap is an obstacle, not a passage (left out); open
// space is 2 range_max.
TEST(LeaderTrail, PassageAheadIsTheGapAcrossTheWay) {
  std::mt19937 rng(15);
  std::uniform_real_distribution<double> ang(-3.1, 3.1), gap(0.9, 2.0), at(0.6, 1.8), shift(-0.3, 0.3);
  for (int trial = 0; trial < 300; ++trial) {
    const double th = ang(rng), g = gap(rng), x = at(rng), c = shift(rng);
    const V2 u(std::cos(th), std::sin(th)), left(-u.y(), u.x()), p(1.0, 2.0);
    std::vector<V2> wall, solid;
    add_points(wall, p + x * u + (c + g / 2) * left, p + x * u + (c + 4.0) * left);
    add_points(wall, p + x * u + (c - g / 2) * left, p + x * u + (c - 4.0) * left);
    add_points(solid, p + x * u - 4.0 * left, p + x * u + 4.0 * left);
    ASSERT_NEAR(passage_width_ahead(wall.data(), wall.size(), p, u, 2.0, 5.0, 0.8), g, 0.03) << trial;
    ASSERT_EQ(passage_width_ahead(solid.data(), solid.size(), p, u, 2.0, 5.0, 0.8), 10.0) << trial;
    ASSERT_EQ(passage_width_ahead(wall.data(), std::size_t(0), p, u, 2.0, 5.0, 0.8), 10.0) << trial;
  }
}

}  // namespace
}  // namespace imavm::test
