// The ORCA baseline's geometry (velocity_obstacles.hpp): every velocity in an obstacle's half-plane
// is collision-free over the horizon, the half-plane touches the velocity obstacle (nothing more is
// given up than needed), and the filter keeps a robot off a walker it tracks.
#include "imavm/shaping/velocity_obstacles.hpp"

#include <algorithm>
#include <array>
#include <random>
#include <utility>
#include <vector>

#include "test_util.hpp"

using namespace imavm;
using namespace imavm::test;

namespace {

/// The smallest distance between the discs' centres over t in [0, tau] for relative position p
/// (obstacle minus robot) and robot velocity v against obstacle velocity u.
double closest_approach(const V2& p, const V2& u, const V2& v, double tau) {
  const V2 w = v - u;  // the robot's motion relative to the obstacle
  const double w2 = w.squaredNorm();
  const double t = w2 > 0 ? std::clamp(p.dot(w) / w2, 0.0, tau) : 0.0;
  return (p - t * w).norm();
}

}  // namespace

// 20000 seeded pairs (obstacles 0.1-4 m beyond the combined radius in any direction, at up to
// 1.5 m/s; the robot's last velocity and the probe velocities up to 1.5 m/s; horizons 0.5-3 s; the
// share 1, as against a walker that does not avoid): every velocity that keeps the half-plane
// passes the obstacle no nearer than the combined radius within the horizon, and the line's
// point v_opt + u lies on the velocity obstacle's boundary (its closest approach is the radius).
TEST(VelocityObstacles, EveryVelocityInTheHalfPlaneIsCollisionFreeAndTheLineTouchesTheObstacle) {
  std::mt19937_64 rng(909);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  int probes = 0;
  for (int trial = 0; trial < 20000; ++trial) {
    const double radius = 0.4 + 0.3 * (1 + u(rng)), tau = 0.5 + 1.25 * (1 + u(rng));
    const double a = kPi * u(rng), d = radius + 0.1 + 1.95 * (1 + u(rng));
    const V2 p = d * V2(std::cos(a), std::sin(a));
    const V2 vel = 0.75 * (1 + u(rng)) * V2(u(rng), u(rng)).normalized();
    const V2 v_opt = 1.5 * V2(u(rng), u(rng));
    const HalfPlane<double> h = orca_half_plane(p, vel, v_opt, radius, tau, 0.05, 1.0);
    ASSERT_NEAR(h.a.norm(), 1.0, 1e-12);
    // the point of the line: on the boundary of the velocity obstacle
    const V2 on_line = h.b * h.a + (v_opt - (v_opt.dot(h.a)) * h.a);  // v_opt moved onto the line
    ASSERT_NEAR(h.a.dot(on_line), h.b, 1e-9);
    for (int k = 0; k < 20; ++k) {
      V2 v = 1.5 * V2(u(rng), u(rng));
      const double e = h.a.dot(v) - h.b;
      if (e > 0) v -= e * h.a;  // onto the line: the boundary of the half-plane
      ++probes;
      ASSERT_GE(closest_approach(p, vel, v, tau), radius - 1e-7) << trial << " " << k;
    }
    // the half-plane gives up no more than needed: some velocity on its line grazes the obstacle
    double grazing = 1e9;
    const V2 along(-h.a.y(), h.a.x());
    for (int k = -400; k <= 400; ++k) {
      const V2 v = on_line + (k * 0.01) * along;
      grazing = std::min(grazing, closest_approach(p, vel, v, tau));
    }
    ASSERT_LE(grazing, radius + 0.02) << trial;
  }
  EXPECT_EQ(probes, 400000);
}

// A robot driven straight at 0.5 m/s through a walker's crossing (1 m/s across its way, seen as a
// moving track) by the ORCA filter alone keeps clear of the walker in every one of 200 seeded
// encounters, where the command alone would run into it in most.
TEST(VelocityObstacles, TheFilterKeepsARobotOffATrackedWalker) {
  std::mt19937_64 rng(910);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  int would_hit = 0;
  for (int trial = 0; trial < 200; ++trial) {
    VelocityObstacleFilter<double> orca(VelocityObstacleParams<double>{}, 0.05);
    ObstacleTracker<double> tracker;
    const double radius = 0.25, walker = 0.25, t_meet = 2.5 + 1.5 * u(rng), speed = 0.7 + 0.6 * u(rng);
    const double side = u(rng) < 0.5 ? 1.0 : -1.0;
    const V2 meet(0.5 * t_meet, 0.0);
    const V2 w0 = meet - t_meet * V2(0.0, -side * speed), wv(0.0, -side * speed);
    Pose2<double> q;
    V2 v = V2::Zero(), bare = V2::Zero();
    double nearest = 1e9, nearest_bare = 1e9;
    for (int k = 0; k < int(2 * t_meet / 0.05); ++k) {
      const double t = k * 0.05;
      const V2 c = w0 + t * wv;
      World w;
      w.circles.push_back({c, walker});
      const Scan sc = make_scan(w, q, 360);
      ASSERT_EQ(tracker.update(sc.view(), q, 0.05), Status::ok);
      std::vector<V2> pts;
      for (std::size_t i = 0; i < sc.ranges.size(); ++i)
        if (sc.ranges[i] < 5.0) pts.push_back(q.p_W + sc.ranges[i] * beam_direction(sc.view(), i));
      v = orca.filter(V2(0.5, 0.0), q, radius, 1.2, pts.data(), pts.size(), nullptr, 0, &tracker);
      q.p_W += 0.05 * v;
      nearest = std::min(nearest, (c - q.p_W).norm() - walker - radius);
      bare = V2(0.5 * t, 0.0);
      nearest_bare = std::min(nearest_bare, (c - bare).norm() - walker - radius);
    }
    ASSERT_GT(nearest, 0.0) << trial;
    would_hit += nearest_bare < 0.0;
  }
  EXPECT_GT(would_hit, 100);
}

