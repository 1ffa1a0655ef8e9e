#pragma once
/// @file strategies/modulation.hpp
/// The paper's second baseline: plain dynamical-system modulation (Khansari-Zadeh & Billard 2012),
/// a symmetric modulation matrix with a fixed tangent side, no intent chirality and no escape.

#include "imavm/control/strategy.hpp"

namespace imavm::strategies {

inline constexpr StrategySpec modulation{
    "modulation",
    "plain modulation (Khansari-Zadeh & Billard 2012): symmetric M, fixed tangent side, no escape",
    Shaping::symmetric_modulation,
    HapticCue::avoid_and_guide,
    /*escape=*/false,
    /*compliant_gain=*/true,
    StageSet()
        .with(Stage::pocket_closing)
        .with(Stage::directional_gain)
        .with(Stage::force_lead)
        .with(Stage::passivity_layer)
        .with(Stage::force_scaled_damping)
        .with(Stage::bounded_integral)};

}  // namespace imavm::strategies
