#pragma once
/// @file strategy.hpp
/// A shared-control strategy as the controllers see it: which of the framework's blocks it uses.
/// IM-AVM (the paper) and the baselines are each a StrategySpec in a file of their own under
/// imavm/strategies/; strategy_registry.hpp lists them, and the loader, the command lines and the
/// campaign take their names from there. A strategy built from the blocks below is a new file and
/// one registration line; the controllers branch on the blocks (Shaping, the flags), never on a
/// strategy's name.

#include <cstring>

#include "imavm/common.hpp"

namespace imavm {

/// How a robot's nominal velocity is shaped from its command before any safety filter.
enum class Shaping : int {
  chiral_modulation,     ///< Eqs. (19)-(22): the asymmetric vortex modulation, chirality from intent.
  symmetric_modulation,  ///< Eq. (22) with a symmetric M and a fixed tangent side.
  repulsion,             ///< Eq. (15) added to the command: v = v_cmd + k_apf F_env.
  none,                  ///< The command unchanged.
};

/// What the operator feels.
enum class HapticCue : int {
  avoid_and_guide,  ///< Eqs. (41)-(44): log-scaled avoidance, plus escape guidance in ESCAPE.
  raw_force,        ///< The field's force F_env of Eq. (15), saturated.
};

struct StrategySpec {
  const char* name;     ///< As scenarios, --controller and the campaign spell it.
  const char* summary;  ///< One line for --help and the docs, with its source.
  Shaping shaping;      ///< Leader and followers.
  HapticCue haptics;    ///< The leader's feedback to the master.
  bool escape;          ///< Deadlock detection (23)-(32), escape (33)-(36), arbitration (37)-(40).
  bool safety_filter;   ///< The CBF safety filter (safety_filter.hpp) on every robot's velocity.
  bool team_barriers;   ///< Every teammate's returns dropped, the robots kept apart by the
                        ///< filter's robot barriers (point 51); else the leader drops its
                        ///< followers and a follower the leader, as the published methods.
  bool leader_side;     ///< Followers take the leader's chirality (point 47).
  bool trail;           ///< Followers may hold slots along the leader's trail (point 50).
  bool compliant_gain;  ///< Followers relax the formation pull into obstacles (Eq. (51)).
  bool slew_limit;      ///< A follower's command changes by at most formation.accel_max per
                        ///< second before its safety filter (point 64).

  bool operator==(const StrategySpec& o) const { return std::strcmp(name, o.name) == 0; }
  bool operator!=(const StrategySpec& o) const { return !(*this == o); }
};

/// APF velocity: v = v_cmd + k_apf F_env (no modulation), saturated at max_speed.
template <typename S>
Vec2<S> apf_velocity(const Vec2<S>& v_cmd_W, const Vec2<S>& F_env_W, S k_apf, S max_speed) {
  return saturate_norm(Vec2<S>(v_cmd_W + k_apf * F_env_W), max_speed);
}

}  // namespace imavm