// 300 seeded scenes of two to eight walkers (discs of 0.2-0.3 m, 0.8-4 m from the robot in any
// direction, at 0.4-1.2 m/s), tracked over twelve scans: moving_half_planes gives one half-plane per
// moving track seen in the last scan, the track's ORCA half-plane bit for bit, ordered by the gap
// from the robot to the track's disc, nearest first (the order in which the safety filter keeps
// them when not all fit).
TEST(VelocityObstacles, GiveWayHalfPlanesAreEveryMovingTrackNearestFirst) {
  std::mt19937_64 rng(911);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  const VelocityObstacleParams<double> p;
  const double dt = 0.05, radius = 0.32;
  int planes = 0, reordered = 0;
  for (int trial = 0; trial < 300; ++trial) {
    ObstacleTracker<double> tracker;
    Pose2<double> q;
    q.theta = 6.0 * u(rng);
    std::vector<V2> c0, vel;
    std::vector<double> rad;
    const int n = 2 + trial % 7;
    while (int(c0.size()) < n) {
      const double bearing = 6.2832 * u(rng), dist = 0.8 + 3.2 * u(rng), heading = 6.2832 * u(rng);
      const V2 c = dist * V2(std::cos(bearing), std::sin(bearing));
      bool apart = true;  // walkers that do not overlap over the scans
      for (std::size_t k = 0; k < c0.size(); ++k) apart = apart && (c - c0[k]).norm() > 1.2;
      if (!apart) continue;
      c0.push_back(c);
      vel.push_back((0.4 + 0.8 * u(rng)) * V2(std::cos(heading), std::sin(heading)));
      rad.push_back(0.2 + 0.1 * u(rng));
    }
    for (int k = 0; k < 12; ++k) {
      World w;
      for (int j = 0; j < n; ++j)
        w.circles.push_back({V2(c0[std::size_t(j)] + k * dt * vel[std::size_t(j)]), rad[std::size_t(j)]});
      const Scan sc = make_scan(w, q, 360);
      ASSERT_EQ(tracker.update(sc.view(), q, dt), Status::ok);
    }
    const V2 v_opt(0.3 * u(rng), 0.3 * u(rng));
    std::array<HalfPlane<double>, kMaxGiveWay> out{};
    const int m = moving_half_planes(tracker, q, v_opt, radius, p, dt, out.data(), kMaxGiveWay);
    // (gap, the tracker's order) -> half-plane: sorted by gap, ties in the tracker's order
    std::vector<std::pair<std::pair<double, int>, HalfPlane<double>>> expect;
    for (std::size_t t = 0; t < tracker.size(); ++t) {
      const ObstacleTrack<double>& tr = tracker.tracks()[t];
      if (!tr.moving || tr.cluster < 0) continue;
      const double combined = radius + std::max(0.5 * tr.extent, 0.1) + p.margin;
      const V2 rel = tr.p - q.p_W;
      expect.emplace_back(std::make_pair(rel.norm() - combined, int(expect.size())),
                          orca_half_plane(rel, tr.v, v_opt, combined, p.time_horizon, dt, 1.0));
    }
    auto by_gap = [](const auto& x, const auto& y) { return x.first < y.first; };
    reordered += !std::is_sorted(expect.begin(), expect.end(), by_gap);
    std::sort(expect.begin(), expect.end(), by_gap);
    ASSERT_EQ(m, int(expect.size())) << trial;
    for (int k = 0; k < m; ++k) {
      ASSERT_EQ(out[std::size_t(k)].a, expect[std::size_t(k)].second.a) << trial << " " << k;
      ASSERT_EQ(out[std::size_t(k)].b, expect[std::size_t(k)].second.b) << trial << " " << k;
    }
    planes += m;
  }
  EXPECT_GT(planes, 600);     // most walkers are tracked as moving
  EXPECT_GT(reordered, 100);  // and the tracker's order is often not the nearest-first one
}
