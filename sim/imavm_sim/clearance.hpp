#pragma once
/// @file clearance.hpp
/// Exact clearance metrics with FCL: the distance between each robot's footprint box and the
/// obstacles, and between two robots' footprints (0 means contact or penetration); and whether the
/// straight segment between two points crosses an obstacle (the formation-split metric). A bounding
/// circle per obstacle prunes the exact queries, and the FCL objects are built once.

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

  /// Smallest distance [m] from a robot's footprint at `pose` [x, y, theta] to the obstacles
  /// (+inf without obstacles).
  double obstacle_clearance(const Vec3<double>& pose) const;
  /// Distance [m] from a robot's footprint at `pose` to moving obstacle k (Scenario::movers) at `p`.
  double mover_clearance(const Vec3<double>& pose, std::size_t k, const V2& p) const;
  /// Distance [m] between the footprints of two robots.
  double separation(const Vec3<double>& a, const Vec3<double>& b) const;
  /// Smallest distance [m] from robot i to the obstacles and to the other robots (poses of all).
  double clearance(std::size_t i, const std::vector<Vec3<double>>& poses) const;
  /// True when the segment a-b (world frame) passes through an obstacle's footprint.
  bool segment_blocked(const V2& a, const V2& b) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace imavm::sim
