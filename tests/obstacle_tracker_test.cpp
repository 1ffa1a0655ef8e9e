// Obstacle motion from the scans alone (obstacle_tracker.hpp): a walker is tracked at its velocity,
// what stands still is not taken for a walker, structure is not tracked, a track ends when its
// obstacle is gone, and bad input is refused without harm.
#include "imavm/perception/obstacle_tracker.hpp"

#include <random>

#include "test_util.hpp"

using namespace imavm;
using namespace imavm::test;

namespace {

/// A 360-beam scan of w from q with Gaussian range noise.
Scan noisy_scan(const World& w, const Pose2<double>& q, std::mt19937_64& rng, double noise) {
  Scan s = make_scan(w, q, 360);
  std::normal_distribution<double> n(0.0, noise);
  for (double& r : s.ranges)
    if (std::isfinite(r) && r < 5.0) r += n(rng);
  return s;
}

/// The confirmed track nearest p, or nullptr.
const ObstacleTrack<double>* nearest(const ObstacleTracker<double>& t, const V2& p, double within) {
  const ObstacleTrack<double>* best = nullptr;
  for (std::size_t k = 0; k < t.size(); ++k) {
    const auto& tr = t.tracks()[k];
    if (tr.confirmed && (tr.p - p).norm() < within && (!best || (tr.p - p).norm() < (best->p - p).norm()))
      best = &tr;
  }
  return best;
}

}  // namespace

// The clustering's join test compares squares where they decide it (common.hpp's norm_at_most): it is
// sqrt(x2) <= g bit for bit, over 10^6 seeded pairs of every scale, half of them within a few ulps of
// x2 = g^2, g = 0 and NaN included.
TEST(ObstacleTracker, TheJoinTestIsTheComparisonOfTheRootBitForBit) {
  std::mt19937_64 rng(71);
  std::uniform_real_distribution<double> u(0.0, 1.0), e(-12.0, 3.0);
  int near = 0;
  for (int trial = 0; trial < 1000000; ++trial) {
    const double g = trial % 1000 == 0 ? 0.0 : u(rng) * std::pow(10.0, e(rng));
    double x2 = u(rng) * 4.0 * g * g;
    if (trial % 2 == 1) {  // within a few ulps of g^2
      x2 = g * g;
      for (int k = int(u(rng) * 17) - 8; k != 0; k += k > 0 ? -1 : 1)
        x2 = std::nextafter(x2, k > 0 ? 2.0 * x2 + 1.0 : -1.0);
      near += std::abs(std::sqrt(x2) - g) <= 4 * std::numeric_limits<double>::epsilon() * g;
    }
    if (trial % 100000 == 7) x2 = std::numeric_limits<double>::quiet_NaN();
    ASSERT_EQ(norm_at_most(x2, g), std::sqrt(x2) <= g) << "x2 " << x2 << " g " << g;
  }
  EXPECT_GT(near, 400000);  // not vacuous: most of the near half lands on either side of the root
}

