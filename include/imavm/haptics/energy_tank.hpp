#pragma once
/// @file energy_tank.hpp
/// The passivity_layer stage's default layer (master; damping.passivity_control: energy_tank): a
/// predictive energy tank per axis that makes Theorem 1's hypothesis P_diss >= P_active hold
/// instead of assuming it (in the spirit of Ryu & Hannaford's observer/controller and of energy
/// tanks).
///
/// The tank E_i counts the energy the feedback side (channel, predictor, injected damping) has
/// absorbed from the device, dE_i = dt (b_i xdot_i^2 - F_i xdot_i) with the post-step velocity.
/// Each step, if the tank would go negative:
///  1. the damping b_i >= B_inj is raised to the smallest value that keeps E_i >= 0 (closed form:
///     the larger root of a quadratic in b_i from the device's one-step model
///     MasterDevice::next_velocity, in the form without cancellation, stepped up by a few ulps
///     when it rounds below), at most b_max (what the hardware can render);
///  2. if b_max is not enough, the rendered force is scaled, F_i = kappa_i F*_i with kappa_i in
///     [0, 1] found by bisection (kappa = 0 always satisfies the tank), so the channel can never
///     return more energy than it has absorbed.
/// With every E_i >= 0 and B_m >= 0 the device's energy balance (Eqs. (64)-(68)) gives
/// int f_h . xdot >= -V(0): the operator port is passive, in discrete time too.
///
/// Why: the Smith predictor with Eq. (47)'s damping alone is not passive under delay (the
/// predicted force of a delayed stiff wall returns energy to the hand; tests/smith_predictor_test.cpp,
/// Passivity.ObserverDetectsTheViolationWithoutDampingInjection). What it buys, measured by
/// leaving it out: docs/stages.md (passive runs, transparency). No allocation, no exceptions.

#include <cmath>

#include "imavm/common.hpp"

namespace imavm {

template <typename S = double>
class EnergyTank {
 public:
  void reset() { E_.setZero(); }

  /// Axis i of one step of a device of mass m and own damping b_m (counted as dissipation when
  /// `credit`), at velocity v under the hand's force f_h, for dt. On entry b (>= B_inj) and F are
  /// what Eqs. (46)-(47) would render; with `enforce` they are changed, minimally, so that the tank
  /// stays >= 0 (raise b up to b_max, then scale F); the step is then booked.
  void render(int i, S m, S b_m, bool credit, S v, S f_h, S dt, S b_max, bool enforce, S& b, S& F) {
    // the tank counts the damping c = b + credit, credit the device's own B_m when it is credited
    const S cr = credit ? b_m : S(0);
    const S mp = m + dt * (b_m - cr);  // m' (the part of m + dt B_m not in c)
    const S mv = m * v + dt * f_h;
    const S b_inj = b;
    if (enforce && !(after(i, b + cr, mp, mv, F, dt) >= S(0))) {
      b = min_damping(i, mp, mv + dt * F, F, dt, b_inj + cr, b_max + cr) - cr;
      // the root is exact up to round-off: step it up by a few ulps rather than scale the force
      for (int k = 0; k < 8 && b < b_max && !(after(i, b + cr, mp, mv, F, dt) >= S(0)); ++k)
        b = std::min(b_max, b + (std::abs(b) + S(1)) * S(1e-14) * S(1 << (2 * k)));
      if (!(after(i, b + cr, mp, mv, F, dt) >= S(0))) {
        S lo = S(0), hi = S(1);  // after(kappa = lo) >= 0 holds
        for (int it = 0; it < 40; ++it) {
          const S mid = S(0.5) * (lo + hi);
          if (after(i, b + cr, mp, mv, mid * F, dt) >= S(0))
            lo = mid;
          else
            hi = mid;
        }
        F *= lo;
      }
    }
    const S v_next = (mv + dt * F) / (mp + dt * (b + cr));
    book(i, b + cr, v_next, F, dt);
  }

  /// Books a step rendered otherwise: counted damping c, post-step velocity v_next, force F.
  void book(int i, S c, S v_next, S F, S dt) { E_(i) += dt * (c * v_next * v_next - F * v_next); }

  /// The tank of each axis [J]: >= 0 while every step is rendered with `enforce`.
  const Vec2<S>& level() const { return E_; }

 private:
  // Tank of axis i after a step with counted damping b and force F; mv = m xdot + dt f_h, mp the
  // rest of the step's denominator.
  S after(int i, S b, S mp, S mv, S F, S dt) const {
    const S v = (mv + dt * F) / (mp + dt * b);
    return E_(i) + dt * (b * v * v - F * v);
  }
  // Smallest b in [lo, hi] with after() >= 0: q(b) = e dt^2 b^2 + (U - phi dt + 2 e m' dt) b
  // + (e m'^2 - phi m') >= 0, with e = E_i / dt, U = u^2, phi = F u.
  S min_damping(int i, S mp, S u, S F, S dt, S lo, S hi) const {
    const S e = std::max(E_(i), S(0)) / dt, U = u * u, phi = F * u;
    const S qa = e * dt * dt, qb = U - phi * dt + S(2) * e * mp * dt, qc = e * mp * mp - phi * mp;
    S b = hi;
    if (qa > S(0)) {
      const S disc = qb * qb - S(4) * qa * qc;
      if (disc >= S(0)) {
        // the larger root, in the form without cancellation (qa is tiny next to qb: e dt^2)
        const S r = std::sqrt(disc);
        b = qb >= S(0) ? (qb + r > S(0) ? S(-2) * qc / (qb + r) : S(0)) : (-qb + r) / (S(2) * qa);
      }
    } else if (qb > S(0)) {
      b = -qc / qb;
    }
    return clamp(b, lo, hi);
  }

  Vec2<S> E_ = Vec2<S>::Zero();
};

}  // namespace imavm
