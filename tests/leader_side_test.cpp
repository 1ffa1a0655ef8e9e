// The leader_side stage (leader_side.hpp): a follower turns to the side the leader took.
#include "imavm/formation/leader_side.hpp"

#include <random>

#include "follower_fixture.hpp"

namespace imavm::test {
namespace {

TEST(LeaderSide, TheLeadersSideWhenKnownElseTheFollowersOwn) {
  for (int own : {-1, 1}) {
    EXPECT_EQ(follower_chirality(own, 1), 1);
    EXPECT_EQ(follower_chirality(own, -1), -1);
    EXPECT_EQ(follower_chirality(own, 0), own);  // not published yet
    EXPECT_EQ(follower_chirality(own, 7), own);  // not a side
  }
}

// Over 150 seeded scenes (a post of radius 0.15-0.4 m between a follower and its slot, the
// leader ahead and moving): with the stage the follower modulates with the leader's side, and the
// two sides send it round the post differently; without it, the side the leader took changes
// nothing in the follower's step.
TEST(LeaderSide, AFollowerModulatesWithTheLeadersSideOnlyWithTheStage) {
  std::mt19937 rng(53);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  const FollowerParams<double> with = slot_follower();
  FollowerParams<double> without = with;
  without.strategy.stages = without.strategy.stages.without(Stage::leader_side);
  auto step = [&](const FollowerParams<double>& fp, const World& w, const Pose2<double>& leader, int k) {
    return follower_step_near(fp, w, leader, V2(0.3, 0.0), k);
  };
  int in_range = 0, apart = 0;
  for (int trial = 0; trial < 150; ++trial) {
    // the slot of Eq. (16) at 1.6-2.4 m ahead, the post on the way there
    const double slot_x = 1.6 + 0.8 * u(rng), slot_y = 0.6 * (2 * u(rng) - 1);
    const Pose2<double> leader = pose(slot_x + 1.0, slot_y - 0.8);
    World w;
    const double along = 0.45 + 0.3 * u(rng), r = 0.15 + 0.25 * u(rng);
    w.circles.push_back({{along * slot_x, along * slot_y + 0.1 * (2 * u(rng) - 1)}, r});
    const auto up = step(with, w, leader, 1), down = step(with, w, leader, -1),
               own = step(with, w, leader, 0);
    ASSERT_TRUE(is_ok(up.status) && is_ok(down.status) && is_ok(own.status)) << "trial " << trial;
    ASSERT_EQ(up.k_chi, 1) << "trial " << trial;
    ASSERT_EQ(down.k_chi, -1) << "trial " << trial;
    ASSERT_TRUE(own.k_chi == 1 || own.k_chi == -1) << "trial " << trial;
    ASSERT_EQ((own.k_chi == 1 ? up : down).v_safe_W, own.v_safe_W) << "trial " << trial;
    if (up.field.has_obstacle()) {
      ++in_range;
      if ((up.v_safe_W - down.v_safe_W).norm() > 1e-3) ++apart;
    }
    const auto a = step(without, w, leader, 1), b = step(without, w, leader, -1),
               c = step(without, w, leader, 0);
    ASSERT_EQ(a.k_chi, c.k_chi) << "trial " << trial;
    ASSERT_EQ(b.k_chi, c.k_chi) << "trial " << trial;
    ASSERT_EQ(a.v_safe_W, c.v_safe_W) << "trial " << trial;
    ASSERT_EQ(b.v_safe_W, c.v_safe_W) << "trial " << trial;
  }
  EXPECT_GT(in_range, 135);
  EXPECT_GT(apart, in_range / 2);  // the side decides the way round
}

}  // namespace
}  // namespace imavm::test
