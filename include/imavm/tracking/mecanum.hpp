#pragma once
/// @file mecanum.hpp
/// Mecanum platform: kinematics (Eqs. (1)-(4)), wheel limits and the planar dynamic model
/// (Eqs. (5)-(6)).
///
/// Frames: W is the world (inertial) frame, B the body frame (x forward, y left, z up).
/// q = [x, y, theta] in W; v_B = [v_x, v_y, omega] in B; qdot = R(theta) v_B (Eq. (1)).
///
/// The dynamic model is written in world coordinates. For a platform whose centre of mass lies at
/// its geometric centre with equal mass along x and y, M = diag(m, m, I_z) is constant in W and the
/// Coriolis matrix C of Eq. (5) vanishes in W (it reappears as m*omega*S in body coordinates); the
/// viscous damping D_b acts along the body axes, so D_W = R D_b R^T. Eq. (5) becomes
///   M qddot + D_W qdot + tau_d = tau_W.

#include <Eigen/Core>
#include <cmath>
#include <limits>

#include "imavm/common.hpp"
#include "imavm/param_schema.hpp"

namespace imavm {

/// Geometry and inertia of one Mecanum robot.
template <typename S = double>
struct MecanumParams {
  S wheel_radius = S(0.05);      ///< r [m], > 0.
  S l_x = S(0.20);               ///< Half wheelbase [m] (Eq. (4)), > 0.
  S l_y = S(0.17);               ///< Half track width [m] (Eq. (4)), > 0.
  S mass = S(12.0);              ///< m [kg], > 0.
  S inertia_z = S(0.35);         ///< I_z [kg m^2], > 0.
  S damping_lin = S(2.0);        ///< Viscous damping along the body x and y axes [N s/m], >= 0.
  S damping_yaw = S(0.2);        ///< Viscous yaw damping [N m s/rad], >= 0.
  S max_wheel_speed = S(30.0);   ///< Wheel speed limit [rad/s], > 0.
  S max_wheel_torque = S(3.0);   ///< Wheel torque limit [N m], > 0.
  S footprint_radius = S(0.30);  ///< Radius of the circle enclosing the chassis [m], > 0.

