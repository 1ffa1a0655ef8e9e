// The boundary_follow stage (boundary_follow.hpp): the side it picks, the retreat first, the
// boundary followed at follow_distance, and when it hands back.
#include "imavm/deadlock/boundary_follow.hpp"

#include <random>

#include "test_util.hpp"

namespace imavm::test {
namespace {

using BF = BoundaryFollower<double>;

// Scans from the centre of a ring of radius 0.5 m (every beam returns well short of clear_range)
// and of an empty world (no return).
Scan blocked_scan() { return make_scan(World::ring(V2::Zero(), 0.5), pose(0, 0)); }
Scan open_scan() { return make_scan(World{}, pose(0, 0)); }

FieldSample<double> field_with(double D_min, const V2& n) {
  FieldSample<double> f;
  f.D_min = D_min;
  f.n_nearest_W = n;
  f.contributors = std::isfinite(D_min) ? 1 : 0;
  return f;
}

// On entry the side with more than 1.3 times the other's free flux at +-90 degrees of the
// operator's direction is taken, else the side opposite the chirality's k_chi; the chirality is
// held there (k_chi = -side) for t_follow_max. 5000 seeded entries, any pose and command.
TEST(BoundaryFollow, OnEntryTakesTheSideWithClearlyMoreFreeFlux) {
  std::mt19937 rng(41);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  const EscapeParams<double> e;
  const Scan blocked = blocked_scan();
  for (int trial = 0; trial < 5000; ++trial) {
    BF f(e, 0.05, 0.6, kDt);
    const double left = 3 * u(rng), right = trial % 4 == 0 ? left * (0.8 + 0.4 * u(rng)) : 3 * u(rng);
    const double cmd_heading = 2 * kPi * u(rng) - kPi;
    const V2 cmd = 0.5 * V2(std::cos(cmd_heading), std::sin(cmd_heading));
    const int k_chi = u(rng) < 0.5 ? 1 : -1;
    double asked_left = 0, asked_right = 0;
    auto flux = [&](double a) {
      const double rel = wrap_angle(a - cmd_heading);
      if (std::abs(rel - kPi / 2) < 1e-9) {
        asked_left = a;
        return left;
      }
      if (std::abs(rel + kPi / 2) < 1e-9) {
        asked_right = a;
        return right;
      }
      ADD_FAILURE() << "flux asked at " << a << " for a command at " << cmd_heading;
      return 0.0;
    };
    const Pose2<double> pose{V2(4 * u(rng) - 2, 4 * u(rng) - 2), 2 * kPi * u(rng) - kPi};
    const auto s =
        f.update(true, pose, cmd, field_with(0.4, V2(1, 0)), blocked.view(), flux, k_chi, Mode::escape);
    const int want = left > 1.3 * right ? 1 : right > 1.3 * left ? -1 : -k_chi;
    ASSERT_EQ(s.side, want) << "trial " << trial << " left " << left << " right " << right;
    EXPECT_NE(asked_left, 0.0);
    EXPECT_NE(asked_right, 0.0);
    EXPECT_TRUE(s.hold_side);
    EXPECT_EQ(s.hold, e.t_follow_max);
    EXPECT_FALSE(s.end);
    EXPECT_FALSE(s.steer);  // the retreat of Eqs. (33)-(36) comes first
    EXPECT_EQ(f.side(), want);
  }
}

// After the retreat (exit_distance covered), the escape runs at v_base along the boundary on the
// chosen side and towards follow_distance: its component along the boundary normal n has the
// sign of follow_distance - D_min, its tangential one is the side's, over 5000 seeded states.
// Before the retreat is done it leaves the escape velocity alone.
TEST(BoundaryFollow, AfterTheRetreatFollowsTheBoundaryAtFollowDistance) {
  std::mt19937 rng(42);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  EscapeParams<double> e;
  const double exit_distance = 0.6;
  const Scan blocked = blocked_scan();  // the way is never clear: the escape goes on
  for (int trial = 0; trial < 5000; ++trial) {
    BF f(e, 0.05, exit_distance, kDt);
    const double left = u(rng) < 0.5 ? 3.0 : 1.0;
    const Pose2<double> start{V2(4 * u(rng) - 2, 4 * u(rng) - 2), 2 * kPi * u(rng) - kPi};
    const V2 cmd(0.5, 0.0);
    const double phi = 2 * kPi * u(rng);
    const V2 n(std::cos(phi), std::sin(phi));
    const double D = 0.05 + 1.5 * u(rng);
    const auto entry = f.update(
        true, start, cmd, field_with(D, n), blocked.view(),
        [&](double a) { return wrap_angle(a) > 0 ? left : 4 - left; },  // left, right
        1, Mode::escape);
    const int side = entry.side;
    // still within exit_distance of the entry point: the paper's retreat
    Pose2<double> at = start;
    at.p_W += 0.5 * exit_distance * V2(-std::sin(start.theta), std::cos(start.theta));
    const auto retreating = f.update(
        false, at, cmd, field_with(D, n), blocked.view(), [](double) { return 0.0; }, -side, Mode::escape);
    ASSERT_FALSE(retreating.steer) << "trial " << trial;
    ASSERT_FALSE(retreating.end);
    EXPECT_FALSE(f.retreated());
    // beyond it: following
    at.p_W = start.p_W + 1.01 * exit_distance * V2(-std::sin(start.theta), std::cos(start.theta));
    const auto s = f.update(
        false, at, cmd, field_with(D, n), blocked.view(), [](double) { return 0.0; }, -side, Mode::escape);
    ASSERT_TRUE(f.retreated());
    ASSERT_FALSE(s.end) << "trial " << trial;
    ASSERT_TRUE(s.steer) << "trial " << trial;
    EXPECT_NEAR(s.v_esc_W.norm(), e.v_base, 1e-12);
    const double along_n = s.v_esc_W.dot(n), tangent = s.v_esc_W.dot(V2(n.y(), -n.x()));
    if (std::abs(D - e.follow_distance) > 1e-6) {
      EXPECT_EQ(along_n > 0, D < e.follow_distance) << "trial " << trial << " D_min " << D;
    }
    EXPECT_GT(tangent * side, 0.0) << "trial " << trial;
    EXPECT_EQ(f.side(), side);
  }
}

// It hands back: past the obstacle with the operator's way clear (the progress index restarts),
// at t_follow_max whatever the scan (not past), at once when the operator lets go; each time the
// chirality keeps the side for side_hold. While it follows with the supervisor back in ASSIST, it
// resumes ESCAPE.
TEST(BoundaryFollow, HandsBackWhenTheWayIsClearAtTheTimeLimitOrWithoutIntent) {
  EscapeParams<double> e;
  e.t_follow_max = 2.0;
  const double exit_distance = 0.6;
  const Scan clear = open_scan(), blocked = blocked_scan();
  const V2 cmd(0.5, 0.0), n(-1, 0);
  auto flux = [](double) { return 1.0; };
  const Pose2<double> start{V2(0, 0), 0.0};
  const Pose2<double> back{V2(-1.0, 0), 0.0};                      // retreated, not past
  const Pose2<double> past{V2(e.pass_distance + 0.1, -0.7), 0.0};  // beyond the entry point along the command
  {  // the way clear but not yet past: goes on; past with the way clear: ends, passed
    BF f(e, 0.05, exit_distance, kDt);
    f.update(true, start, cmd, field_with(0.4, n), blocked.view(), flux, 1, Mode::escape);
    const auto not_past = f.update(false, back, cmd, field_with(0.4, n), clear.view(), flux, 1, Mode::escape);
    EXPECT_FALSE(not_past.end);
    EXPECT_TRUE(not_past.steer);
    const auto resumed =
        f.update(false, back, cmd, field_with(0.4, n), blocked.view(), flux, 1, Mode::assist);
    EXPECT_TRUE(resumed.resume);
    const auto done = f.update(false, past, cmd, field_with(0.4, n), clear.view(), flux, 1, Mode::escape);
    EXPECT_TRUE(done.end);
    EXPECT_TRUE(done.passed);
    EXPECT_TRUE(done.hold_side);
    EXPECT_EQ(done.hold, e.side_hold);
    EXPECT_FALSE(f.following());
    EXPECT_EQ(f.side(), 0);
    // past but the way blocked would not have ended it
    BF g(e, 0.05, exit_distance, kDt);
    g.update(true, start, cmd, field_with(0.4, n), blocked.view(), flux, 1, Mode::escape);
    g.update(false, back, cmd, field_with(0.4, n), blocked.view(), flux, 1, Mode::escape);
    EXPECT_FALSE(g.update(false, past, cmd, field_with(0.4, n), blocked.view(), flux, 1, Mode::escape).end);
  }
  {  // never clear: ends at t_follow_max, not passed
    BF f(e, 0.05, exit_distance, kDt);
    f.update(true, start, cmd, field_with(0.4, n), blocked.view(), flux, 1, Mode::escape);
    int steps = 1;
    BoundaryFollowStep<double> s;
    for (; steps < 1000; ++steps) {
      s = f.update(false, back, cmd, field_with(0.4, n), blocked.view(), flux, 1, Mode::escape);
      if (s.end) break;
    }
    EXPECT_TRUE(s.end);
    EXPECT_FALSE(s.passed);
    EXPECT_NEAR((steps + 1) * kDt, e.t_follow_max, 1.5 * kDt);
  }
  {  // the operator lets go: ends at once
    BF f(e, 0.05, exit_distance, kDt);
    f.update(true, start, cmd, field_with(0.4, n), blocked.view(), flux, 1, Mode::escape);
    const auto s =
        f.update(false, back, V2::Zero(), field_with(0.4, n), blocked.view(), flux, 1, Mode::escape);
    EXPECT_TRUE(s.end);
    EXPECT_FALSE(s.passed);
  }
  {  // not following: nothing asked
    BF f(e, 0.05, exit_distance, kDt);
    const auto s = f.update(false, back, cmd, field_with(0.4, n), blocked.view(), flux, 1, Mode::assist);
    EXPECT_FALSE(s.end || s.resume || s.steer || s.hold_side);
  }
}

}  // namespace
}  // namespace imavm::test
