// The give_way stage (give_way.hpp): a follower in the way of the leader's nominal motion moves on
// ahead of it.
#include "imavm/formation/give_way.hpp"

#include <random>

#include "imavm/control/follower_controller.hpp"
#include "test_util.hpp"

namespace imavm::test {
namespace {

// Over 10^5 seeded followers around a moving leader: the rule's weight is 1 in the zone (within
// give_way_range ahead of the leader's nominal motion and give_way_width of its line, at a nominal
// speed of 0.05 m/s or more), 0 beyond the ramp, within [0, 1] between; the feedforward moves
// that share of the way to the leader's nominal velocity; the part of the correction that points
// back at the leader is dropped by that share and the rest of the correction is kept; and the
// reference is continuous in the follower's position (a 1 mm move changes it by at most the
// ramp's slope times the move).
TEST(GiveWay, TheRuleTakesFullEffectInTheZoneAndFadesOverTheRamp) {
  const FormationParams<double> f;
  std::mt19937_64 rng(42);
  std::uniform_real_distribution<double> u(-1.0, 1.0), pos(0.0, 1.0);
  int full = 0, none = 0, ramped = 0;
  for (int trial = 0; trial < 100000; ++trial) {
    LeaderState<double> L;
    L.pose = pose(2 * u(rng), 2 * u(rng), 3.2 * u(rng));
    const double heading = 3.2 * u(rng), vn = 0.6 * pos(rng);
    L.v_nominal_W = vn * V2(std::cos(heading), std::sin(heading));
    const V2 uu = L.v_nominal_W / std::max(vn, 1e-9);
    const double a = (f.give_way_range + 2 * f.give_way_ramp) * (1.4 * pos(rng) - 0.3);
    const double b = (f.give_way_width + 2 * f.give_way_ramp) * u(rng);
    const V2 p_i = L.pose.p_W + a * uu + b * V2(-uu.y(), uu.x());
    SlotReference<double> o0;
    o0.v_ff_W = 0.5 * V2(u(rng), u(rng));
    o0.e_p_W = 1.5 * V2(u(rng), u(rng));
    SlotReference<double> o = o0;
    give_way(f, L, p_i, o);
    const double w = o.give_way;
    ASSERT_GE(w, 0.0) << trial;
    ASSERT_LE(w, 1.0) << trial;
    ASSERT_EQ(o.giving_way, w > 0) << trial;
    const bool in_zone = a >= 0 && a <= f.give_way_range && std::abs(b) <= f.give_way_width && vn >= 0.05;
    const bool beyond = a < -f.give_way_ramp || a > f.give_way_range + f.give_way_ramp ||
                        std::abs(b) > f.give_way_width + f.give_way_ramp || vn <= 0.025;
    if (in_zone) {
      ASSERT_NEAR(w, 1.0, 1e-9) << trial;
      ++full;
    }
    if (beyond) {
      ASSERT_EQ(w, 0.0) << trial;
      ++none;
    }
    if (!in_zone && !beyond) ++ramped;
    ASSERT_LE((o.v_ff_W - (o0.v_ff_W + w * (L.v_nominal_W - o0.v_ff_W))).norm(), 1e-12) << trial;
    const double back = std::min(o0.e_p_W.dot(uu), 0.0);
    ASSERT_NEAR(o.e_p_W.dot(uu), o0.e_p_W.dot(uu) - w * back, 1e-12) << trial;  // the part towards the leader
    ASSERT_NEAR(cross2(uu, o.e_p_W), cross2(uu, o0.e_p_W), 1e-12) << trial;     // the rest kept
    // continuity: a 1 mm move
    const V2 d = 1e-3 * V2(u(rng), u(rng)).normalized();
    SlotReference<double> o2 = o0;
    give_way(f, L, V2(p_i + d), o2);
    const double slope = 1.0 / f.give_way_ramp;  // of each ramp factor per metre
    ASSERT_LE(std::abs(o2.give_way - w), 2 * slope * 1e-3 + 1e-12) << trial;
  }
  EXPECT_GT(full, 5000);
  EXPECT_GT(none, 5000);
  EXPECT_GT(ramped, 5000);
}

// Give way: a follower right behind a leader that means to back up towards it (its nominal
// velocity, before its safety filter, points at the follower while the filter holds it) moves
// back too; with the leader going on it follows. Without the rule the two would wait on each other.
TEST(GiveWay, AFollowerGivesWayToALeaderBackingUp) {
  const Scan empty = make_scan(World{}, pose(0, 0));
  for (double nominal : {-0.4, 0.4}) {
    FollowerParams<double> fp;
    fp.offset = V2(-1.0, 0.0);
    FollowerController<double> f(fp);
    f.reset(pose(-1.0, 0.0));
    FollowerOutput<double> o;
    for (int k = 0; k < 3; ++k) {
      FollowerInput<double> in;
      in.scan = empty.view();
      in.pose = pose(-1.0, 0.0);
      in.leader.pose = pose(0.0, 0.0);
      in.leader.v_W = V2::Zero();  // held by its safety filter
      in.leader.v_nominal_W = V2(nominal, 0.0);
      o = f.step_formation(in);
    }
    ASSERT_TRUE(is_ok(o.status));
    if (nominal < 0) {
      EXPECT_TRUE(o.giving_way);
      EXPECT_LT(o.v_safe_W.x(), -0.2);
    } else {
      EXPECT_FALSE(o.giving_way);
      EXPECT_GE(o.v_safe_W.x(), 0.0);
    }
  }
}

}  // namespace
}  // namespace imavm::test
