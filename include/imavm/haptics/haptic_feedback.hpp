#pragma once
/// @file haptic_feedback.hpp
/// Haptic feedback rendered to the operator: global-to-body transform (Eq. (40)), log-scaled
/// avoidance force (Eq. (41)), escape guidance force (Eq. (42)), output low-pass (Eq. (43)) and
/// saturation (Eq. (44)). Forces are in the body frame B, i.e. the master's task frame
/// (x forward, y left).

#include <cmath>

#include "imavm/deadlock/deadlock.hpp"
#include "imavm/param_schema.hpp"

namespace imavm {

template <typename S = double>
struct HapticFeedbackParams {
  S K_h = S(1.0);       ///< K_h of Eq. (41) (Table 1) [N], >= 0.
  S k_guide = S(0.25);  ///< k_guide of Eq. (42) (Table 1) [N], >= 0.
  S lambda = S(0.3);    ///< lambda of Eq. (43) per control step, in (0, 1].
  S F_max = S(2.0);     ///< F_max of Eq. (44) [N], > 0.

  template <class Self, class V>
  static void fields(Self& s, V& v) {
    using namespace bounds;
    v.number("K_h", s.K_h, "N", at_least(0), "K_h of Eq. (41) (Table 1)");
    v.number("k_guide", s.k_guide, "N", at_least(0), "k_guide of Eq. (42) (Table 1)");
    v.number("lambda", s.lambda, "", left_open(0, 1), "lambda of Eq. (43) per control step");
    v.number("F_max", s.F_max, "N", above(0), "F_max of Eq. (44)");
  }
  void validate() const { validate_fields(*this, "HapticFeedbackParams"); }
};

/// Eq. (40): F_B = R_G^B(theta) F_W = R(theta)^T F_W.
template <typename S>
Vec2<S> world_to_body(const nd<Vec2<S>>& F_W, S theta) {
  return rotation(theta).transpose() * F_W;
}

/// Eq. (41): F_avoid = K_h ln(1 + |F_env|) n_env, n_env = F_env / |F_env| (zero when F_env = 0).
template <typename S>
Vec2<S> avoidance_force(const nd<Vec2<S>>& F_env, S K_h) {
  const S m = F_env.norm();
  if (!(m > S(0))) return Vec2<S>::Zero();
  return K_h * std::log1p(m) * (F_env / m);
}

/// Eq. (42): F_guide = k_guide v_esc / |v_esc| (zero when v_esc = 0).
template <typename S>
Vec2<S> guidance_force(const nd<Vec2<S>>& v_esc, S k_guide) {
  const S m = v_esc.norm();
  if (!(m > S(0))) return Vec2<S>::Zero();
  return k_guide * (v_esc / m);
}

/// What one control step renders.
template <typename S = double>
struct HapticOutput {
  Vec2<S> F_avoid_B = Vec2<S>::Zero();  ///< Eq. (41) (zero in ESCAPE: the channel is blocked).
  Vec2<S> F_guide_B = Vec2<S>::Zero();  ///< Eq. (42) (zero in ASSIST).
  Vec2<S> F_final_B = Vec2<S>::Zero();  ///< Eqs. (43)-(44), what is sent to the master.
  /// Eq. (43)'s input, the force the low-pass is converging to (F_avoid + F_guide): sent with
  /// F_final so that the master's predictor can lead it along the filter (“The master leads the received
  /// force”).
  Vec2<S> F_target_B = Vec2<S>::Zero();
};

/// Eqs. (40)-(44) as one stateful stage at the leader's control rate.
template <typename S = double>
class HapticFeedback {
 public:
  explicit HapticFeedback(const HapticFeedbackParams<S>& p = {}) : p_(p) { p_.validate(); }
  void reset() { F_out_.setZero(); }

  /// F_env_W: Eq. (15) at the leader; v_esc_W: Eq. (36); theta: leader yaw.
  HapticOutput<S> update(Mode mode, const Vec2<S>& F_env_W, const Vec2<S>& v_esc_W, S theta) {
    HapticOutput<S> o;
    if (mode == Mode::escape) {
      o.F_guide_B = guidance_force(world_to_body(v_esc_W, theta), p_.k_guide);
    } else {
      o.F_avoid_B = avoidance_force(world_to_body(F_env_W, theta), p_.K_h);
    }
    const Vec2<S> target = o.F_avoid_B + o.F_guide_B;
    o.F_target_B = target;
    if (target.allFinite()) F_out_ = (S(1) - p_.lambda) * F_out_ + p_.lambda * target;
    o.F_final_B = saturate_norm(F_out_, p_.F_max);
    return o;
  }
  /// Conventional APF haptics for the baseline: the raw repulsion in body frame, low-passed and
  /// saturated the same way (what Section 3.5 criticises).
  HapticOutput<S> update_raw(const Vec2<S>& F_env_W, S theta) {
    HapticOutput<S> o;
    o.F_avoid_B = p_.K_h * world_to_body(F_env_W, theta);
    o.F_target_B = o.F_avoid_B;
    if (o.F_avoid_B.allFinite()) F_out_ = (S(1) - p_.lambda) * F_out_ + p_.lambda * o.F_avoid_B;
    o.F_final_B = saturate_norm(F_out_, p_.F_max);
    return o;
  }

 private:
  HapticFeedbackParams<S> p_;
  Vec2<S> F_out_ = Vec2<S>::Zero();
};

}  // namespace imavm