// 1000 seeded encounters: a robot (at rest or moving at up to 0.5 m/s) watches a walker (a disc of
// radius 0.2-0.35 m) 2-4 m away cross at 0.3-1.2 m/s in any direction, beside a wall and up to three
// posts, 20 scans a second with 1 cm of range noise. Where the walker stays in the clear (never
// within 0.5 m of a post, the wall or the robot, where its returns would merge with theirs or it
// would hide behind a post, and within 4.4 m of the robot, inside the tracked range) and does not
// recede from the robot (faster than 0.1 m/s: it then steps into no space a beam saw free, and
// cannot close in, so the free-space test need not flag it), after 1.5 s it has a
// confirmed track within 0.4 m of its centre, flagged moving, its velocity within 0.15 m/s of the truth, in
// at least 95 % of the encounters; and a post the walker never came near (within the gate) is flagged moving
// in no more than 1 % of the encounters.
TEST(ObstacleTracker, AWalkerIsTrackedAtItsVelocityAndPostsStandStill) {
  std::mt19937_64 rng(201);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  int tracked = 0, clear = 0, posts_moving = 0, posts = 0, not_moving = 0, lost = 0;
  int receding_clear = 0, receding_flagged = 0;
  double worst = 0;
  const int trials = 1000;
  for (int trial = 0; trial < trials; ++trial) {
    const V2 robot_v = 0.5 * u(rng) * V2(std::cos(2 * kPi * u(rng)), std::sin(2 * kPi * u(rng)));
    const double bearing = 2 * kPi * u(rng), dist = 2.0 + 2.0 * u(rng), r = 0.2 + 0.15 * u(rng);
    const V2 c0 = dist * V2(std::cos(bearing), std::sin(bearing));
    const double heading = 2 * kPi * u(rng), speed = 0.3 + 0.9 * u(rng);
    const V2 v(speed * std::cos(heading), speed * std::sin(heading));
    // a wall 3.5-5 m away on the far side, and 0-3 posts
    const double wa = bearing + kPi + (u(rng) - 0.5);
    const V2 wc = (3.5 + 1.5 * u(rng)) * V2(std::cos(wa), std::sin(wa)), wt(-std::sin(wa), std::cos(wa));
    std::vector<V2> post;
    const int n_posts = int(rng() % 4);
    for (int k = 0; k < n_posts; ++k) {
      const double pa = 2 * kPi * u(rng), pd = 1.5 + 2.0 * u(rng);
      post.push_back(pd * V2(std::cos(pa), std::sin(pa)));
    }
    ObstacleTracker<double> tracker;
    bool post_moved = false, in_clear = true;
    std::vector<bool> near_post(post.size(), false);  // the walker came within the gate of it
    Pose2<double> q;
    for (int k = 0; k <= 30; ++k) {
      const double t = k * kDt;
      q.p_W = t * robot_v;
      World w;
      w.segments.push_back({wc - 3.0 * wt, wc + 3.0 * wt});
      for (const V2& p : post) w.circles.push_back({p, 0.1});
      const V2 c = c0 + t * v;
      w.circles.push_back({c, r});
      for (const V2& p : post) in_clear = in_clear && (c - p).norm() > r + 0.1 + 0.5;
      in_clear = in_clear && (c - q.p_W).norm() > r + 0.5 && (c - q.p_W).norm() < 4.4 - r &&
                 std::abs((c - wc).dot(V2(std::cos(wa), std::sin(wa)))) > r + 0.5;
      ASSERT_EQ(tracker.update(noisy_scan(w, q, rng, 0.01).view(), q, kDt), Status::ok);
      for (std::size_t j = 0; j < post.size(); ++j) {
        near_post[j] = near_post[j] || (c - post[j]).norm() < r + 0.1 + tracker.params().gate + 0.2;
        const auto* tr = k >= 10 ? nearest(tracker, post[j], 0.2) : nullptr;
        post_moved = post_moved || (!near_post[j] && tr && tr->moving);
      }
    }
    const V2 c = c0 + 30 * kDt * v;
    const auto* tr = nearest(tracker, c, 0.4);
    // receding: moving away from the robot faster than 0.1 m/s; it steps into no space a beam saw
    // free, and it cannot close in
    const V2 away = (c - q.p_W).normalized();
    const bool receding = (v - robot_v).dot(away) > 0.1;
    if (in_clear && receding) {
      ++receding_clear;
      receding_flagged += tr && tr->moving;
      continue;
    }
    clear += in_clear;
    if (in_clear && tr && tr->moving) {
      const double err = (tr->v - v).norm();
      worst = std::max(worst, err);
      tracked += err <= 0.15;
    }
    if (in_clear) (tr ? (tr->moving ? 0 : ++not_moving) : ++lost);
    posts += n_posts > 0;
    posts_moving += post_moved;
  }
  EXPECT_GE(clear, trials / 4);  // in the clear and not receding: about a third of the draws
  EXPECT_GE(tracked, int(0.95 * clear)) << "of " << clear << " in the clear; worst velocity error " << worst
                                        << "; no track " << lost << ", not moving " << not_moving;
  EXPECT_LE(posts_moving, trials / 100) << "of " << posts << " encounters with posts";
  RecordProperty("receding_in_the_clear", receding_clear);
  RecordProperty("receding_flagged_moving", receding_flagged);
}

