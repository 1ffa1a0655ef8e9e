// The trail_sight stage (trail_sight.hpp): a follower whose Eq. (16) slot is out of sight steers for
// the leader's trail.
#include "imavm/formation/trail_sight.hpp"

#include <random>

#include "imavm/control/follower_controller.hpp"
#include "test_util.hpp"

namespace imavm::test {
namespace {

// Over 3000 seeded scenes (a leader's random walk recorded as its trail, a follower near it, a
// handful of obstacle points): a slot in sight leaves the reference untouched; a hidden one is
// replaced by a point of the trail that is in sight from the follower, never farther back along
// the trail than the follower's own place on it and never past the slot's arc length (but for the
// first look), with the feedforward along the way there at the leader's trail speed, never
// backwards; and where no trail point is in sight the reference is untouched too.
TEST(TrailSight, AHiddenSlotIsReplacedByATrailPointInSightAheadOfTheFollower) {
  const FormationParams<double> f;
  std::mt19937_64 rng(17);
  std::uniform_real_distribution<double> u(-1.0, 1.0), pos(0.0, 1.0);
  int replaced = 0, in_sight = 0, nothing_seen = 0;
  for (int trial = 0; trial < 3000; ++trial) {
    LeaderTrail<double> trail;
    V2 p(0, 0);
    double th = 3.2 * u(rng);
    for (int k = 0; k < 120; ++k) {
      th += 0.25 * u(rng);
      p += 0.06 * V2(std::cos(th), std::sin(th));
      trail.update(p, th, 1.0, false, f.trail_spacing, f.trail_erase, 12.0);
    }
    LeaderState<double> L;
    L.pose = pose(p.x(), p.y(), th);
    L.v_W = 0.4 * u(rng) * V2(std::cos(th), std::sin(th));
    std::vector<V2> pts;
    const int n_pts = 1 + int(8 * pos(rng));
    for (int i = 0; i < n_pts; ++i)
      pts.push_back(trail.sample(6 * pos(rng), f.trail_chord).p_W + 1.5 * V2(u(rng), u(rng)));
    auto clear = [&](const V2& a, const V2& b) {
      return segment_clear(a, b, pts.data(), pts.size(), f.trail_clearance);
    };
    const double s_form = 0.5 + 1.5 * pos(rng);
    const V2 p_i = trail.sample(s_form + 2 * pos(rng), f.trail_chord).p_W + 0.8 * V2(u(rng), u(rng));
    SlotReference<double> o0;
    o0.p_d_W = o0.p_ref_W = trail.sample(s_form, f.trail_chord).p_W + 0.5 * V2(u(rng), u(rng));
    o0.v_ff_W = L.v_W;
    SlotReference<double> o = o0;
    steer_along_trail_in_sight(f, trail, L, p_i, s_form, clear, o);
    if (clear(p_i, o0.p_d_W) || !o.on_trail) {
      ASSERT_EQ(o.p_ref_W, o0.p_ref_W) << trial;
      ASSERT_EQ(o.v_ff_W, o0.v_ff_W) << trial;
      ASSERT_FALSE(o.on_trail) << trial;
      (clear(p_i, o0.p_d_W) ? in_sight : nothing_seen)++;
      continue;
    }
    ++replaced;
    ASSERT_EQ(o.p_d_W, o0.p_d_W) << trial;  // the slot is still Eq. (16)'s
    ASSERT_TRUE(clear(p_i, o.p_ref_W)) << trial;
    // one of the looks: s_self - k trail_spacing, k = 0 or at or beyond the slot's arc length
    const double s_self = trail.nearest_arc(p_i, s_form + 50);
    bool a_look = false;
    for (int k = 0; k < 40 && !a_look; ++k) {
      const double a = s_self - k * f.trail_spacing;
      if (a < s_form && k > 0) break;
      a_look = (trail.sample(std::max(a, 0.0), f.trail_chord).p_W - o.p_ref_W).norm() < 1e-12;
    }
    ASSERT_TRUE(a_look) << trial;
    const double s_dot = std::max(trail_speed(L, trail.sample(0.0, f.trail_chord).t_W), 0.0);
    ASSERT_NEAR(o.v_ff_W.norm(), s_dot, 1e-12) << trial;
    if ((o.p_ref_W - p_i).norm() > 1e-6 && s_dot > 0) {
      ASSERT_NEAR(o.v_ff_W.dot(o.p_ref_W - p_i), s_dot * (o.p_ref_W - p_i).norm(), 1e-9) << trial;
    }
  }
  RecordProperty("replaced", replaced);
  RecordProperty("in_sight", in_sight);
  RecordProperty("nothing_seen", nothing_seen);
  EXPECT_GT(replaced, 300);
  EXPECT_GT(in_sight, 300);
  EXPECT_GT(nothing_seen, 10);
}

// The trail_sight stage: a formation that keeps Eq. (16)'s slots (no trail stage here, as a
// formation of more than trail_max_followers has it) steers a follower whose slot is out of sight for the
// leader's trail. The leader drove along y = 0 through a 1.2 m gap in a wall at x = 0 and stands
// at (2, 0); the follower's slot (0.8, -1.8) lies beyond the wall, the follower at (-1, -1.8)
// before it. With the rule it steers for the gap's mouth on the leader's trail, this side of the
// wall and in sight of it, at full gain; without the stage it pulls at its slot across
// the wall. Through the gap, the slot in sight, its reference is Eq. (16)'s exactly.
TEST(TrailSight, AHiddenEquation16SlotSteersForTheTrailInSight) {
  World w;
  w.segments.push_back({{0.0, 0.6}, {0.0, 6.0}});
  w.segments.push_back({{0.0, -0.6}, {0.0, -6.0}});
  auto run = [&](bool sight, const Pose2<double>& me) {
    FollowerParams<double> fp;
    fp.strategy.stages = fp.strategy.stages.without(Stage::trail);
    if (!sight) fp.strategy.stages = fp.strategy.stages.without(Stage::trail_sight);
    fp.offset = V2(-1.2, -1.8);
    FollowerController<double> f(fp);
    f.reset(me);
    const Scan sc = make_scan(w, me);
    FollowerOutput<double> o;
    for (double x = -8.0; x <= 2.0 + 1e-9; x += 0.1) {
      FollowerInput<double> in;
      in.scan = sc.view();
      in.pose = me;
      in.leader.pose = pose(x, 0.0);
      in.leader.v_W = V2(0.5, 0.0);
      o = f.step_formation(in);
    }
    EXPECT_TRUE(is_ok(o.status));
    return o;
  };
  const V2 slot = desired_position(V2(2.0, 0.0), 0.0, 1.0, V2(-1.2, -1.8));
  const FollowerOutput<double> with = run(true, pose(-1.0, -1.8)), without = run(false, pose(-1.0, -1.8));
  EXPECT_LE((without.p_ref_W - slot).norm(), 1e-12);
  EXPECT_FALSE(without.on_trail);
  EXPECT_LE((with.p_d_W - slot).norm(), 1e-12);  // the slot is still Eq. (16)'s
  EXPECT_TRUE(with.on_trail);
  EXPECT_LT(std::abs(with.p_ref_W.y()), 0.05);  // on the leader's way ...
  EXPECT_LT(with.p_ref_W.x(), 0.0);             // ... this side of the wall ...
  EXPECT_GT(with.p_ref_W.x(), -1.0);            // ... at the gap's mouth, not back along the trail
  EXPECT_EQ(with.k_p_star, FollowerParams<double>{}.formation.k_p);
  EXPECT_GT(with.v_safe_W.y(), 0.0);  // towards the gap
  const FollowerOutput<double> through = run(true, pose(1.0, -1.0));
  EXPECT_FALSE(through.on_trail);
  EXPECT_LE((through.p_ref_W - slot).norm(), 1e-12);
}

}  // namespace
}  // namespace imavm::test
