#pragma once
/// @file boundary_follow.hpp
/// The boundary_follow stage (docs/stages.md; docs/equations.md, “Leaving a trap instead of
/// looping”): the leader's escape, after the paper's retreat, follows the obstacle's boundary on
/// one side until the operator's way is clear.
///
/// The paper's escape (Eqs. (33)-(36)) backs the robot out along the maximum free-flux heading and
/// hands control back once it has retreated; the operator then drives into the same trap again.
/// With this stage, on entering ESCAPE a side is picked: the one with clearly more free flux
/// (1.3 times) at +-90 degrees from the operator's direction, else the side the operator's
/// chirality already chose. The retreat of Eqs. (33)-(36) runs first, for exit_distance; then,
/// until the operator's direction is clear (direction_clear) and the robot is past the obstacle,
/// or for at most t_follow_max, the escape velocity runs along the nearest boundary on that side
/// at v_base, regulating D_min to follow_distance:
///
///   d = side (n_y, -n_x) - 2 (D_min - follow_distance) n,   v_esc = v_base d / |d|,
///
/// n the normal of the nearest boundary (FieldSample::n_nearest_W). The side is handed to the
/// chirality for side_hold after it, so that ASSIST does not turn back into the obstacle. Without
/// the stage the standard campaign loses about a quarter of its goals (docs/stages.md).
///
/// The stage decides; the leader acts (BoundaryFollowStep): it holds the chirality, ends or
/// resumes the escape, restarts the progress index and takes the velocity. No allocation.

#include <cmath>

#include "imavm/common.hpp"
#include "imavm/deadlock/deadlock.hpp"
#include "imavm/deadlock/free_flux.hpp"
#include "imavm/perception/anisotropic_field.hpp"

namespace imavm {

/// What the boundary_follow stage asks of the leader in one step.
template <typename S = double>
struct BoundaryFollowStep {
  bool hold_side = false;  ///< Hold the chirality at k_chi = -side for `hold` [s].
  int side = 0;            ///< The side followed: +1 the boundary on the left, -1 on the right.
  S hold = S(0);
  bool end = false;     ///< The escape ends now.
  bool passed = false;  ///< ... past the obstacle: the lack of progress that led here is history.
  bool resume = false;  ///< The escape resumes (the supervisor had left it while the robot followed).
  bool steer = false;   ///< v_esc_W replaces the escape velocity of Eqs. (33)-(36).
  Vec2<S> v_esc_W = Vec2<S>::Zero();
};

template <typename S = double>
class BoundaryFollower {
 public:
  /// `min_intent`, `exit_distance`: DeadlockParams'; dt: the control period [s].
  BoundaryFollower(const EscapeParams<S>& p, S min_intent, S exit_distance, S dt)
      : p_(p), min_intent_(min_intent), exit_distance_(exit_distance), dt_(dt) {}

  void reset() {
    following_ = retreated_ = false;
    side_ = 1;
    t_follow_ = S(0);
  }

  /// One step at `pose`, with the operator's command cmd_B (body frame), the field at the robot,
  /// the free scan (the scan cut at the virtual links) and the supervisor's mode. `entered`: ESCAPE
  /// was entered this step. `flux_at(a)`: the free flux of Eq. (33) at body angle a (read on entry
  /// only). `k_chi`: the chirality's side before this step.
  template <class Flux>
  BoundaryFollowStep<S> update(bool entered, const Pose2<S>& pose, const Vec2<S>& cmd_B,
                               const FieldSample<S>& field, const ScanView<S>& free_scan, Flux&& flux_at,
                               int k_chi, Mode mode) {
    BoundaryFollowStep<S> out;
    const Vec2<S>& x = pose.p_W;
    const bool intent = cmd_B.norm() > min_intent_;
    const S cmd_heading_B = intent ? std::atan2(cmd_B.y(), cmd_B.x()) : S(0);
    const Vec2<S> cmd_dir_W =  // the operator's direction, world frame
        rotation(pose.theta) * Vec2<S>(std::cos(cmd_heading_B), std::sin(cmd_heading_B));
    if (entered) {
      following_ = true;
      t_follow_ = S(0);
      entry_ = x;
      entry_dir_ = cmd_dir_W;
      retreated_ = false;
      const S left = flux_at(cmd_heading_B + pi<S>() / S(2));
      const S right = flux_at(cmd_heading_B - pi<S>() / S(2));
      side_ = left > S(1.3) * right ? 1 : right > S(1.3) * left ? -1 : -k_chi;
      out.hold_side = true;
      out.side = side_;
      out.hold = p_.t_follow_max;
    }
    if (!following_) return out;
    out.side = side_;
    t_follow_ += dt_;
    // the retreat is done once it has covered exit_distance (latched: following the boundary may
    // lead back past the entry point without restarting the retreat)
    if ((x - entry_).norm() >= exit_distance_) retreated_ = true;
    // past the obstacle: pass_distance beyond the entry point along the operator's direction at
    // entry, or the nearest boundary is behind the robot (its normal within 60 degrees of the
    // operator's direction: a post already gone round)
    const bool behind = std::isfinite(field.D_min) && field.n_nearest_W.dot(cmd_dir_W) > S(0.5);
    const bool passed = (x - entry_).dot(entry_dir_) >= p_.pass_distance || behind;
    const bool clear =
        intent && passed && direction_clear(free_scan, cmd_heading_B, p_.clear_window, p_.clear_range);
    if (!intent || (retreated_ && clear) || t_follow_ >= p_.t_follow_max) {
      following_ = false;
      out.end = true;
      out.passed = retreated_ && clear;
      out.hold_side = true;
      out.hold = p_.side_hold;
      return out;
    }
    out.resume = mode == Mode::assist;
    if (!retreated_) return out;  // first the retreat of Eqs. (33)-(36) (v_esc as computed), as Fig. 6
    // then along the boundary on the chosen side, pulled to follow_distance
    const Vec2<S> n = field.n_nearest_W;
    Vec2<S> d =
        field.has_obstacle() || std::isfinite(field.D_min)
            ? Vec2<S>(S(side_) * Vec2<S>(n.y(), -n.x()) - S(2) * (field.D_min - p_.follow_distance) * n)
            : cmd_dir_W;
    if (!(field.D_min < p_.r_view)) d = cmd_dir_W;
    const S len = d.norm();
    out.steer = true;
    out.v_esc_W = len > S(1e-9) ? Vec2<S>(p_.v_base * d / len) : Vec2<S>::Zero();
    return out;
  }

  bool following() const { return following_; }
  /// The side followed: +1 left, -1 right, 0 not following.
  int side() const { return following_ ? side_ : 0; }
  /// The retreat of Eqs. (33)-(36) is done (exit_distance covered since entry).
  bool retreated() const { return retreated_; }

 private:
  EscapeParams<S> p_;
  S min_intent_, exit_distance_, dt_;
  bool following_ = false;
  bool retreated_ = false;
  int side_ = 1;
  S t_follow_ = S(0);
  Vec2<S> entry_ = Vec2<S>::Zero(), entry_dir_ = Vec2<S>::UnitX();
};

}  // namespace imavm