// Structure is not tracked: a robot driving along a corridor (two walls, a closed end) at 0.5 m/s
// for 4 s never has a track, since every cluster is longer than max_extent.
TEST(ObstacleTracker, WallsAreNotTracked) {
  World w;
  w.segments.push_back({V2(-5, 1.2), V2(6, 1.2)});
  w.segments.push_back({V2(-5, -1.2), V2(6, -1.2)});
  w.segments.push_back({V2(6, -1.2), V2(6, 1.2)});
  std::mt19937_64 rng(202);
  ObstacleTracker<double> tracker;
  Pose2<double> q;
  for (int k = 0; k < 80; ++k) {
    q.p_W = V2(0.5 * k * kDt, 0.0);
    ASSERT_EQ(tracker.update(noisy_scan(w, q, rng, 0.01).view(), q, kDt), Status::ok);
    EXPECT_EQ(tracker.size(), 0u) << "scan " << k;
  }
}

// A walker that leaves the scanner's range is dropped after max_missed scans without a hit, and
// one that comes back starts a new track (a new id).
TEST(ObstacleTracker, ATrackEndsWhenItsObstacleIsGone) {
  ObstacleTrackerParams<double> p;
  ObstacleTracker<double> tracker(p);
  std::mt19937_64 rng(203);
  Pose2<double> q;
  auto scan_with = [&](bool present) {
    World w;
    if (present) w.circles.push_back({V2(2.0, 0.5), 0.25});
    return noisy_scan(w, q, rng, 0.0);
  };
  for (int k = 0; k < 10; ++k) tracker.update(scan_with(true).view(), q, kDt);
  ASSERT_EQ(tracker.size(), 1u);
  const int id = tracker.tracks()[0].id;
  EXPECT_TRUE(tracker.tracks()[0].confirmed);
  EXPECT_FALSE(tracker.tracks()[0].moving);
  for (int k = 0; k < p.max_missed; ++k) {
    tracker.update(scan_with(false).view(), q, kDt);
    ASSERT_EQ(tracker.size(), 1u) << "dropped after " << k + 1 << " misses";
  }
  tracker.update(scan_with(false).view(), q, kDt);
  EXPECT_EQ(tracker.size(), 0u);
  tracker.update(scan_with(true).view(), q, kDt);
  ASSERT_EQ(tracker.size(), 1u);
  EXPECT_GT(tracker.tracks()[0].id, id);
}

// Bad input: a NaN pose or dt changes nothing; a NaN range or a scan wider than the capacity is
// refused with its status and counts as a miss for every track; bad parameters are refused at
// construction.
TEST(ObstacleTracker, BadInputIsRefusedWithoutHarm) {
  ObstacleTracker<double> tracker({}, 360);
  World w;
  w.circles.push_back({V2(2.0, 0.0), 0.25});
  Pose2<double> q;
  Scan s = make_scan(w, q, 360);
  for (int k = 0; k < 5; ++k) ASSERT_EQ(tracker.update(s.view(), q, kDt), Status::ok);
  ASSERT_EQ(tracker.size(), 1u);
  const V2 p = tracker.tracks()[0].p;
  Pose2<double> bad = q;
  bad.theta = std::nan("");
  EXPECT_EQ(tracker.update(s.view(), bad, kDt), Status::non_finite_input);
  EXPECT_EQ(tracker.update(s.view(), q, std::nan("")), Status::non_finite_input);
  EXPECT_EQ(tracker.tracks()[0].p, p);
  EXPECT_EQ(tracker.tracks()[0].missed, 0);
  Scan nan_scan = s;
  nan_scan.ranges[10] = std::nan("");
  EXPECT_EQ(tracker.update(nan_scan.view(), q, kDt), Status::non_finite_input);
  EXPECT_EQ(tracker.tracks()[0].missed, 1);
  const Scan wide = make_scan(w, q, 720);
  EXPECT_EQ(tracker.update(wide.view(), q, kDt), Status::invalid_input);
  EXPECT_EQ(tracker.tracks()[0].missed, 2);
  ObstacleTrackerParams<double> p_bad;
  p_bad.gate = -1.0;
  EXPECT_THROW(ObstacleTracker<double>{p_bad}, Error);
  p_bad = {};
  p_bad.measurement_noise = std::nan("");
  EXPECT_THROW(ObstacleTracker<double>{p_bad}, Error);
}
