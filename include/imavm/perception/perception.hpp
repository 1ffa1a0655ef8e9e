#pragma once
/// @file perception.hpp
/// The obstacle representation both controllers build from their scan each step: scan returns ->
/// world points -> virtual linking (Eq. (14), with pocket closing) -> the augmented set P_aug on
/// which the anisotropic field (Eqs. (13), (15)) is evaluated. Buffers are allocated once; sense()
/// never allocates.

#include <cstddef>
#include <string>

#include "imavm/perception/anisotropic_field.hpp"
#include "imavm/perception/virtual_linking.hpp"

namespace imavm {

/// Checks the capacities shared by the controllers' Params (max_beams > 0, max_points >=
/// max_beams) and names the owner in the error.
inline void check_capacity(const char* owner, std::size_t max_beams, std::size_t max_points) {
  if (max_beams == 0 || max_points < max_beams)
    throw Error(std::string(owner) + ".max_points = " + std::to_string(max_points) +
                " is out of range: allowed [max_beams, inf) with max_beams > 0 (max_beams = " +
                std::to_string(max_beams) + ")");
}

/// Linking for the formation's controllers: Eq. (14) gaps plus pockets narrower than the formation
/// (nominal width 1.6 m, a 0.4 m chassis and margins: 2.6 m), the formation-level envelope of
/// Section 2.3.1. The leader and the followers use the same, so that a follower on the far side of
/// a U-shaped obstacle goes around it with the formation, not into it.
template <typename S>
VirtualLinkingParams<S> formation_linking() {
  VirtualLinkingParams<S> l;
  l.pocket_width = S(2.6);
  return l;
}

template <typename S = double>
class ObstaclePerception {
 public:
  ObstaclePerception(const VirtualLinkingParams<S>& linking, std::size_t max_beams, std::size_t max_points)
      : linking_(linking),
        directions_(max_beams),
        points_(max_beams),
        augmented_(max_points),
        scratch_(max_beams) {}

  /// Builds P_aug from the scan taken at `pose`. A negative status (unusable scan, too many beams)
  /// leaves P_aug empty; Status::truncated means P_aug hit its capacity.
  Status sense(const ScanView<S>& raw, const Pose2<S>& pose) {
    augmented_.clear();
    const ScanView<S> scan = raw.canonical();
    const Status st = scan_to_points(scan, pose, directions_, points_);
    if (!is_ok(st)) return st;
    closed_ = scan.is_full_circle();
    return worst(st, link_points(points_, closed_, linking_, augmented_, pose.p_W, scratch_));
  }

  /// Eqs. (13), (15) over P_aug at x with field heading theta_h.
  FieldSample<S> field_at(const AnisotropicFieldParams<S>& p, const Vec2<S>& x, S theta_h) const {
    return field(p, x, theta_h, augmented_.data(), augmented_.size(), closed_);
  }

  /// P_aug of the last sense(), for logging and plots.
  const PointBuffer<S>& augmented() const { return augmented_; }
  /// The scan's returns of the last sense() (world frame), without the virtual points.
  const PointBuffer<S>& points() const { return points_; }
  /// The virtual links of the last sense() (segments, world frame) and the scan's beam directions.
  const LinkScratch<S>& links() const { return scratch_; }
  const BeamDirections<S>& directions() const { return directions_; }

 private:
  VirtualLinkingParams<S> linking_;
  BeamDirections<S> directions_;
  PointBuffer<S> points_, augmented_;
  bool closed_ = false;  ///< P_aug wraps round (a full-circle scan)
  LinkScratch<S> scratch_;
};

}  // namespace imavm
