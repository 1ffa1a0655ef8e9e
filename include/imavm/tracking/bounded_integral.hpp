#pragma once
/// @file bounded_integral.hpp
/// The bounded_integral stage (torque loops; the paper is silent): each component of the integral
/// of Eq. (56) is held within +-integral_max by conditional integration, a component at its bound
/// stopping while its integrand points outwards.
///
/// Why: a robot held back (by the safety filter's neighbour barrier, by a teammate it touches)
/// winds the integral of (56) up, metres per second of it, and pays it back on release by running
/// faster than its reference. With the bound the overshoot after a release is at most |s| just
/// after it plus sqrt(2) integral_max (tests/bounded_integral_test.cpp).
///
/// What it keeps of the proof (docs/equations.md, “The ANFTSMC's integral is bounded”): Eq. (57)
/// is kept as printed, so on a held axis k, M sdot_k = tau_rob,k - tau_d,k - M_k w_k with w_k =
/// c1 e_k + c2 sig(e)^rho_k. Held, w_k, e_k and s_k = e_k +- integral_max share one sign, so
/// s_k M_k w_k >= 0 and dV/dt <= s^T (tau_rob - tau_d): the reaching argument of (76)-(80) holds
/// as an inequality (M is diagonal). On the surface s = 0 no component is held (there e =
/// -integral, and w, of the sign of e, points inwards), so (84) is unchanged.
///
/// What it buys, measured by leaving it out: docs/stages.md (contacts in large formations).

#include "imavm/common.hpp"

namespace imavm {

/// One Euler step of the integral of Eq. (56), each component held within [-bound, bound]:
/// integral_k <- clamp(integral_k + dt w_k, -bound, bound). With an infinite (or the largest
/// finite) bound this is the plain integral of (56). No allocation, no exceptions.
template <typename S>
void integrate_bounded(Vec3<S>& integral, const Vec3<S>& w, S dt, S bound) {
  for (int k = 0; k < 3; ++k) integral(k) = clamp(integral(k) + dt * w(k), -bound, bound);
}

}  // namespace imavm
