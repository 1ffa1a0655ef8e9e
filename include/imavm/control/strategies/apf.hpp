#pragma once
/// @file strategies/apf.hpp
/// The paper's first baseline: a conventional artificial potential field (Khatib 1986), the
/// command plus the repulsion of Eq. (15), with the raw field force on the operator's hand.

#include "imavm/control/strategy.hpp"

namespace imavm::strategies {

inline constexpr StrategySpec apf{
    "apf",
    "APF (Khatib 1986): command plus the repulsion of Eq. (15), raw force haptics",
    Shaping::repulsion,
    HapticCue::raw_force,
    /*escape=*/false,
    /*compliant_gain=*/false,
    StageSet()
        .with(Stage::pocket_closing)
        .with(Stage::force_lead)
        .with(Stage::passivity_layer)
        .with(Stage::force_scaled_damping)
        .with(Stage::bounded_integral)};

}  // namespace imavm::strategies
