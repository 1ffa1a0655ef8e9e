#pragma once
/// @file clearance.hpp
/// Exact clearance metrics with FCL: the distance between each robot's footprint box and every
/// obstacle and every other robot (0 means contact or penetration).

#include <memory>
#include <vector>

#include "imavm_sim/robot_model.hpp"
#include "imavm_sim/scenario.hpp"

namespace imavm::sim {

class ClearanceMonitor {
 public:
  ClearanceMonitor(const Scenario& sc, const RobotModel& robot);
  ~ClearanceMonitor();
  ClearanceMonitor(const ClearanceMonitor&) = delete;
  ClearanceMonitor& operator=(const ClearanceMonitor&) = delete;

  /// Smallest distance [m] from robot i (pose [x, y, theta]) to the obstacles and to the other
  /// robots (poses of all robots).
  double clearance(std::size_t i, const std::vector<Vec3<double>>& poses) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace imavm::sim
