#include "imavm_sim/clearance.hpp"

#include <fcl/geometry/shape/box.h>
#include <fcl/geometry/shape/cylinder.h>
#include <fcl/narrowphase/collision_object.h>
#include <fcl/narrowphase/distance.h>

#include <cmath>
#include <limits>

namespace imavm::sim {

struct ClearanceMonitor::Impl {
  std::vector<std::unique_ptr<fcl::CollisionObjectd>> obstacles;
  std::shared_ptr<fcl::Boxd> footprint;

  static fcl::Transform3d tf(double x, double y, double yaw) {
    fcl::Transform3d t = fcl::Transform3d::Identity();
    t.translation() = fcl::Vector3d(x, y, 0.0);
    t.linear() = Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()).toRotationMatrix();
    return t;
  }
  static double distance(const fcl::CollisionObjectd& a, const fcl::CollisionObjectd& b) {
    // Unsigned distance: FCL reports a negative value for intersecting shapes; that is clamped to
    // 0 (contact). FCL 0.7's signed-distance EPA can abort on deep penetration, so it is not used.
    fcl::DistanceRequestd req;
    fcl::DistanceResultd res;
    fcl::distance(&a, &b, req, res);
    return res.min_distance > 0 ? res.min_distance : 0.0;
  }
};

ClearanceMonitor::ClearanceMonitor(const Scenario& sc, const RobotModel& robot)
    : impl_(std::make_unique<Impl>()) {
  impl_->footprint = std::make_shared<fcl::Boxd>(robot.length, robot.width, robot.height);
  for (const auto& o : sc.obstacles) {
    if (o.type == Obstacle::Type::box) {
      impl_->obstacles.push_back(
          std::make_unique<fcl::CollisionObjectd>(std::make_shared<fcl::Boxd>(o.size.x(), o.size.y(), 1.0),
                                                  Impl::tf(o.center.x(), o.center.y(), o.yaw)));
    } else if (o.type == Obstacle::Type::cylinder) {
      impl_->obstacles.push_back(std::make_unique<fcl::CollisionObjectd>(
          std::make_shared<fcl::Cylinderd>(o.radius, 1.0), Impl::tf(o.center.x(), o.center.y(), 0.0)));
    } else {
      for (std::size_t k = 1; k < o.points.size(); ++k) {
        const V2 a = o.points[k - 1], b = o.points[k], d = b - a, c = 0.5 * (a + b);
        impl_->obstacles.push_back(std::make_unique<fcl::CollisionObjectd>(
            std::make_shared<fcl::Boxd>(d.norm() + o.thickness, o.thickness, 1.0),
            Impl::tf(c.x(), c.y(), std::atan2(d.y(), d.x()))));
      }
    }
  }
}

ClearanceMonitor::~ClearanceMonitor() = default;

double ClearanceMonitor::clearance(std::size_t i, const std::vector<Vec3<double>>& poses) const {
  const auto& q = poses[i];
  fcl::CollisionObjectd me(impl_->footprint, Impl::tf(q(0), q(1), q(2)));
  double best = std::numeric_limits<double>::infinity();
  for (const auto& o : impl_->obstacles) best = std::min(best, Impl::distance(me, *o));
  for (std::size_t j = 0; j < poses.size(); ++j) {
    if (j == i) continue;
    fcl::CollisionObjectd other(impl_->footprint, Impl::tf(poses[j](0), poses[j](1), poses[j](2)));
    best = std::min(best, Impl::distance(me, other));
  }
  return best;
}

}  // namespace imavm::sim
