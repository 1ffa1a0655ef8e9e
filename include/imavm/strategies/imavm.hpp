#pragma once
/// @file strategies/imavm.hpp
/// IM-AVM, the paper's framework: intent-mediated asymmetric vortex modulation over the anisotropic
/// field with virtual linking, deadlock detection and escape, arbitration, avoidance and guidance
/// haptics; the followers on the leader's side and trail; every robot behind the safety filter.

#include "imavm/strategy.hpp"

namespace imavm::strategies {

inline constexpr StrategySpec imavm{
    "imavm",
    "IM-AVM (the paper): asymmetric vortex modulation, deadlock escape, arbitration, safety filter",
    Shaping::chiral_modulation,
    HapticCue::avoid_and_guide,
    /*escape=*/true,
    /*safety_filter=*/true,
    /*team_barriers=*/true,
    /*leader_side=*/true,
    /*trail=*/true,
    /*compliant_gain=*/true,
    /*slew_limit=*/true};

}  // namespace imavm::strategies
