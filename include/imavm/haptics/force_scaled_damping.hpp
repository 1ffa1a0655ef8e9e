#pragma once
/// @file force_scaled_damping.hpp
/// The force_scaled_damping stage (master; the paper is silent): the delay term of Eq. (47) in
/// proportion to the force rendered, B_inj = b_base (1 + gamma_T T_RTT min(1, |F*| / force_scale)).
///
/// Why: with no force to render the delayed channel returns no energy, so Eq. (47)'s delay-scaled
/// damping only brakes the hand in free space, more the longer the round trip. b_base still fills
/// the energy tank, and the tank keeps the port passive whatever B_inj is (docs/equations.md, “The
/// delay term of Eq. (47) in proportion to the force”). The default force_scale, 2 N (the
/// saturation F_max of Eq. (44)), is the one imavm_bench_haptic picks. Without the stage
/// (force_scale = 0) Eq. (47) is as printed.
///
/// What it buys, measured by leaving it out: docs/stages.md (transparency error). No allocation,
/// no exceptions.

#include <algorithm>
#include <cmath>

namespace imavm {

/// The share of Eq. (47)'s delay term rendered with the force |F*| = `force` [N]: min(1, |F*| /
/// force_scale), in [0, 1]; 1 (the term as printed) when force_scale is 0 or the force is not
/// finite.
template <typename S>
S delay_share(S force, S force_scale) {
  if (!(force_scale > S(0))) return S(1);
  return std::isfinite(force) ? std::min(S(1), force / force_scale) : S(1);
}

}  // namespace imavm
