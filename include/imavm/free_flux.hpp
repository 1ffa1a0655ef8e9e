#pragma once
/// @file free_flux.hpp
/// Maximum free-flux escape heading, Eqs. (33)-(35), and the escape velocity, Eq. (36).

#include <cmath>
#include <cstddef>

#include "imavm/scan.hpp"

namespace imavm {

template <typename S = double>
struct EscapeParams {
  S window = S(0.7);     ///< Angular width of the window 1_W of Eq. (33) [rad], (0, 2 pi].
  S r_view = S(3.0);     ///< R_view of Eq. (33) [m], > 0.
  S v_base = S(0.5);     ///< v_base of Eq. (36) [m/s], > 0.
  S eta_boost = S(1.5);  ///< eta_boost of Eq. (36), >= 1.

  void validate() const {
    const char* o = "EscapeParams";
    check_range(o, "window", window, S(0), S(2) * pi<S>(), true, false, "rad");
    check_positive(o, "r_view", r_view, "m");
    check_positive(o, "v_base", v_base, "m/s");
    check_range(o, "eta_boost", eta_boost, S(1), S(10), false, false);
  }
};

template <typename S = double>
struct FluxHeading {
  S theta_esc_W = S(0);                ///< Eq. (34), world frame [rad], wrapped to [-pi, pi).
  std::size_t k_max = 0;               ///< Beam index of the heading.
  S flux = S(0);                       ///< F_{k_max} [m].
  Vec2<S> u_esc_W = Vec2<S>::UnitX();  ///< Eq. (35).
};

/// Eqs. (33)-(35). F_k = sum over the W+1 beams centred on k of clip(r, 0, R_view). A full-circle
/// scan wraps around (the window centred on the last beam continues with the first, so an opening
/// spanning +-pi scores whole); otherwise beams outside the field of view count as 0 (unknown =
/// blocked). Among equal maxima (a plateau of openings wider than the window) the centre of the
/// longest run is taken, so the heading points at the middle of the widest deep opening.
template <typename S>
FluxHeading<S> max_flux_heading(const ScanView<S>& scan, const EscapeParams<S>& p, S robot_yaw) {
  FluxHeading<S> out;
  const std::size_t n = scan.count;
  if (n == 0) return out;
  const bool wrap = scan.is_full_circle();
  auto r_hat = [&](long i) -> S {
    if (wrap)
      i = ((i % long(n)) + long(n)) % long(n);
    else if (i < 0 || i >= long(n))
      return S(0);
    return std::min(scan.clipped(std::size_t(i)), p.r_view);
  };
  long half = static_cast<long>(std::lround(p.window / scan.angle_increment / S(2)));
  if (wrap && 2 * half + 1 > long(n)) half = (long(n) - 1) / 2;
  // sliding sum
  S F = S(0);
  for (long j = -half; j <= half; ++j) F += r_hat(j);
  S best = F;
  const S tol = S(1e-9) * (S(2 * half + 1) * p.r_view);
  // first pass: the maximum
  S Fk = F;
  for (long k = 1; k < long(n); ++k) {
    Fk += r_hat(k + half) - r_hat(k - 1 - half);
    if (Fk > best) best = Fk;
  }
  // second pass: longest run of near-maximal k (with wrap-around), take its centre
  long best_start = 0, best_len = 0, run_start = -1, run_len = 0;
  Fk = F;
  const long passes = wrap ? 2 * long(n) : long(n);
  for (long k = 0; k < passes; ++k) {
    if (k > 0) Fk += r_hat(k + half) - r_hat(k - 1 - half);
    if (Fk >= best - tol) {
      if (run_len == 0) run_start = k;
      ++run_len;
      if (run_len > best_len && run_len <= long(n)) {
        best_len = run_len;
        best_start = run_start;
      }
    } else {
      run_len = 0;
    }
  }
  const long k_mid = (best_start + (best_len - 1) / 2) % long(n);
  out.k_max = std::size_t(k_mid);
  out.flux = best;
  out.theta_esc_W = wrap_angle(scan.angle(out.k_max) + robot_yaw);
  out.u_esc_W = Vec2<S>(std::cos(out.theta_esc_W), std::sin(out.theta_esc_W));
  return out;
}

/// Eq. (36): v_esc = eta_boost v_base u_esc.
template <typename S>
Vec2<S> escape_velocity(const EscapeParams<S>& p, const Vec2<S>& u_esc) {
  return p.eta_boost * p.v_base * u_esc;
}

}  // namespace imavm
