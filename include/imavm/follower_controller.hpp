#pragma once
/// @file follower_controller.hpp
/// A follower's controller: at the formation rate (20 Hz) the formation reference through the
/// modulation (Eqs. (16)-(18), (51)-(53)); at the torque rate the ANFTSMC (Eqs. (54)-(59)) on
/// that reference. step_formation() and step_torque() neither allocate nor throw; unusable input
/// yields a zero reference (the robot brakes) and a negative status.

#include <cstddef>

#include "imavm/formation.hpp"
#include "imavm/modulation.hpp"
#include "imavm/perception.hpp"
#include "imavm/safety_filter.hpp"
#include "imavm/strategy.hpp"
#include "imavm/velocity_tracker.hpp"

namespace imavm {

template <typename S = double>
struct FollowerParams {
  Strategy strategy = Strategy::imavm;
  Vec2<S> offset = Vec2<S>(-1.0, 0.8);  ///< l_i0 of Eq. (16), leader frame [m].
  AnisotropicFieldParams<S> field{};
  VirtualLinkingParams<S> linking = formation_linking<S>();  ///< See formation_linking().
  ModulationParams<S> modulation{};
  FormationParams<S> formation{};
  VelocityTrackerParams<S> tracker{};
  MecanumParams<S> robot{};
  SafetyFilterParams<S> safety{};  ///< The final safety filter (IM-AVM only).
  S dt = S(0.05);                  ///< Formation period [s], > 0.
  S k_apf = S(0.05);               ///< APF baseline: velocity per unit repulsion [m/s], >= 0.
  std::size_t max_beams = 4096;
  std::size_t max_points = 16384;

  void validate() const {
    if (!offset.allFinite())
      throw Error("FollowerParams.offset is out of range: allowed finite [x, y] in metres");
    field.validate();
    linking.validate();
    modulation.validate();
    formation.validate();
    tracker.validate();
    robot.validate();
    check_positive("FollowerParams", "dt", dt, "s");
    safety.validate(dt);
    check_non_negative("FollowerParams", "k_apf", k_apf, "m/s");
    check_capacity("FollowerParams", max_beams, max_points);
  }
};

/// What the follower knows of the leader (over the formation network).
template <typename S = double>
struct LeaderState {
  Pose2<S> pose{};
  Vec2<S> v_W = Vec2<S>::Zero();  ///< v_L of Eq. (17), world frame.
  S omega = S(0);                 ///< omega_L [rad/s].
  S sigma = S(1);                 ///< Current formation scaling.
  int k_chi = 0;                  ///< The leader's side (Eq. (19)) while an obstacle is in its range,
                                  ///< else 0: the followers turn the same way (docs/equations.md point 47).
};

template <typename S = double>
struct FollowerInput {
  ScanView<S> scan{};
  Pose2<S> pose{};
  LeaderState<S> leader{};
  /// The other robots' poses (the leader's included), which the safety filter keeps clear of;
  /// none by default. Not owned; read during step_formation() only.
  const Pose2<S>* robots = nullptr;
  std::size_t robot_count = 0;
};

template <typename S = double>
struct FollowerOutput {
  Status status = Status::ok;
  Vec2<S> p_d_W = Vec2<S>::Zero();     ///< Eq. (16).
  Vec2<S> e_p_W = Vec2<S>::Zero();     ///< p_id - p_i.
  Vec2<S> v_ff_W = Vec2<S>::Zero();    ///< Eq. (17).
  Vec2<S> v_raw_W = Vec2<S>::Zero();   ///< Eq. (52).
  Vec2<S> v_safe_W = Vec2<S>::Zero();  ///< Eq. (53).
  S k_p_star = S(0);                   ///< Eq. (51).
  int k_chi = 1;
  FieldSample<S> field{};
  ModulationFrame<S> modulation{};
  SafetyOutput<S> safety{};
};

template <typename S = double>
class FollowerController {
 public:
  explicit FollowerController(const FollowerParams<S>& p = {})
      : p_((p.validate(), p)),
        perception_(p.linking, p.max_beams, p.max_points),
        chirality_(p.modulation, p.dt),
        tracker_(p.tracker, p.robot),
        safety_(p.safety, p.dt) {}

  void reset(const Pose2<S>& pose) {
    heading_ = HeadingTracker<S>();
    heading_.reset(pose.theta);
    chirality_.reset();
    tracker_.reset(pose.theta);
  }

