#pragma once
/// @file velocity_tracker.hpp
/// The torque loop shared by the leader and the followers: a velocity reference arriving at the
/// formation rate is smoothed and differentiated by the TD, tracked by the ANFTSMC
/// (Eqs. (54)-(59)), and turned into wheel torques (minimum-norm inverse of tau_B = H^T tau_w / r,
/// scaled uniformly to the wheel torque limit so the force direction is kept).
///
/// Rate: the torque loop runs at the physics rate (1 kHz by default); the paper does not give it.
/// At 1 kHz the TD resolves the 20 Hz reference steps into bounded accelerations and the
/// boundary-layer dynamics (gain (delta^ + eta) / Phi) are far below the Nyquist limit.

#include "imavm/param_schema.hpp"
#include "imavm/tracking/anftsmc.hpp"
#include "imavm/tracking/tracking_differentiator.hpp"

namespace imavm {

template <typename S = double>
struct VelocityTrackerParams {
  AnftsmcParams<S> anftsmc{};
  TrackingDifferentiatorParams<S> td{};
  S k_yaw = S(2.0);  ///< Yaw hold gain: omega_ref = k_yaw wrap(theta_ref - theta) [1/s], >= 0.
  S dt = S(0.001);   ///< Torque loop period [s], > 0.

  /// The leaves of this block (anftsmc and td declare their own).
  template <class Self, class V>
  static void fields(Self& s, V& v) {
    using namespace bounds;
    v.number("k_yaw", s.k_yaw, "1/s", at_least(0),
             "yaw hold gain: omega_ref = k_yaw wrap(theta_ref - theta)");
    v.internal("dt", s.dt, "s", above(0), "torque loop period, from rates.physics");
  }
  void validate() const {
    anftsmc.validate();
    td.validate();
    validate_fields(*this, "VelocityTrackerParams");
  }
};

template <typename S = double>
struct TorqueOutput {
  Status status = Status::ok;
  Vec3<S> tau_W = Vec3<S>::Zero();       ///< Generalized force in W [N, N, N m].
  Vec4<S> tau_wheels = Vec4<S>::Zero();  ///< Wheel torques [N m] after saturation.
  S saturation_scale = S(1);             ///< Uniform wheel torque scale in (0, 1].
  Vec3<S> v_ref = Vec3<S>::Zero();       ///< TD-smoothed reference.
  Vec3<S> e = Vec3<S>::Zero();           ///< Velocity error of Eq. (54).
};

template <typename S = double>
class VelocityTracker {
 public:
  VelocityTracker(const VelocityTrackerParams<S>& p, const MecanumParams<S>& robot)
      : p_(p), robot_(robot), model_(robot), smc_(p.anftsmc, model_), td_(p.td, p.dt) {
    p_.validate();
  }

  /// Restarts at rest with yaw reference theta_ref.
  void reset(S theta_ref, const Vec3<S>& qdot0 = Vec3<S>::Zero()) {
    smc_.reset();
    td_.reset(qdot0);
    theta_ref_ = theta_ref;
    v_ref_raw_.setZero();
  }
  /// New planar velocity reference (W) from the formation loop, and the yaw to hold.
  void set_reference(const Vec2<S>& v_W, S theta_ref) {
    if (v_W.allFinite()) v_ref_raw_ = v_W;
    if (std::isfinite(theta_ref)) theta_ref_ = theta_ref;
  }
  /// The planar velocity reference (W) last set.
  const Vec2<S>& reference() const { return v_ref_raw_; }
  /// Eq. (37).
  void reset_integral() { smc_.reset_integral(); }

  /// One torque-loop step with the measured pose q and velocity qdot (W).
  TorqueOutput<S> step(const Vec3<S>& q, const Vec3<S>& qdot) {
    TorqueOutput<S> o;
    if (!q.allFinite() || !qdot.allFinite()) {
      o.status = Status::non_finite_input;
      return o;
    }
    const Vec3<S> ref(v_ref_raw_.x(), v_ref_raw_.y(), p_.k_yaw * wrap_angle(theta_ref_ - q(2)));
    td_.update(ref);
    o.v_ref = td_.value();
    o.e = qdot - o.v_ref;
    o.tau_W = smc_.step(q, qdot, td_.value(), td_.derivative(), p_.dt, &o.status);
    const Vec3<S> tau_B = rotation3(q(2)).transpose() * o.tau_W;
    o.tau_wheels = wheel_torques(robot_, tau_B);
    o.saturation_scale = saturate_wheels(o.tau_wheels, robot_.max_wheel_torque);
    return o;
  }

  const Anftsmc<S>& smc() const { return smc_; }
  const MecanumParams<S>& robot() const { return robot_; }
  const VelocityTrackerParams<S>& params() const { return p_; }

 private:
  VelocityTrackerParams<S> p_;
  MecanumParams<S> robot_;
  MecanumDynamics<S> model_;
  Anftsmc<S> smc_;
  TrackingDifferentiator<3, S> td_;
  Vec2<S> v_ref_raw_ = Vec2<S>::Zero();
  S theta_ref_ = S(0);
};

}  // namespace imavm
