#include "imavm_sim/clearance.hpp"

#include <fcl/geometry/shape/box.h>
#include <fcl/geometry/shape/cylinder.h>
#include <fcl/narrowphase/collision_object.h>
#include <fcl/narrowphase/distance.h>

#include <algorithm>
#include <cmath>
#include <limits>

#include "imavm_sim/disc_grid.hpp"

namespace imavm::sim {

namespace {

/// An obstacle's footprint in the plane: an oriented rectangle or a disc.
struct Shape2 {
  bool disc = false;
  V2 c = V2::Zero();
  double yaw = 0, r = 0;  ///< r: disc radius, or the rectangle's bounding radius
  V2 half = V2::Zero();   ///< rectangle half extents
};

/// Liang-Barsky: does the segment p + s d, s in [0, 1], meet the box |x| <= hx, |y| <= hy?
bool segment_meets_box(const V2& p, const V2& d, const V2& half) {
  double s0 = 0, s1 = 1;
  for (int k = 0; k < 2; ++k) {
    const double lo = -half(k) - p(k), hi = half(k) - p(k);
    if (std::abs(d(k)) < 1e-15) {
      if (lo > 0 || hi < 0) return false;
      continue;
    }
    double a = lo / d(k), b = hi / d(k);
    if (a > b) std::swap(a, b);
    s0 = std::max(s0, a);
    s1 = std::min(s1, b);
    if (s0 > s1) return false;
  }
  return true;
}

}  // namespace

struct ClearanceMonitor::Impl {
  std::vector<std::unique_ptr<fcl::CollisionObjectd>> obstacles;
  std::vector<Shape2> shapes;                              ///< the same obstacles, in the same order
  DiscGrid grid;                                           ///< the shapes' bounding discs
  std::vector<std::pair<double, std::size_t>> candidates;  ///< a query's, reused
  V2 lo = V2::Zero(), hi = V2::Zero();                     ///< the box of every bounding disc
  std::shared_ptr<fcl::Boxd> footprint;
  double robot_radius = 0;  ///< the footprint's bounding radius
  // query objects, moved to each pose instead of built per call
  std::unique_ptr<fcl::CollisionObjectd> me, other;
  /// The moving obstacles, moved to where they are for each query; yaw and bounding radius.
  std::vector<std::unique_ptr<fcl::CollisionObjectd>> movers;
  std::vector<std::pair<double, double>> mover_yaw_bound;

  static fcl::Transform3d tf(double x, double y, double yaw) {
    fcl::Transform3d t = fcl::Transform3d::Identity();
    t.translation() = fcl::Vector3d(x, y, 0.0);
    t.linear() = Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()).toRotationMatrix();
    return t;
  }
  static void place(fcl::CollisionObjectd& o, const Vec3<double>& q) {
    o.setTransform(tf(q(0), q(1), q(2)));
    o.computeAABB();
  }
  static double distance(const fcl::CollisionObjectd& a, const fcl::CollisionObjectd& b) {
    // Unsigned distance: FCL reports a negative value for intersecting shapes; that is clamped to
    // 0 (contact). FCL 0.7's signed-distance EPA can abort on deep penetration, so it is not used.
    fcl::DistanceRequestd req;
    fcl::DistanceResultd res;
    fcl::distance(&a, &b, req, res);
    return res.min_distance > 0 ? res.min_distance : 0.0;
  }
  void add_box(const V2& c, const V2& size, double yaw) {
    obstacles.push_back(std::make_unique<fcl::CollisionObjectd>(
        std::make_shared<fcl::Boxd>(size.x(), size.y(), 1.0), tf(c.x(), c.y(), yaw)));
    Shape2 s;
    s.c = c;
    s.yaw = yaw;
    s.half = 0.5 * size;
    s.r = s.half.norm();
    shapes.push_back(s);
  }
};

ClearanceMonitor::ClearanceMonitor(const Scenario& sc, const RobotModel& robot)
    : impl_(std::make_unique<Impl>()) {
  impl_->footprint = std::make_shared<fcl::Boxd>(robot.length, robot.width, robot.height);
  impl_->robot_radius = 0.5 * std::hypot(robot.length, robot.width);
  impl_->me = std::make_unique<fcl::CollisionObjectd>(impl_->footprint, fcl::Transform3d::Identity());
  impl_->other = std::make_unique<fcl::CollisionObjectd>(impl_->footprint, fcl::Transform3d::Identity());
  for (const auto& o : sc.obstacles) {
    if (o.type == Obstacle::Type::box) {
      impl_->add_box(o.center, o.size, o.yaw);
    } else if (o.type == Obstacle::Type::cylinder) {
      impl_->obstacles.push_back(std::make_unique<fcl::CollisionObjectd>(
          std::make_shared<fcl::Cylinderd>(o.radius, 1.0), Impl::tf(o.center.x(), o.center.y(), 0.0)));
      Shape2 s;
      s.disc = true;
      s.c = o.center;
      s.r = o.radius;
      impl_->shapes.push_back(s);
    } else {
      for (const Box2& w : wall_boxes(o)) impl_->add_box(w.center, w.size, w.yaw);
    }
  }
  for (const MovingObstacle& mv : sc.movers) {
    const Obstacle& o = mv.shape;
    const bool box = o.type == Obstacle::Type::box;
    std::shared_ptr<fcl::CollisionGeometryd> g;
    if (box)
      g = std::make_shared<fcl::Boxd>(o.size.x(), o.size.y(), 1.0);
    else
      g = std::make_shared<fcl::Cylinderd>(o.radius, 1.0);
    impl_->movers.push_back(std::make_unique<fcl::CollisionObjectd>(g, fcl::Transform3d::Identity()));
    impl_->mover_yaw_bound.emplace_back(box ? o.yaw : 0.0, box ? 0.5 * o.size.norm() : o.radius);
  }
  std::vector<V2> centres;
  std::vector<double> radii;
  for (const Shape2& s : impl_->shapes) {
    centres.push_back(s.c);
    radii.push_back(s.r);
    impl_->lo =
        centres.size() == 1 ? V2(s.c - V2::Constant(s.r)) : impl_->lo.cwiseMin(s.c - V2::Constant(s.r));
    impl_->hi =
        centres.size() == 1 ? V2(s.c + V2::Constant(s.r)) : impl_->hi.cwiseMax(s.c + V2::Constant(s.r));
  }
  impl_->grid = DiscGrid(centres, radii);
}