  template <class Self, class V>
  static void fields(Self& s, V& v) {
    using namespace bounds;
    v.number("wheel_radius", s.wheel_radius, "m", above(0), "wheel radius r of Eq. (4)");
    v.number("l_x", s.l_x, "m", above(0), "half wheelbase of Eq. (4)");
    v.number("l_y", s.l_y, "m", above(0), "half track width of Eq. (4)");
    v.number("mass", s.mass, "kg", above(0), "mass m of Eq. (5)");
    v.number("inertia_z", s.inertia_z, "kg m^2", above(0), "yaw inertia I_z of Eq. (5)");
    v.number("damping_lin", s.damping_lin, "N s/m", at_least(0),
             "viscous damping along the body x and y axes");
    v.number("damping_yaw", s.damping_yaw, "N m s/rad", at_least(0), "viscous yaw damping");
    v.number("max_wheel_speed", s.max_wheel_speed, "rad/s", above(0), "wheel speed limit");
    v.number("max_wheel_torque", s.max_wheel_torque, "N m", above(0), "wheel torque limit");
    v.number("footprint_radius", s.footprint_radius, "m", above(0),
             "radius of the circle enclosing the chassis");
  }
  void validate() const { validate_fields(*this, "MecanumParams"); }
};

/// Eq. (2): R(theta), the full 3x3 rotation from body velocities to world rates.
template <typename S>
Mat3<S> rotation3(S theta) {
  Mat3<S> R = Mat3<S>::Identity();
  R.template topLeftCorner<2, 2>() = rotation(theta);
  return R;
}

/// Eq. (4): inverse Jacobian H (4x3). Wheel order: front-left, front-right, rear-left, rear-right.
template <typename S>
Eigen::Matrix<S, 4, 3> mecanum_H(const MecanumParams<S>& p) {
  const S L = p.l_x + p.l_y;
  Eigen::Matrix<S, 4, 3> H;
  H << S(1), S(-1), -L,  //
      S(1), S(1), L,     //
      S(1), S(1), -L,    //
      S(1), S(-1), L;
  return H;
}

/// Eq. (3): wheel speeds [rad/s] from the body velocity v_B = [v_x, v_y, omega].
template <typename S>
Vec4<S> wheel_speeds(const MecanumParams<S>& p, const Vec3<S>& v_B) {
  return mecanum_H(p) * v_B / p.wheel_radius;
}

/// Least-squares forward map of Eq. (3): v_B = r (H^T H)^-1 H^T omega. With H^T H =
/// diag(4, 4, 4 (l_x + l_y)^2) this is exact for wheel speeds in the range of H and the
/// least-squares body velocity otherwise (wheel slip).
template <typename S>
Vec3<S> body_velocity(const MecanumParams<S>& p, const Vec4<S>& omega) {
  const S L = p.l_x + p.l_y;
  const Vec3<S> Ht_w = mecanum_H(p).transpose() * omega;
  return p.wheel_radius * Vec3<S>(Ht_w(0) / S(4), Ht_w(1) / S(4), Ht_w(2) / (S(4) * L * L));
}

/// Body generalized force [F_x, F_y, M_z] produced by wheel torques: by virtual power,
/// tau_B = H^T tau_w / r.
template <typename S>
Vec3<S> body_force(const MecanumParams<S>& p, const Vec4<S>& tau_w) {
  return mecanum_H(p).transpose() * tau_w / p.wheel_radius;
}

/// Minimum-norm wheel torques producing the body force tau_B: tau_w = r H (H^T H)^-1 tau_B.
template <typename S>
Vec4<S> wheel_torques(const MecanumParams<S>& p, const Vec3<S>& tau_B) {
  const S L = p.l_x + p.l_y;
  const Vec3<S> scaled(tau_B(0) / S(4), tau_B(1) / S(4), tau_B(2) / (S(4) * L * L));
  return p.wheel_radius * (mecanum_H(p) * scaled);
}

/// Scales a wheel vector uniformly so that no entry exceeds `limit` in magnitude: the direction of
/// the resulting body motion is kept (a per-wheel clip would bend it). Returns the scale in (0, 1].
template <typename S>
S saturate_wheels(Vec4<S>& w, S limit) {
  const S m = w.cwiseAbs().maxCoeff();
  if (!(m > limit)) return S(1);
  const S k = limit / m;
  w *= k;
  return k;
}

/// Dynamic model of Eq. (5) in world coordinates (see the file comment).
template <typename S = double>
class MecanumDynamics {
 public:
  explicit MecanumDynamics(const MecanumParams<S>& p = {}) : p_(p) { p_.validate(); }

  const MecanumParams<S>& params() const { return p_; }

  /// M of Eq. (5): diag(m, m, I_z).
  Mat3<S> M() const { return Vec3<S>(p_.mass, p_.mass, p_.inertia_z).asDiagonal(); }

  /// C(q, qdot) of Eq. (5) in world coordinates: zero for this platform (see file comment).
  Mat3<S> C(const Vec3<S>& /*q*/, const Vec3<S>& /*qdot*/) const { return Mat3<S>::Zero(); }

  /// D of Eq. (5) in world coordinates: R(theta) diag(d, d, d_yaw) R(theta)^T.
  Mat3<S> D(S theta) const {
    const Mat3<S> R = rotation3(theta);
    const Vec3<S> d(p_.damping_lin, p_.damping_lin, p_.damping_yaw);
    return R * d.asDiagonal() * R.transpose();
  }

  /// Eq. (6): qddot = M^-1 (tau - C qdot - D qdot) - M^-1 tau_d.
  Vec3<S> acceleration(const Vec3<S>& q, const Vec3<S>& qdot, const Vec3<S>& tau_W,
                       const Vec3<S>& tau_d_W) const {
    const Vec3<S> rhs = tau_W - C(q, qdot) * qdot - D(q(2)) * qdot - tau_d_W;
    return Vec3<S>(rhs(0) / p_.mass, rhs(1) / p_.mass, rhs(2) / p_.inertia_z);
  }

 private:
  MecanumParams<S> p_;
};

}  // namespace imavm
