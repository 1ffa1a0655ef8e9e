#pragma once
/// @file damping_injection.hpp
/// Delay-adaptive damping injection, Eqs. (46)-(47): f_m = F*_env - B_inj(T_RTT) xdot_m,
/// B_inj = b_base (1 + gamma_T T_RTT) I, and an energy-based passivity controller that makes
/// Theorem 1's hypothesis P_diss >= P_active hold instead of assuming it.
///
/// Passivity controller (in the spirit of Ryu & Hannaford's observer/controller and of energy
/// tanks): per axis, a tank E_i counts the energy the feedback side (channel, predictor, injected
/// damping) has absorbed from the device, dE_i = dt (b_i xdot_i^2 - F_i xdot_i) with the post-step
/// velocity. Each step, if the tank would go negative:
///  1. the damping b_i >= B_inj is raised to the smallest value that keeps E_i >= 0 (closed form:
///     a quadratic in b_i from the device's one-step model MasterDevice::next_velocity), at most
///     b_max (what the hardware can render);
///  2. if b_max is not enough, the rendered force is scaled, F_i = kappa_i F*_i with kappa_i in
///     [0, 1] found by bisection (kappa = 0 always satisfies the tank), so the channel can never
///     return more energy than it has absorbed.
/// With every E_i >= 0 and B_m >= 0 the device's energy balance (Eqs. (64)-(68)) gives
/// int f_h . xdot >= -V(0): the operator port is passive, in discrete time too.

#include <cmath>

#include "imavm/master_device.hpp"

namespace imavm {

template <typename S = double>
struct DampingInjectionParams {
  S b_base = S(1.0);              ///< b_base of Eq. (47) [N s/m], >= 0.
  S gamma_T = S(5.0);             ///< gamma of Eq. (47) [1/s], >= 0 (B_inj doubles at a 200 ms RTT).
  bool passivity_control = true;  ///< Raise the damping above B_inj when the tank would go negative.
  S b_max = S(20.0);              ///< Upper bound of the total injected damping [N s/m], > 0.

  void validate() const {
    const char* o = "DampingInjectionParams";
    check_non_negative(o, "b_base", b_base, "N s/m");
    check_non_negative(o, "gamma_T", gamma_T, "1/s");
    check_positive(o, "b_max", b_max, "N s/m");
  }
};

/// Eq. (47): the scalar of B_inj = b_inj I.
template <typename S>
S injected_damping(const DampingInjectionParams<S>& p, S rtt) {
  return p.b_base * (S(1) + p.gamma_T * (std::isfinite(rtt) && rtt > S(0) ? rtt : S(0)));
}

template <typename S = double>
class DampingInjection {
 public:
  DampingInjection(const DampingInjectionParams<S>& p, const MasterDeviceParams<S>& m) : p_(p), m_(m) {
    p_.validate();
    m_.validate();
  }
  explicit DampingInjection(const DampingInjectionParams<S>& p = {})
      : DampingInjection(p, MasterDeviceParams<S>{}) {}

  void reset() {
    E_.setZero();
    cmd_ = Command{};
  }

  /// What to render this step (per axis): damping b [N s/m] and force F [N]. F_star: Eq. (45)'s
  /// output; xdot: device velocity; f_h: operator force (as in Eq. (45)); rtt [s]; dt [s]. Apply
  /// it with MasterDevice::step(f_h, F, b, dt).
  struct Command {
    Vec2<S> b = Vec2<S>::Zero();
    Vec2<S> F = Vec2<S>::Zero();
  };
  const Command& step(const Vec2<S>& F_star, const Vec2<S>& xdot, const Vec2<S>& f_h, S rtt, S dt) {
    const Vec2<S> F = F_star.allFinite() ? F_star : Vec2<S>::Zero();
    const Vec2<S> v = xdot.allFinite() ? xdot : Vec2<S>::Zero();
    const Vec2<S> fh = f_h.allFinite() ? f_h : Vec2<S>::Zero();
    b_inj_ = std::min(injected_damping(p_, rtt), p_.b_max);
    const S mass[2] = {m_.m_x, m_.m_y}, bm[2] = {m_.b_x, m_.b_y};
    for (int i = 0; i < 2; ++i) {
      const S mp = mass[i] + dt * bm[i];  // m'
      const S mv = mass[i] * v(i) + dt * fh(i);
      S b = b_inj_, Fi = F(i);
      if (p_.passivity_control && !(tank_after(i, b, mp, mv, Fi, dt) >= S(0))) {
        b = min_damping(i, mp, mv + dt * Fi, Fi, dt);
        if (!(tank_after(i, b, mp, mv, Fi, dt) >= S(0))) {
          S lo = S(0), hi = S(1);  // tank_after(kappa = lo) >= 0 holds
          for (int it = 0; it < 40; ++it) {
            const S mid = S(0.5) * (lo + hi);
            if (tank_after(i, b, mp, mv, mid * Fi, dt) >= S(0))
              lo = mid;
            else
              hi = mid;
          }
          Fi *= lo;
        }
      }
      cmd_.b(i) = b;
      cmd_.F(i) = Fi;
      const S v_next = (mv + dt * Fi) / (mp + dt * b);
      E_(i) += dt * (b * v_next * v_next - Fi * v_next);
    }
    return cmd_;
  }

  S b_inj() const { return b_inj_; }               ///< Last B_inj of Eq. (47) [N s/m].
  const Command& command() const { return cmd_; }  ///< Last command.
  S energy_absorbed() const { return E_.sum(); }   ///< Sum of the tanks [J], >= 0 when controlled.

 private:
  // Tank of axis i after a step with damping b and force F; mv = m xdot + dt f_h.
  S tank_after(int i, S b, S mp, S mv, S F, S dt) const {
    const S v = (mv + dt * F) / (mp + dt * b);
    return E_(i) + dt * (b * v * v - F * v);
  }
  // Smallest b >= B_inj with tank_after >= 0: q(b) = e dt^2 b^2 + (U - phi dt + 2 e m' dt) b
  // + (e m'^2 - phi m') >= 0, with e = E_i / dt, U = u^2, phi = F u.
  S min_damping(int i, S mp, S u, S F, S dt) const {
    const S e = std::max(E_(i), S(0)) / dt, U = u * u, phi = F * u;
    const S qa = e * dt * dt, qb = U - phi * dt + S(2) * e * mp * dt, qc = e * mp * mp - phi * mp;
    S b = p_.b_max;
    if (qa > S(0)) {
      const S disc = qb * qb - S(4) * qa * qc;
      if (disc >= S(0)) b = (-qb + std::sqrt(disc)) / (S(2) * qa);
    } else if (qb > S(0)) {
      b = -qc / qb;
    }
    return clamp(b, b_inj_, p_.b_max);
  }

  DampingInjectionParams<S> p_;
  MasterDeviceParams<S> m_;
  Vec2<S> E_ = Vec2<S>::Zero();
  Command cmd_{};
  S b_inj_ = S(0);
};

}  // namespace imavm
