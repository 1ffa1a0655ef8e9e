#pragma once
/// @file arbitration.hpp
/// Dynamic authority arbitration, Eq. (38), and the leader reference of Eq. (39).

#include "imavm/deadlock/deadlock.hpp"
#include "imavm/param_schema.hpp"

namespace imavm {

template <typename S = double>
struct ArbitrationParams {
  S w1 = S(0.3);         ///< Weight of Omega in Eq. (38), >= 0.
  S w2 = S(0.3);         ///< Weight of lambda_stagnation, >= 0.
  S w3 = S(0.4);         ///< Weight of lambda_conflict, >= 0. w1 + w2 + w3 must be 1 so alpha <= 1.
  S tau_alpha = S(0.4);  ///< Time constant of S_smooth, the first-order filter of Eq. (38) [s], >= 0.
  S k_alpha = S(0.5);    ///< k_alpha of Eq. (39), in [0, 1): at alpha = 1 the operator keeps
                         ///< (1 - k_alpha) of the vortex velocity.

  template <class Self, class V>
  static void fields(Self& s, V& v) {
    using namespace bounds;
    v.number("w1", s.w1, "", at_least(0), "weight of Omega in Eq. (38)");
    v.number("w2", s.w2, "", at_least(0), "weight of lambda_stagnation in Eq. (38)");
    v.number("w3", s.w3, "", at_least(0), "weight of lambda_conflict in Eq. (38)");
    v.number("tau_alpha", s.tau_alpha, "s", at_least(0),
             "time constant of S_smooth, the first-order filter of Eq. (38)");
    v.number("k_alpha", s.k_alpha, "", right_open(0, 1),
             "k_alpha of Eq. (39): at alpha = 1 the operator keeps 1 - k_alpha of the vortex velocity");
    v.require(std::abs(s.w1 + s.w2 + s.w3 - 1) <= 1e-6, "w3",
              "w1 + w2 + w3 = 1 (the weights of Eq. (38) sum to one)");
  }
  void validate() const { validate_fields(*this, "ArbitrationParams"); }
};

/// Eq. (38): alpha = S_smooth(w1 Omega + w2 lambda_stag + w3 lambda_conf); in ESCAPE alpha is held
/// at 1 (Section 3.4) and the filter restarts from 1 when ASSIST resumes.
template <typename S = double>
class Arbitrator {
 public:
  explicit Arbitrator(const ArbitrationParams<S>& p = {}) : p_(p) { p_.validate(); }
  void reset() { alpha_ = S(0); }

  S update(S omega, S lambda_stag, S lambda_conf, Mode mode, S dt) {
    if (mode == Mode::escape) return alpha_ = S(1);
    const S raw = clamp(p_.w1 * omega + p_.w2 * lambda_stag + p_.w3 * lambda_conf, S(0), S(1));
    if (!std::isfinite(raw)) return alpha_;
    const S k = p_.tau_alpha > S(0) ? dt / (p_.tau_alpha + dt) : S(1);
    alpha_ += k * (raw - alpha_);
    return alpha_;
  }
  S alpha() const { return alpha_; }

  /// Eq. (39): v_L = (1 - k_alpha alpha) v_vortex in ASSIST, v_esc in ESCAPE.
  Vec2<S> reference(Mode mode, const Vec2<S>& v_vortex, const Vec2<S>& v_esc) const {
    return mode == Mode::escape ? v_esc : Vec2<S>((S(1) - p_.k_alpha * alpha_) * v_vortex);
  }

 private:
  ArbitrationParams<S> p_;
  S alpha_ = S(0);
};

}  // namespace imavm
