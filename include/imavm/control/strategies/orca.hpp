#pragma once
/// @file strategies/orca.hpp
/// A velocity-obstacle baseline: optimal reciprocal collision avoidance (van den Berg, Guy, Lin and
/// Manocha, "Reciprocal n-body collision avoidance", ISRR 2009), the standard method for agents
/// among moving obstacles. Each robot's command (the operator's for the leader, the formation's
/// proportional reference for a follower) goes into ORCA over its own scan
/// (velocity_obstacles.hpp): the nearest point per sector at rest, the obstacle tracker's moving
/// tracks at their estimated velocities, and the teammates reciprocally. No modulation, no
/// escape, no trail, no barrier filter; the operator feels the raw field force.

#include "imavm/control/strategy.hpp"

namespace imavm::strategies {

inline constexpr StrategySpec orca{"orca",
                                   "ORCA (van den Berg et al. 2009): the command within every obstacle's "
                                   "velocity-obstacle half-plane, walkers at their tracked velocities, "
                                   "raw force haptics",
                                   Shaping::velocity_obstacles,
                                   HapticCue::raw_force,
                                   /*escape=*/false,
                                   /*compliant_gain=*/false,
                                   StageSet()
                                       .with(Stage::team_filter)
                                       .with(Stage::pocket_closing)
                                       .with(Stage::force_lead)
                                       .with(Stage::passivity_layer)
                                       .with(Stage::force_scaled_damping)
                                       .with(Stage::bounded_integral)};

}  // namespace imavm::strategies
