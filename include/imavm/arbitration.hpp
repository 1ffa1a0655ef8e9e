#pragma once
/// @file arbitration.hpp
/// Dynamic authority arbitration, Eq. (38), and the leader reference of Eq. (39).

#include "imavm/deadlock.hpp"

namespace imavm {

template <typename S = double>
struct ArbitrationParams {
  S w1 = S(0.3);         ///< Weight of Omega in Eq. (38), >= 0.
  S w2 = S(0.3);         ///< Weight of lambda_stagnation, >= 0.
  S w3 = S(0.4);         ///< Weight of lambda_conflict, >= 0. w1 + w2 + w3 must be 1 so alpha <= 1.
  S tau_alpha = S(0.4);  ///< Time constant of S_smooth, the first-order filter of Eq. (38) [s], >= 0.
  S k_alpha = S(0.5);    ///< k_alpha of Eq. (39), in [0, 1): at alpha = 1 the operator keeps
                         ///< (1 - k_alpha) of the vortex velocity.

  void validate() const {
    const char* o = "ArbitrationParams";
    check_non_negative(o, "w1", w1);
    check_non_negative(o, "w2", w2);
    check_non_negative(o, "w3", w3);
    if (std::abs(w1 + w2 + w3 - S(1)) > S(1e-6))
      throw Error("ArbitrationParams.w1 + w2 + w3 = " + detail::to_str(w1 + w2 + w3) +
                  " is out of range: allowed 1 (the weights of Eq. (38) must sum to one)");
    check_non_negative(o, "tau_alpha", tau_alpha, "s");
    check_range(o, "k_alpha", k_alpha, S(0), S(1), false, true);
  }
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
