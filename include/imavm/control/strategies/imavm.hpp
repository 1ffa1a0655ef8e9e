#pragma once
/// @file strategies/imavm.hpp
/// The full system: the paper's pipeline (strategies/paper.hpp) with every stage of kStages
/// inserted (docs/stages.md: what each one buys).

#include "imavm/control/strategy.hpp"

namespace imavm::strategies {

inline constexpr StrategySpec imavm{
    "imavm",
    "the full system: the paper's method plus every stage (safety filter, passivity layer, trail, ...)",
    Shaping::chiral_modulation,
    HapticCue::avoid_and_guide,
    /*escape=*/true,
    /*compliant_gain=*/true,
    StageSet::all()};

}  // namespace imavm::strategies
