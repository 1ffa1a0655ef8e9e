#include "imavm/safety/safety_filter.hpp"

#include <array>
#include <random>
#include <vector>

#include "imavm/control/leader_controller.hpp"
#include "test_util.hpp"

namespace imavm::test {
namespace {

using SP = SafetyFilterParams<double>;
constexpr double kDt = 0.05;

// An independent oracle: the signed distance from p to the rectangle (half extents hx, hy) at
// pose (x, yaw), from its four edges and an inside test.
double oracle_distance(const V2& p, const V2& x, double yaw, double hx, double hy) {
  const Mat2<double> R = rotation(yaw);
  const V2 c[4] = {x + R * V2(-hx, -hy), x + R * V2(hx, -hy), x + R * V2(hx, hy), x + R * V2(-hx, hy)};
  double d = 1e9;
  bool inside = true;
  for (int k = 0; k < 4; ++k) {
    const V2 a = c[k], b = c[(k + 1) % 4], e = b - a;
    const double s = std::clamp((p - a).dot(e) / e.squaredNorm(), 0.0, 1.0);
    d = std::min(d, (a + s * e - p).norm());
    if (cross2(e, V2(p - a)) < 0) inside = false;
  }
  return inside ? -d : d;
}

/// Random obstacle points around the origin: wall pieces, arcs and loose clusters, some of them
/// inside the margin or the footprint.
std::vector<V2> random_points(std::mt19937_64& rng) {
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  std::vector<V2> pts;
  const int parts = 1 + int(3 * std::abs(u(rng)));
  for (int k = 0; k < parts; ++k) {
    const int kind = int(3 * std::abs(u(rng))) % 3;
    if (kind == 0) {
      const V2 a(1.5 * u(rng), 1.5 * u(rng)), b = a + V2(u(rng), u(rng));
      for (int i = 0; i < 20; ++i) pts.push_back(a + (b - a) * (i / 19.0));
    } else if (kind == 1) {
      const V2 c(1.5 * u(rng), 1.5 * u(rng));
      const double r = 0.1 + 0.4 * std::abs(u(rng)), a0 = 3 * u(rng);
      for (int i = 0; i < 20; ++i) pts.push_back(c + r * V2(std::cos(a0 + 0.3 * i), std::sin(a0 + 0.3 * i)));
    } else {
      for (int i = 0; i < 10; ++i) pts.emplace_back(1.5 * u(rng), 1.5 * u(rng));
    }
  }
  return pts;
}

/// The exact QP over every point's constraint and the speed disc |v| <= r (all candidates: v_des,
/// projections, pairwise intersections, each line's two points on the circle), independent of the
/// filter's sector selection.
bool exact_qp(const V2& v_des, const std::vector<V2>& a, const std::vector<double>& b, double r, V2& best) {
  double best_cost = 1e300;
  auto ok = [&](const V2& v) {
    if (v.norm() > r * (1 + 1e-12)) return false;
    for (std::size_t i = 0; i < a.size(); ++i)
      if (a[i].dot(v) > b[i] + 1e-9) return false;
    return true;
  };
  auto take = [&](const V2& v) {
    if (ok(v) && (v - v_des).squaredNorm() < best_cost) {
      best_cost = (v - v_des).squaredNorm();
      best = v;
    }
  };
  take(v_des);
  for (std::size_t i = 0; i < a.size(); ++i) {
    const double e = a[i].dot(v_des) - b[i];
    if (e > 0) take(V2(v_des - e * a[i]));
    if (std::abs(b[i]) <= r) {
      const double h = std::sqrt(r * r - b[i] * b[i]);
      take(V2(b[i] * a[i] + h * V2(a[i].y(), -a[i].x())));
      take(V2(b[i] * a[i] - h * V2(a[i].y(), -a[i].x())));
    }
    for (std::size_t j = i + 1; j < a.size(); ++j) {
      const double det = a[i].x() * a[j].y() - a[i].y() * a[j].x();
      if (std::abs(det) < 1e-12) continue;
      take(V2((b[i] * a[j].y() - b[j] * a[i].y()) / det, (a[i].x() * b[j] - a[j].x() * b[i]) / det));
    }
  }
  return best_cost < 1e300;
}

TEST(SafetyFilter, FootprintDistanceMatchesThePolygonAndItsGradient) {
  std::mt19937_64 rng(1);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  for (int i = 0; i < 10000; ++i) {
    const V2 x(u(rng), u(rng)), p(2 * u(rng), 2 * u(rng));
    const double yaw = 3.2 * u(rng);
    const auto f = footprint_distance(p, x, std::cos(yaw), std::sin(yaw), 0.25, 0.2);
    ASSERT_NEAR(f.d, oracle_distance(p, x, yaw, 0.25, 0.2), 1e-12) << i;
    ASSERT_NEAR(f.n_W.norm(), 1.0, 1e-12);
    // grad_x d = -n: moving the robot by h e changes d by -h n . e
    const V2 e = V2(u(rng), u(rng)).normalized();
    const double h = 1e-7;
    const double fd = (oracle_distance(p, x + h * e, yaw, 0.25, 0.2) - f.d) / h;
    if (std::abs(std::abs(f.d) - 0.0) > 1e-5) {
      ASSERT_NEAR(fd, -f.n_W.dot(e), 1e-4) << i;
    }
  }
}

// The guarantee of the file comment, over 10^4 seeded point sets, poses and commands: the velocity
// held for one period keeps every point's distance above d_safe + (1 - gamma dt)(d - d_safe) (so a
// point outside the margin stays outside and one inside is never approached), measured with the
// independent oracle at the new pose; whenever no point starts inside the margin the problem is
// feasible and the output no faster than the command; never faster than the disc r = max(|v_des|,
// 2 gamma d_safe); and, unless the filter had to shrink, the output is the exact optimum over all
// points and the disc. Where no velocity keeps every barrier (squeezed), the margin kept is the
// largest that can be (never below the clearance d_min), the output the exact optimum for it (with
// the disc), and every point keeps that margin's barrier.
TEST(SafetyFilter, EveryPointKeepsTheDiscreteBarrierAndTheOutputIsOptimal) {
  const SP p;
  SafetyFilter<double> sf(p, kDt);
  std::mt19937_64 rng(2);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  int modified = 0, shrunk = 0, compared = 0, squeezed = 0;
  for (int trial = 0; trial < 10000; ++trial) {
    const auto pts = random_points(rng);
    Pose2<double> pose;
    pose.p_W = V2(0.3 * u(rng), 0.3 * u(rng));
    pose.theta = 3.2 * u(rng);
    const V2 v_des = 1.2 * V2(u(rng), u(rng));
    const auto out = sf.filter(v_des, pose, pts.data(), pts.size());
    modified += out.modified;
    shrunk += out.shrunk;
    bool outside = true;
    double d_min = 1e300;
    std::vector<V2> a;
    std::vector<double> b;
    for (const auto& q : pts) {
      const double d = oracle_distance(q, pose.p_W, pose.theta, p.half_length, p.half_width);
      outside = outside && d >= p.d_safe;
      d_min = std::min(d_min, d);
      const auto f = footprint_distance(q, pose.p_W, std::cos(pose.theta), std::sin(pose.theta),
                                        p.half_length, p.half_width);
      a.push_back(f.n_W);
      b.push_back(p.gamma * (d - p.d_safe));
    }
    const double r = std::max(v_des.norm(), 2 * p.gamma * p.d_safe);
    ASSERT_LE(out.v_W.norm(), r * (1 + 1e-12)) << trial;
    if (outside) {
      ASSERT_TRUE(out.feasible) << trial;
      ASSERT_LE(out.v_W.norm(), v_des.norm() * (1 + 1e-12)) << trial;
    }
    V2 best;
    ASSERT_EQ(out.feasible, exact_qp(v_des, a, b, r, best)) << trial;  // squeezed exactly when no v fits
    ASSERT_EQ(out.relaxed, !out.feasible) << trial;
    const double margin = out.margin;
    if (out.relaxed) {
      // the margin kept: at least the clearance, and the largest that can be kept (to the
      // bisection's resolution, (d_safe - d_min) / 4096)
      ++squeezed;
      ASSERT_GE(margin, std::min(p.d_safe, d_min) - 1e-12) << trial;
      ASSERT_LT(margin, p.d_safe) << trial;
      auto lowered = [&](double m) {
        std::vector<double> bm(b);
        for (double& bi : bm) bi += p.gamma * (p.d_safe - m);
        return bm;
      };
      const double step = (p.d_safe - std::min(p.d_safe, d_min)) / 4096 * 1.01 + 1e-9;
      V2 unused;
      ASSERT_FALSE(exact_qp(v_des, a, lowered(margin + step), r, unused)) << trial;
      b = lowered(margin);
      ASSERT_TRUE(exact_qp(v_des, a, b, r, best)) << trial;
    } else {
      ASSERT_EQ(margin, p.d_safe) << trial;
    }
    const V2 next = pose.p_W + kDt * out.v_W;
    for (const auto& q : pts) {
      const double d0 = oracle_distance(q, pose.p_W, pose.theta, p.half_length, p.half_width);
      const double d1 = oracle_distance(q, next, pose.theta, p.half_length, p.half_width);
      ASSERT_GE(d1, margin + (1 - p.gamma * kDt) * (d0 - margin) - 1e-9) << "trial " << trial;
    }
    if (!out.shrunk) {
      ASSERT_LE((out.v_W - best).norm(), 1e-7) << "trial " << trial;
      ++compared;
    }
  }
  // the sample exercises the filter: most commands are changed, most are compared exactly, and
  // some are squeezed
  EXPECT_GT(modified, 3000);
  EXPECT_GT(compared, 8000);
  EXPECT_GT(squeezed, 500);
  RecordProperty("squeezed", squeezed);
  RecordProperty("shrunk", shrunk);
}

// Squeezed inside the margin between a wall below and a point just off the top-right corner
// (normals phi from opposite): the two half-planes meet in a vertex 0.2 / phi m/s away, which the
// filter without its speed disc returned (a follower pressed against a wall by a teammate was sent
// off at 1.7 km/s). With the disc the way out is no faster than 2 gamma d_safe, for every tilt.
TEST(SafetyFilter, SqueezedBetweenNearlyOppositeConstraintsTheWayOutIsBounded) {
  const SP p;
  SafetyFilter<double> sf(p, kDt);
  const double r = 2 * p.gamma * p.d_safe;
  for (double phi : {0.1, 0.03, 0.01, 0.003}) {
    std::vector<V2> pts;
    for (int i = -20; i <= 20; ++i) pts.emplace_back(0.05 * i, -(p.half_width + 0.05));  // 0.05 m below
    pts.push_back(V2(p.half_length, p.half_width) + 0.05 * V2(std::sin(phi), std::cos(phi)));
    Pose2<double> pose;
    for (const V2& v_des : {V2(0.0, 0.0), V2(0.1, 0.0), V2(-0.05, 0.02)}) {
      const auto out = sf.filter(v_des, pose, pts.data(), pts.size());
      ASSERT_TRUE(out.v_W.allFinite());
      EXPECT_LE(out.v_W.norm(), r * (1 + 1e-12)) << "phi " << phi;
      // the unbounded problem's vertex is feasible and far: the disc is what bounds the answer
      // (the wall asks for v_y >= gamma (d_safe - d), the corner point for a . v <= gamma (d - d_safe))
      const V2 a(std::sin(phi), std::cos(phi));
      const double vy = p.gamma * (p.d_safe - 0.05), b_pt = p.gamma * (0.05 - p.d_safe);
      const double vx = (b_pt - a.y() * vy) / a.x();
      EXPECT_GT(std::hypot(vx, vy), 2 * r) << "phi " << phi;
    }
  }
}

// Squeezed inside the margin from both sides no velocity keeps both barriers: each asks to retreat
// at gamma (d_safe - d) towards the other. With the margin lowered to the clearance d_min the robot
// never closes in, and it keeps the part of the command that takes it nearer nothing. Between two
// posts 0.05 m above and below (inside d_safe = 0.1 m of each) it slides out along the squeeze at
// the commanded speed, in either direction, and never closer than it started; between two walls
// (points 0.05 m apart) it does not close in either, and a command into a wall is cut to zero across
// it (moving along, the wall's next point would come nearer than d_min: the robot creeps, which is
// what the one-step argument allows on a sampled wall).
TEST(SafetyFilter, SqueezedFromBothSidesTheRobotNeverClosesIn) {
  const SP p;
  SafetyFilter<double> sf(p, kDt);
  const double gap = 0.05;
  auto clearance = [&](const std::vector<V2>& pts, const V2& x) {
    double d = 1e300;
    for (const V2& q : pts) d = std::min(d, oracle_distance(q, x, 0.0, p.half_length, p.half_width));
    return d;
  };
  const std::vector<V2> posts = {V2(0.0, p.half_width + gap), V2(0.0, -(p.half_width + gap))};
  std::vector<V2> walls;
  for (int i = -30; i <= 30; ++i) {
    walls.emplace_back(0.05 * i, p.half_width + gap);
    walls.emplace_back(0.05 * i, -(p.half_width + gap));
  }
  for (const double dir : {1.0, -1.0}) {
    for (const double lateral : {0.0, 0.3, -0.3}) {
      const V2 v_des(0.5 * dir, lateral);
      // between the posts: out at the commanded speed along the squeeze
      Pose2<double> pose;
      const auto out = sf.filter(v_des, pose, posts.data(), posts.size());
      ASSERT_TRUE(out.relaxed);
      ASSERT_FALSE(out.feasible);
      EXPECT_NEAR(out.v_W.x(), v_des.x(), 1e-9);
      EXPECT_NEAR(out.v_W.y(), 0.0, 1e-9);
      int relaxed = 0;
      for (double t = 0; t < 2.0; t += kDt) {
        const auto o = sf.filter(v_des, pose, posts.data(), posts.size());
        relaxed += o.relaxed;
        pose.p_W += kDt * o.v_W;
        ASSERT_GE(clearance(posts, pose.p_W), gap - 1e-9) << t;
      }
      EXPECT_GT(relaxed, 5);
      EXPECT_GT(std::abs(pose.p_W.x()), p.half_length + p.d_safe);  // out of the squeeze
      // between the walls: never closer than it started, never across a wall
      pose = Pose2<double>();
      for (double t = 0; t < 5.0; t += kDt) {
        const auto o = sf.filter(v_des, pose, walls.data(), walls.size());
        ASSERT_TRUE(o.relaxed);
        ASSERT_LE(o.v_W.norm(), v_des.norm() * (1 + 1e-12));
        ASSERT_NEAR(o.v_W.y(), 0.0, 1e-9);
        ASSERT_GE(o.v_W.x() * dir, 0.0);
        pose.p_W += kDt * o.v_W;
        ASSERT_GE(clearance(walls, pose.p_W), gap - 1e-9) << t;
      }
    }
  }
}

// 20000 seeded encounters with a walker: a disc of radius 0.2-0.35 m, seen as the returns of its
// near side, up to 0.9 m from a robot's footprint at a random pose, moving at its estimated velocity
// (up to 1.5 m/s, any direction), among random static points. Moving points and their static copies
// both enter the filter, as the controllers pass them.
// - Feasible (the margin and every closing speed kept), the output is the exact QP's optimum over
//   the moving barrier n.v <= gamma (d - d_safe) - max(0, -n.u), and after one period with the walker
//   moved by u dt, every one of its points keeps d' >= d_safe + (1 - gamma dt)(d - d_safe): the
//   barrier of the relative motion holds.
// - Otherwise (a walker faster than the robot can retreat), every point still keeps the static
//   barrier at the margin kept, and the closing share kept is the largest one that is feasible (to
//   the bisection's resolution), and is kept exactly.
TEST(SafetyFilter, AMovingObstacleWithinItsCountedUncertaintyKeepsTheRelativeBarrier) {
  SP p;
  p.max_speed = 1.2;
  p.closing_sigmas = 2.0;
  SafetyFilter<double> sf(p, kDt);
  std::mt19937_64 rng(36);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  int feasible = 0, shared = 0, modified = 0;
  for (int trial = 0; trial < 20000; ++trial) {
    Pose2<double> pose;
    pose.p_W = V2(0.3 * u(rng), 0.3 * u(rng));
    pose.theta = 3.2 * u(rng);
    const double bearing = kPi * u(rng), radius = 0.275 + 0.075 * u(rng);
    const double gap = 0.33 + 0.4 * (1 + u(rng));  // from the centre to the disc: clear of the footprint
    const V2 centre = pose.p_W + (gap + radius) * V2(std::cos(bearing), std::sin(bearing));
    const double speed = 0.75 * (1 + u(rng)), heading = kPi * u(rng);
    const V2 vel = speed * V2(std::cos(heading), std::sin(heading));
    // half the walkers' velocities known exactly, half with a random covariance L L^T
    Eigen::Matrix2d L = Eigen::Matrix2d::Zero();
    if (trial % 3 != 0) L << 0.2 * (1 + u(rng)), 0.0, 0.2 * u(rng), 0.2 * (1 + u(rng));
    const Eigen::Matrix2d cov = L * L.transpose();
    std::vector<MovingPoint<double>> movers;
    std::vector<V2> pts = trial % 2 ? random_points(rng) : std::vector<V2>();
    for (V2& q : pts) q += V2(2.0, 2.0) * (trial % 4 == 1 ? 1.0 : 0.0);  // some scenes have them far away
    for (int k = -6; k <= 6; ++k) {                                      // the near side's returns
      const double a = bearing + kPi + 0.2 * k;
      const V2 q = centre + radius * V2(std::cos(a), std::sin(a));
      movers.push_back({q, vel, cov});
      pts.push_back(q);
    }
    const V2 v_des = 1.2 * V2(u(rng), u(rng));
    const auto out = sf.filter(v_des, pose, pts.data(), pts.size(), nullptr, 0, movers.data(), movers.size());
    modified += out.modified;
    const double c = std::cos(pose.theta), sn = std::sin(pose.theta);
    auto constraints = [&](double margin, double share, std::vector<V2>& a, std::vector<double>& b,
                           double& closing_max) {
      a.clear();
      b.clear();
      closing_max = 0;
      for (const V2& q : pts) {
        const auto f = footprint_distance(q, pose.p_W, c, sn, p.half_length, p.half_width);
        a.push_back(f.n_W);
        b.push_back(p.gamma * (f.d - margin));
      }
      for (const auto& m : movers) {
        const auto f = footprint_distance(m.p, pose.p_W, c, sn, p.half_length, p.half_width);
        // counted closing_sigmas standard deviations above the estimate
        const double closing =
            std::max(0.0, -f.n_W.dot(m.v) + p.closing_sigmas * std::sqrt(f.n_W.dot(m.v_cov * f.n_W)));
        closing_max = std::max(closing_max, closing);
        a.push_back(f.n_W);
        b.push_back(p.gamma * (f.d - margin) - share * closing);
      }
    };
    std::vector<V2> a;
    std::vector<double> b;
    double closing_max = 0;
    constraints(out.margin, out.closing_share, a, b, closing_max);
    // the speed disc: the robot's limit while a point closes in
    const double r = std::max({v_des.norm(), 2 * p.gamma * p.d_safe, closing_max > 0 ? p.max_speed : 0.0});
    ASSERT_LE(out.v_W.norm(), r * (1 + 1e-9)) << trial;
    for (std::size_t i = 0; i < a.size(); ++i) ASSERT_LE(a[i].dot(out.v_W), b[i] + 1e-7) << trial << " " << i;
    V2 best;
    if (out.feasible) {
      ++feasible;
      ASSERT_EQ(out.margin, p.d_safe);
      ASSERT_EQ(out.closing_share, 1.0);
      ASSERT_TRUE(exact_qp(v_des, a, b, r, best)) << trial;
      if (!out.shrunk) {
        ASSERT_LE((out.v_W - best).norm(), 1e-7) << trial;
      }
      // one period: the robot by v dt, the walker by u dt, u anywhere the counted closing speed
      // covers (the estimate, or up to closing_sigmas standard deviations faster towards the robot)
      const V2 next = pose.p_W + kDt * out.v_W;
      for (const auto& m : movers) {
        const auto f = footprint_distance(m.p, pose.p_W, c, sn, p.half_length, p.half_width);
        const double sd = std::sqrt(f.n_W.dot(m.v_cov * f.n_W));
        const V2 u_true = m.v - 0.5 * (1 + u(rng)) * p.closing_sigmas * sd * f.n_W;
        const double d0 = oracle_distance(m.p, pose.p_W, pose.theta, p.half_length, p.half_width);
        const double d1 =
            oracle_distance(V2(m.p + kDt * u_true), next, pose.theta, p.half_length, p.half_width);
        ASSERT_GE(d1, p.d_safe + (1 - p.gamma * kDt) * (d0 - p.d_safe) - 1e-9) << trial;
      }
    } else if (out.closing_share < 1.0) {
      ++shared;
      // the share kept is the largest feasible one at the margin kept
      const double step = 1.0 / 4096 * 1.01;
      std::vector<V2> a2;
      std::vector<double> b2;
      double cm2 = 0;
      constraints(out.margin, std::min(1.0, out.closing_share + step), a2, b2, cm2);
      const double r2 = std::max({v_des.norm(), 2 * p.gamma * p.d_safe, cm2 > 0 ? p.max_speed : 0.0});
      V2 unused;
      ASSERT_FALSE(exact_qp(v_des, a2, b2, r2, unused)) << trial;
    }
  }
  // the sample exercises both cases
  EXPECT_GT(feasible, 10000);
  EXPECT_GT(shared, 100);
  EXPECT_GT(modified, 5000);
  RecordProperty("feasible", feasible);
  RecordProperty("closing_share_lowered", shared);
}

// Soft constraints (the moving_obstacles stage's give-way half-planes, the most urgent first): over
// 6000 seeded scenes of random points and one to six random half-planes, the filter keeps every
// soft constraint when they all fit with the barrier at the full margin, and otherwise each in turn
// that fits with those kept before it (an exact QP oracle decides each fit). The output is then the
// exact optimum over the barrier and the kept ones; with none kept, what the filter returns without
// them. The barrier holds in every case.
TEST(SafetyFilter, SoftConstraintsAreKeptInTurnWhereTheyFitAndNeverBreakTheBarrier) {
  const SP p;
  SafetyFilter<double> sf(p, kDt);
  std::mt19937_64 rng(37);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  int all = 0, some = 0, none = 0;
  for (int trial = 0; trial < 6000; ++trial) {
    const auto pts = random_points(rng);
    Pose2<double> pose;
    pose.p_W = V2(0.3 * u(rng), 0.3 * u(rng));
    pose.theta = 3.2 * u(rng);
    const V2 v_des = 1.2 * V2(u(rng), u(rng));
    std::vector<HalfPlane<double>> soft(std::size_t(1 + trial % 6));
    for (auto& h : soft) {
      const double a = kPi * u(rng);
      h = HalfPlane<double>{V2(std::cos(a), std::sin(a)), 0.6 * u(rng)};
    }
    const auto out =
        sf.filter(v_des, pose, pts.data(), pts.size(), nullptr, 0, nullptr, 0, soft.data(), int(soft.size()));
    const auto bare = sf.filter(v_des, pose, pts.data(), pts.size());
    std::vector<V2> a;
    std::vector<double> b;
    for (const auto& q : pts) {
      const auto f = footprint_distance(q, pose.p_W, std::cos(pose.theta), std::sin(pose.theta),
                                        p.half_length, p.half_width);
      a.push_back(f.n_W);
      b.push_back(p.gamma * (f.d - out.margin));
    }
    for (std::size_t i = 0; i < a.size(); ++i) ASSERT_LE(a[i].dot(out.v_W), b[i] + 1e-7) << trial;
    const double r = std::max({v_des.norm(), 2 * p.gamma * p.d_safe});
    // the oracle: all of them, else each in turn that fits with those kept before it
    auto fits = [&](const std::vector<HalfPlane<double>>& set, V2& best) {
      std::vector<V2> a2 = a;
      std::vector<double> b2 = b;
      for (const auto& h : set) {
        a2.push_back(h.a);
        b2.push_back(h.b);
      }
      return out.margin == p.d_safe && exact_qp(v_des, a2, b2, r, best);
    };
    V2 best;
    std::vector<HalfPlane<double>> kept;
    if (fits(soft, best)) {
      kept = soft;
    } else if (soft.size() > 1) {
      for (const auto& h : soft) {
        kept.push_back(h);
        V2 v;
        if (fits(kept, v))
          best = v;
        else
          kept.pop_back();
      }
    }
    if (!kept.empty()) {
      ++(kept.size() == soft.size() ? all : some);
      ASSERT_TRUE(out.feasible) << trial;
      for (const auto& h : kept) ASSERT_LE(h.a.dot(out.v_W), h.b + 1e-7) << trial;
      if (!out.shrunk) {
        ASSERT_LE((out.v_W - best).norm(), 1e-7) << trial;
      }
    } else {
      ++none;
      ASSERT_EQ(out.v_W, bare.v_W) << trial;
    }
  }
  EXPECT_GT(all, 1000);
  EXPECT_GT(some, 500);
  EXPECT_GT(none, 300);
  RecordProperty("soft_all_kept", all);
  RecordProperty("soft_some_kept", some);
  RecordProperty("soft_none_kept", none);
}

// Far from everything the command passes bit for bit; so does one that already satisfies every
// constraint (moving away from a wall), and a disabled filter changes nothing.
TEST(SafetyFilter, ACommandThatKeepsTheBarrierIsUnchanged) {
  SP p;
  SafetyFilter<double> sf(p, kDt);
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  for (int trial = 0; trial < 2000; ++trial) {
    auto pts = random_points(rng);
    for (auto& q : pts) q += V2(5, 0);  // far: every d >= d_safe + 2 |v| / gamma
    Pose2<double> pose;
    pose.theta = u(rng);
    const V2 v = 0.9 * V2(u(rng), u(rng));
    const auto out = sf.filter(v, pose, pts.data(), pts.size());
    ASSERT_EQ(out.v_W, v);
    ASSERT_FALSE(out.modified);
  }
  std::vector<V2> wall;
  for (int i = -20; i <= 20; ++i) wall.emplace_back(0.4, 0.05 * i);  // 0.15 m ahead of the front face
  Pose2<double> pose;
  const V2 away(-0.8, 0.3);
  EXPECT_EQ(sf.filter(away, pose, wall.data(), wall.size()).v_W, away);
  const V2 towards(0.8, 0.0);
  const auto f = sf.filter(towards, pose, wall.data(), wall.size());
  EXPECT_NEAR(f.v_W.x(), p.gamma * (0.15 - p.d_safe), 1e-9);  // exactly the barrier's rate
  // a non-finite command stops the robot
  const auto nan = sf.filter(V2(std::nan(""), 0.0), pose, wall.data(), wall.size());
  EXPECT_EQ(nan.v_W, V2::Zero());
  EXPECT_FALSE(nan.feasible);
}

double segment_distance(const V2& a, const V2& b, const V2& c, const V2& d) {
  auto ps = [](const V2& p, const V2& u, const V2& v) {
    const V2 e = v - u;
    const double s = std::clamp((p - u).dot(e) / e.squaredNorm(), 0.0, 1.0);
    return (u + s * e - p).norm();
  };
  return std::min(std::min(ps(a, c, d), ps(b, c, d)), std::min(ps(c, a, b), ps(d, a, b)));
}

/// An oracle for the distance between two footprints: the smallest edge-to-edge distance, 0 when
/// they overlap (a vertex of one inside the other or crossing edges).
double oracle_separation(const Pose2<double>& A, const Pose2<double>& B, double hx, double hy) {
  auto corners = [&](const Pose2<double>& q) {
    const Mat2<double> R = rotation(q.theta);
    return std::array<V2, 4>{q.p_W + R * V2(-hx, -hy), q.p_W + R * V2(hx, -hy), q.p_W + R * V2(hx, hy),
                             q.p_W + R * V2(-hx, hy)};
  };
  const auto a = corners(A), b = corners(B);
  for (int k = 0; k < 4; ++k)
    if (oracle_distance(a[k], B.p_W, B.theta, hx, hy) <= 0 ||
        oracle_distance(b[k], A.p_W, A.theta, hx, hy) <= 0)
      return 0.0;
  double d = 1e9;
  for (int i = 0; i < 4; ++i)
    for (int j = 0; j < 4; ++j) d = std::min(d, segment_distance(a[i], a[(i + 1) % 4], b[j], b[(j + 1) % 4]));
  return d;
}

// Two robots that both run the filter against each other keep the full barrier on their relative
// motion, over 10^4 seeded pairs of poses and commands; and the separation the filter uses is the
// oracle's distance for disjoint footprints.
TEST(SafetyFilter, RobotsKeepTheirBarrierReciprocally) {
  const SP p;
  SafetyFilter<double> sf(p, kDt);
  std::mt19937_64 rng(5);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  int checked = 0, modified = 0;
  for (int trial = 0; trial < 10000; ++trial) {
    Pose2<double> A, B;
    A.theta = 3.2 * u(rng);
    B.p_W = V2(1.2 * u(rng), 1.2 * u(rng));
    B.theta = 3.2 * u(rng);
    const double d0 = oracle_separation(A, B, p.half_length, p.half_width);
    if (d0 <= 0) continue;
    ASSERT_NEAR(footprint_separation(A, B, p.half_length, p.half_width).d, d0, 1e-9) << trial;
    if (d0 < p.d_safe) continue;
    const V2 va = V2(u(rng), u(rng)), vb = V2(u(rng), u(rng));
    const auto fa = sf.filter(va, A, nullptr, 0, &B, 1);
    const auto fb = sf.filter(vb, B, nullptr, 0, &A, 1);
    Pose2<double> A1 = A, B1 = B;
    A1.p_W += kDt * fa.v_W;
    B1.p_W += kDt * fb.v_W;
    const double d1 = oracle_separation(A1, B1, p.half_length, p.half_width);
    ASSERT_GE(d1, p.d_safe + (1 - p.gamma * kDt) * (d0 - p.d_safe) - 1e-9) << "trial " << trial;
    modified += fa.modified || fb.modified;
    ++checked;
  }
  EXPECT_GT(checked, 3000);
  EXPECT_GT(modified, checked / 10);  // not vacuous: many pairs are close enough to be filtered
}

// The sector of a constraint's normal, found without atan2, is floor((atan2(a) + pi) / w) for every
// sector count and direction, except within round-off of a boundary.
TEST(SafetyFilter, SectorOfADirectionIsItsAngularSector) {
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<double> ang(-kPi, kPi);
  int checked = 0;
  for (int sectors = 4; sectors <= 16; ++sectors) {
    SP p;
    p.sectors = sectors;
    const SafetyFilter<double> f(p, kDt);
    const double w = 2 * kPi / sectors;
    for (int trial = 0; trial < 20000; ++trial) {
      // random directions, and directions on each boundary and a hair either side of it
      double a = ang(rng);
      if (trial % 4 == 1) a = -kPi + (trial / 4 % (sectors + 1)) * w + (trial % 8 < 4 ? 1e-9 : -1e-9);
      const V2 u(std::cos(a), std::sin(a));
      const double phi = std::atan2(u.y(), u.x());
      const int want = std::min(std::max(int(std::floor((phi + kPi) / w)), 0), sectors - 1);
      const double to_bound = std::abs(std::remainder(phi + kPi, w));
      if (to_bound < 1e-12) continue;  // on a boundary: either side is right
      ASSERT_EQ(f.sector_of(u), want) << "sectors " << sectors << " angle " << a;
      for (int h = 0; h < sectors; ++h)  // whatever sector is tried first
        ASSERT_EQ(f.sector_of(u, h), want) << "sectors " << sectors << " angle " << a << " tried " << h;
      ++checked;
    }
  }
  EXPECT_GT(checked, 13 * 19000);
}

TEST(SafetyFilter, ParamsAreValidated) {
  SP p;
  p.gamma = 30;  // gamma dt = 1.5 > 1
  EXPECT_THROW(SafetyFilter<double>(p, kDt), Error);
  p = SP{};
  p.d_safe = -0.1;
  EXPECT_THROW(SafetyFilter<double>(p, kDt), Error);
  p = SP{};
  p.sectors = 2;
  EXPECT_THROW(SafetyFilter<double>(p, kDt), Error);
  try {
    SP q;
    q.gamma = 30;
    SafetyFilter<double> f(q, kDt);
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("gamma"), std::string::npos) << e.what();
  }
}

// The composed leader: whatever the operator commands, in ASSIST or ESCAPE, v_L keeps the barrier
// against every point of its augmented set (the scan's and the virtual ones).
TEST(SafetyFilter, LeaderOutputKeepsTheBarrierOnRandomScans) {
  LeaderParams<double> lp;
  LeaderController<double> leader(lp);
  std::mt19937_64 rng(4);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  std::vector<double> ranges(360);
  int steps = 0, modified = 0;
  for (int trial = 0; trial < 300; ++trial) {
    // a scan of random boxes' worth of returns: a wall at a random distance and direction plus noise
    const double wall = 0.3 + 0.4 * std::abs(u(rng)), dir = 3.2 * u(rng);  // the body 0.05-0.5 m off it
    for (std::size_t i = 0; i < ranges.size(); ++i) {
      const double a = -kPi + 2 * kPi * double(i) / 360.0;
      const double c = std::cos(a - dir);
      ranges[i] = c > 0.2 ? wall / c + 0.01 * u(rng) : std::numeric_limits<double>::infinity();
    }
    LeaderInput<double> in;
    in.scan = ScanView<double>{ranges.data(), ranges.size(), -kPi, 2 * kPi / 360.0, 5.0};
    for (int k = 0; k < 20; ++k) {
      in.v_cmd_B = 0.8 * V2(u(rng), u(rng));
      const auto out = leader.step(in);
      ASSERT_TRUE(is_ok(out.status));
      const auto& pts = leader.augmented_points();
      const auto& sp = lp.safety;
      for (std::size_t i = 0; i < pts.size(); ++i) {
        const auto f =
            footprint_distance(pts.data()[i], in.pose.p_W, 1.0, 0.0, sp.half_length, sp.half_width);
        if (f.d >= sp.d_safe) {
          ASSERT_LE(f.n_W.dot(out.v_L_W), sp.gamma * (f.d - sp.d_safe) + 1e-9);
        }
      }
      modified += out.safety.modified;
      ++steps;
    }
  }
  EXPECT_GT(modified, 0);  // not vacuous: the filter does act on these scans
  RecordProperty("modified_steps", modified);
}

}  // namespace
}  // namespace imavm::test