ClearanceMonitor::~ClearanceMonitor() = default;

double ClearanceMonitor::mover_clearance(const Vec3<double>& q, std::size_t k, const V2& p) const {
  Impl& m = *impl_;
  const auto [yaw, bound] = m.mover_yaw_bound[k];
  const double lower = (p - q.head<2>()).norm() - bound - m.robot_radius;
  if (lower > 1.0) return lower;  // far: the bounding circles' gap, a lower bound and exact enough
  Impl::place(*m.me, q);
  Impl::place(*m.movers[k], Vec3<double>(p.x(), p.y(), yaw));
  return Impl::distance(*m.me, *m.movers[k]);
}

double ClearanceMonitor::obstacle_clearance(const Vec3<double>& q) const {
  Impl& m = *impl_;
  Impl::place(*m.me, q);
  double best = std::numeric_limits<double>::infinity();
  // the bounding circles bound the distance from below: the exact distances are taken nearest
  // bound first, and only while a bound is below the best found
  auto lower = [&](std::size_t k) {
    return (m.shapes[k].c - q.head<2>()).norm() - m.shapes[k].r - m.robot_radius;
  };
  m.candidates.clear();
  auto exact = [&](std::size_t k) { m.candidates.emplace_back(lower(k), k); };
  auto settle = [&] {
    std::sort(m.candidates.begin(), m.candidates.end());
    for (const auto& [bound, k] : m.candidates) {
      if (bound >= best) break;
      best = std::min(best, Impl::distance(*m.me, *m.obstacles[k]));
    }
    m.candidates.clear();
  };
  // broad phase: the discs that meet a square of half side r about the robot; any other lies
  // farther than r from its centre, so farther than r - robot_radius from the footprint. The
  // square doubles until that bound proves the best found the smallest, or it holds every disc.
  const V2 p = q.head<2>();
  if (!p.allFinite()) {  // no square holds it: every obstacle
    for (std::size_t k = 0; k < m.shapes.size(); ++k)
      best = std::min(best, Impl::distance(*m.me, *m.obstacles[k]));
    return best;
  }
  for (double r = 2.0 * m.robot_radius + 1.0;; r *= 2.0) {
    m.grid.visit(p - V2::Constant(r), p + V2::Constant(r), exact);
    settle();
    const bool all = (p - V2::Constant(r)).cwiseMin(m.lo) == p - V2::Constant(r) &&
                     (p + V2::Constant(r)).cwiseMax(m.hi) == p + V2::Constant(r);
    if (best <= r - m.robot_radius || all || m.shapes.empty()) return best;
  }
}

double ClearanceMonitor::separation(const Vec3<double>& a, const Vec3<double>& b) const {
  Impl& m = *impl_;
  Impl::place(*m.me, a);
  Impl::place(*m.other, b);
  return Impl::distance(*m.me, *m.other);
}

double ClearanceMonitor::clearance(std::size_t i, const std::vector<Vec3<double>>& poses) const {
  double best = obstacle_clearance(poses[i]);
  for (std::size_t j = 0; j < poses.size(); ++j) {
    if (j == i) continue;
    const double lower = (poses[j].head<2>() - poses[i].head<2>()).norm() - 2 * impl_->robot_radius;
    if (lower >= best) continue;
    best = std::min(best, separation(poses[i], poses[j]));
  }
  return best;
}

bool ClearanceMonitor::segment_blocked(const V2& a, const V2& b) const {
  const V2 d = b - a;
  const double len2 = d.squaredNorm();
  bool blocked = false;
  impl_->grid.visit(a.cwiseMin(b), a.cwiseMax(b), [&](std::size_t k) {
    const Shape2& s = impl_->shapes[k];
    if (blocked) return;
    // distance from the shape's centre to the segment, against its bounding radius
    const double u = len2 > 0 ? std::clamp((s.c - a).dot(d) / len2, 0.0, 1.0) : 0.0;
    const double dc = (a + u * d - s.c).norm();
    if (dc > s.r) return;
    if (s.disc) {
      blocked = true;
      return;
    }
    const Mat2<double> Rt = rotation(s.yaw).transpose();
    blocked = segment_meets_box(Rt * (a - s.c), Rt * d, s.half);
  });
  return blocked;
}

}  // namespace imavm::sim
