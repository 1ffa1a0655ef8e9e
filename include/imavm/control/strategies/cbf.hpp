#pragma once
/// @file strategies/cbf.hpp
/// A control-barrier-function safety filter over the LiDAR points, the standard minimally invasive
/// shared-control baseline (Ames et al., "Control barrier functions: theory and applications",
/// ECC 2019; for teleoperation, Xu & Sreenath, "Safe teleoperation of dynamic UAVs through control
/// barrier functions", ICRA 2018): each robot's command (the operator's for the leader, the
/// formation's proportional reference for a follower) goes unchanged into the CBF-QP of
/// safety_filter.hpp, which returns the closest velocity that keeps every point outside the
/// margin. No modulation, no escape, no trail; the operator feels the raw field force, and the
/// robots are kept apart by the filter's robot barriers.

#include "imavm/control/strategy.hpp"

namespace imavm::strategies {

inline constexpr StrategySpec cbf{"cbf",
                                  "CBF-QP safety filter (Ames et al. 2019): the command through the barrier "
                                  "filter over the LiDAR points, raw force haptics",
                                  Shaping::none,
                                  HapticCue::raw_force,
                                  /*escape=*/false,
                                  /*compliant_gain=*/false,
                                  StageSet()
                                      .with(Stage::safety_filter)
                                      .with(Stage::team_filter)
                                      .with(Stage::pocket_closing)
                                      .with(Stage::force_lead)
                                      .with(Stage::passivity_layer)
                                      .with(Stage::force_scaled_damping)
                                      .with(Stage::bounded_integral)};

}  // namespace imavm::strategies
