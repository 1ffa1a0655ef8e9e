#pragma once
/// @file team_filter.hpp
/// “The robots are not obstacles of each other's scans” of docs/equations.md: the robots of the formation are
/// not obstacles of each other's scans. A LiDAR sees its teammates; their poses are known from the formation
/// network, so the returns that fall on a teammate's footprint are dropped before perception (Eqs. (13)-(15)
/// and the free flux of (33) see only the world), and the robots are kept apart from their known states by
/// the safety filter's robot barriers (“Theorem 2 for the rectangular robot”) instead. Seen as obstacles, a
/// follower in a single file took the one ahead of it for a wall across the passage: the way along the trail
/// was never in sight, and the modulation turned it back.
///
/// Each teammate is tested only against the beams its bounding circle subtends (for_each_beam_within),
/// so the cost grows with the beams that can hold it, not with the scan. No allocation after
/// construction.

#include <cmath>
#include <cstddef>
#include <limits>
#include <vector>

#include "imavm/common.hpp"
#include "imavm/perception/scan.hpp"

namespace imavm {

/// The footprint the filter drops returns on: a teammate's rectangle (half extents along its body
/// x and y axes) grown by `margin` on every side (pose error of the network and range noise).
template <typename S = double>
struct TeamFootprint {
  S half_length = S(0.25);  ///< [m], > 0 (the URDF's collision box).
  S half_width = S(0.20);   ///< [m], > 0.
  S margin = S(0.10);       ///< [m], >= 0.
};

template <typename S = double>
class TeamFilter {
 public:
  explicit TeamFilter(std::size_t max_beams = 0) : ranges_(max_beams), directions_(max_beams) {}

  /// The scan with every return that lies on one of the `count` teammates' footprints (poses in
  /// the world frame; the other robots only, never this one) replaced by +inf (no return): an
  /// obstacle's return within the margin of a teammate goes with it. The scan was taken at `pose`. A scan
  /// with more beams than the capacity, or no teammate, is returned as it is (the perception then reports the
  /// capacity). The view refers to this filter's buffer until the next call.
  ScanView<S> apply(const ScanView<S>& scan, const Pose2<S>& pose, const Pose2<S>* robots, std::size_t count,
                    const TeamFootprint<S>& f) {
    dropped_ = 0;
    if (robots == nullptr || count == 0 || scan.count > ranges_.size() || !directions_.update(scan))
      return scan;
    for (std::size_t i = 0; i < scan.count; ++i) ranges_[i] = scan.ranges[i];
    ScanView<S> out = scan;
    out.ranges = ranges_.data();
    const S hx = f.half_length + f.margin, hy = f.half_width + f.margin;
    const S bound = std::sqrt(hx * hx + hy * hy);
    const S c = std::cos(pose.theta), s = std::sin(pose.theta);
    for (std::size_t j = 0; j < count; ++j) {
      const Pose2<S>& q = robots[j];
      if (!q.p_W.allFinite() || !std::isfinite(q.theta)) continue;
      // the teammate in this robot's body frame
      const Vec2<S> d_W = q.p_W - pose.p_W;
      const Vec2<S> d_B(c * d_W.x() + s * d_W.y(), -s * d_W.x() + c * d_W.y());
      const S dist = d_B.norm();
      if (dist - bound >= scan.range_max) continue;
      const S half = dist > bound ? std::asin(bound / dist) : pi<S>();
      const S cq = std::cos(q.theta - pose.theta), sq = std::sin(q.theta - pose.theta);
      for_each_beam_within(out, std::atan2(d_B.y(), d_B.x()), half, [&](std::size_t i) {
        const S r = ranges_[i];
        if (!(r >= S(0) && r < scan.range_max) || r + bound < dist) return true;
        const Vec2<S> e = r * directions_[i] - d_B;  // from the teammate's centre
        const S ex = cq * e.x() + sq * e.y(), ey = -sq * e.x() + cq * e.y();
        if (std::abs(ex) <= hx && std::abs(ey) <= hy) {
          ranges_[i] = std::numeric_limits<S>::infinity();
          ++dropped_;
        }
        return true;
      });
    }
    return out;
  }

  /// Returns dropped by the last apply().
  std::size_t dropped() const { return dropped_; }

 private:
  std::vector<S> ranges_;
  BeamDirections<S> directions_;  ///< the beams' body-frame directions, computed once per geometry
  std::size_t dropped_ = 0;
};

}  // namespace imavm