  /// Formation-rate step: Eqs. (16)-(18), (51)-(53). Sets the torque loop's reference.
  FollowerOutput<S> step_formation(const FollowerInput<S>& in) {
    FollowerOutput<S> o;
    o.k_chi = chirality_.k_chi();
    const LeaderState<S>& L = in.leader;
    if (!in.pose.p_W.allFinite() || !std::isfinite(in.pose.theta) || !L.pose.p_W.allFinite() ||
        !std::isfinite(L.pose.theta) || !L.v_W.allFinite() || !std::isfinite(L.omega) ||
        !std::isfinite(L.sigma)) {
      return safe(o, Status::non_finite_input);
    }
    const Status st = perception_.sense(in.scan.canonical(), in.pose);
    if (!is_ok(st)) return safe(o, st);

    const S sigma = clamp(L.sigma, p_.formation.sigma_min, S(1));
    o.p_d_W = desired_position(L.pose.p_W, L.pose.theta, sigma, p_.offset);
    o.e_p_W = o.p_d_W - in.pose.p_W;
    o.v_ff_W = feedforward_velocity(L.v_W, L.omega, L.pose.theta, sigma, p_.offset);
    const S theta_h = heading_.update(Vec2<S>(o.v_ff_W + p_.formation.k_p * o.e_p_W), in.pose.theta);
    o.field = perception_.field_at(p_.field, in.pose.p_W, theta_h);
    if (p_.strategy == Strategy::apf) {
      o.k_p_star = p_.formation.k_p;
      o.v_raw_W = raw_reference(p_.formation, o.v_ff_W, o.p_d_W, in.pose.p_W, o.k_p_star);
      o.v_safe_W = apf_velocity(o.v_raw_W, o.field.F_env_W, p_.k_apf, p_.formation.max_speed);
    } else {
      // Eq. (51) relaxes the pull *into* the obstacles; a correction that leads away from them
      // (e_p . n >= 0) keeps the full gain, otherwise a follower pressed against a wall could
      // never be pulled off it (k_p* -> 0 exactly where the correction is needed).
      o.k_p_star = o.e_p_W.dot(o.field.n_W) >= S(0) && o.field.has_obstacle()
                       ? p_.formation.k_p
                       : compliant_gain(p_.formation, o.field.F_env_W);
      o.v_raw_W = compliant_reference(p_.formation, o.v_ff_W, o.e_p_W, o.k_p_star);
      const bool chiral = p_.strategy == Strategy::imavm;
      if (chiral) {
        o.k_chi = chirality_.update(o.field.n_W, o.v_raw_W, o.field.has_obstacle());
        if (L.k_chi == 1 || L.k_chi == -1) o.k_chi = L.k_chi;  // the leader's side
      }
      o.modulation = modulation_matrix(p_.modulation, o.field, o.k_chi, o.v_raw_W,
                                       chiral ? ModulationVariant::chiral : ModulationVariant::symmetric);
      o.v_safe_W = o.modulation.M * o.v_raw_W;
    }
    o.v_safe_W = saturate_norm(o.v_safe_W, p_.formation.max_speed);
    if (p_.strategy == Strategy::imavm) {
      const auto& pts = perception_.augmented();
      o.safety = safety_.filter(o.v_safe_W, in.pose, pts.data(), pts.size(), in.robots, in.robot_count);
      o.v_safe_W = o.safety.v_W;
    }
    tracker_.set_reference(o.v_safe_W, L.pose.theta);
    o.status = o.safety.feasible ? st : worst(st, Status::blocked);
    return o;
  }

  /// Torque-rate step (ANFTSMC) with the measured pose and generalized velocity.
  TorqueOutput<S> step_torque(const Vec3<S>& q, const Vec3<S>& qdot) { return tracker_.step(q, qdot); }

  /// Link lost: brake to rest (zero velocity reference, heading held) until the next step_formation().
  void brake() { tracker_.set_reference(Vec2<S>::Zero(), std::numeric_limits<S>::quiet_NaN()); }

  /// Eq. (37), called when the leader enters ESCAPE.
  void reset_integral() { tracker_.reset_integral(); }

  const FollowerParams<S>& params() const { return p_; }
  const VelocityTracker<S>& tracker() const { return tracker_; }

 private:
  FollowerOutput<S>& safe(FollowerOutput<S>& o, Status st) {
    o.status = st;
    tracker_.set_reference(Vec2<S>::Zero(), std::numeric_limits<S>::quiet_NaN());
    return o;
  }

  FollowerParams<S> p_;
  ObstaclePerception<S> perception_;
  HeadingTracker<S> heading_{};
  ChiralitySelector<S> chirality_;
  VelocityTracker<S> tracker_;
  SafetyFilter<S> safety_;
};

}  // namespace imavm
