#pragma once
/// @file teleop_mapping.hpp
/// Master-to-slave velocity mapping: dead-zone (Eq. (7)), constant Jacobian (Eq. (8)) and the
/// rate-control scaling Gamma (Eq. (11)).
///
/// Frame convention (resolves the paper's waist/shoulder wording, see docs/equations.md): the
/// master's task space uses the slave body frame, x_m = [longitudinal, lateral]. The shoulder joint
/// q1 moves the stylus forward/back and commands v_x (longitudinal, as Section 5.1 says); the waist
/// joint q0 moves it left/right and commands v_y (lateral). J_0 therefore maps q = [q0, q1] to
/// x_m = [l_2 q1, l_1 q0].

#include <Eigen/Core>
#include <cmath>

#include "imavm/common.hpp"
#include "imavm/param_schema.hpp"

namespace imavm {

template <typename S = double>
struct TeleopMappingParams {
  S l_1 = S(0.133);                ///< Waist lever arm [m] (Eq. (8)), > 0.
  S l_2 = S(0.133);                ///< Shoulder lever arm [m] (Eq. (8)), > 0.
  S dead_zone_waist = S(0.02);     ///< delta_w of Eq. (7) [rad], >= 0.
  S dead_zone_shoulder = S(0.02);  ///< delta_s of Eq. (7) [rad], >= 0.
  /// Gamma = diag(gamma_x, gamma_y) of Eq. (11) [1/s]: stylus displacement [m] to slave velocity
  /// [m/s]. 10/s maps a 5 cm deflection to 0.5 m/s. (Table 2's "gamma_x, gamma_y = 0.1" cannot be
  /// this scaling: it would cap the leader at a few mm/s; see docs/equations.md.)
  S gamma_x = S(10.0);
  S gamma_y = S(10.0);
  S max_speed = S(1.0);  ///< Saturation of |v_s| [m/s], > 0 (keeps the direction).

  template <class Self, class V>
  static void fields(Self& s, V& v) {
    using namespace bounds;
    v.number("l_1", s.l_1, "m", above(0), "waist lever arm of Eq. (8)");
    v.number("l_2", s.l_2, "m", above(0), "shoulder lever arm of Eq. (8)");
    v.number("dead_zone_waist", s.dead_zone_waist, "rad", at_least(0), "delta_w of Eq. (7)");
    v.number("dead_zone_shoulder", s.dead_zone_shoulder, "rad", at_least(0), "delta_s of Eq. (7)");
    v.number("gamma_x", s.gamma_x, "1/s", above(0),
             "Gamma of Eq. (11), x: stylus displacement to slave velocity");
    v.number("gamma_y", s.gamma_y, "1/s", above(0), "Gamma of Eq. (11), y");
    v.number("max_speed", s.max_speed, "m/s", above(0), "saturation of |v_s| (keeps the direction)");
  }
  void validate() const { validate_fields(*this, "TeleopMappingParams"); }
};

/// Eq. (7): phi(q, delta) = q - sgn(q) delta if |q| > delta, else 0.
template <typename S>
S dead_zone(S q, S delta) {
  return std::abs(q) > delta ? q - sgn(q) * delta : S(0);
}

template <typename S = double>
class TeleopMapping {
 public:
  explicit TeleopMapping(const TeleopMappingParams<S>& p = {}) : p_(p) { p_.validate(); }
  const TeleopMappingParams<S>& params() const { return p_; }

  /// Eq. (8): J_0 in the body-frame task space (see file comment).
  Mat2<S> J0() const {
    Mat2<S> J;
    J << S(0), p_.l_2, p_.l_1, S(0);
    return J;
  }

  /// Joint angles q = [q0 waist, q1 shoulder] of a stylus displacement x_m = [long, lat]: J_0^-1 x_m.
  Vec2<S> joints_of(const Vec2<S>& x_m) const { return Vec2<S>(x_m.y() / p_.l_1, x_m.x() / p_.l_2); }

  /// Eq. (7) + Eq. (11): v_s = Gamma J_0 Phi(q), saturated at max_speed. Output is the body-frame
  /// command [v_x, v_y] in m/s. A non-finite input gives zero (the safe command).
  Vec2<S> map_joints(const Vec2<S>& q, Status* status = nullptr) const {
    if (!q.allFinite()) {
      if (status) *status = Status::non_finite_input;
      return Vec2<S>::Zero();
    }
    const Vec2<S> q_eff(dead_zone(q.x(), p_.dead_zone_waist), dead_zone(q.y(), p_.dead_zone_shoulder));
    const Vec2<S> x_eff = J0() * q_eff;
    if (status) *status = Status::ok;
    return saturate_norm(Vec2<S>(p_.gamma_x * x_eff.x(), p_.gamma_y * x_eff.y()), p_.max_speed);
  }

  /// The same mapping from a stylus displacement x_m [m] (the virtual device's state).
  Vec2<S> map_task(const Vec2<S>& x_m, Status* status = nullptr) const {
    return map_joints(joints_of(x_m), status);
  }

  /// Stylus displacement whose mapped command is v_B (inverse of map_task for |v_B| <= max_speed):
  /// what an operator holding the stylus still must deflect it by to ask for v_B.
  Vec2<S> displacement_for(const Vec2<S>& v_B) const {
    const Vec2<S> x_eff(v_B.x() / p_.gamma_x, v_B.y() / p_.gamma_y);
    Vec2<S> q_eff(x_eff.y() / p_.l_1, x_eff.x() / p_.l_2);
    Vec2<S> q(q_eff.x() + sgn(q_eff.x()) * p_.dead_zone_waist,
              q_eff.y() + sgn(q_eff.y()) * p_.dead_zone_shoulder);
    return J0() * q;
  }

 private:
  TeleopMappingParams<S> p_;
};

}  // namespace imavm
