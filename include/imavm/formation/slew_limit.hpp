#pragma once
/// @file slew_limit.hpp
/// The slew_limit stage (docs/stages.md): a follower's velocity reference changes by at most
/// formation.accel_max per second, the change from the last reference saturated in norm,
///
///   v = v_last + sat(v_safe - v_last, accel_max dt),
///
/// between the modulation (53) and the safety filter, so the filter always sees (and the torque
/// loop always tracks) a reference the chassis can follow. Without it, a step in Eq. (53)'s output
/// (a slot moved round a corner, a trail point changed) asks for an acceleration the wheels cannot
/// give, and the robot lags the very reference its barrier was checked for. What it buys, measured
/// by leaving it out on held-out worlds: clearance in large formations (docs/stages.md).

#include "imavm/common.hpp"

namespace imavm {

/// v_last + sat(v - v_last, accel_max dt): the reference v reached from v_last at no more than
/// accel_max [m/s^2] over dt [s].
template <typename S>
Vec2<S> slew_limited(const Vec2<S>& v_last, const Vec2<S>& v, S accel_max, S dt) {
  return v_last + saturate_norm(Vec2<S>(v - v_last), accel_max * dt);
}

}  // namespace imavm
