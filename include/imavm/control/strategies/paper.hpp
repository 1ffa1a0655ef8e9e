#pragma once
/// @file strategies/paper.hpp
/// The paper's method as printed: intent-mediated asymmetric vortex modulation (19)-(22) over the
/// anisotropic field (13), (15) with virtual linking (14); the deadlock indices (23)-(31), the
/// trigger (32), the free-flux escape (33)-(37) and the arbitration (38)-(39); avoidance and
/// guidance haptics (40)-(44); the followers' slot (16)-(18), compliant pull (51)-(52), modulation
/// (53) and ANFTSMC (54)-(59); the master's Smith predictor (45) and damping injection (46)-(47).
/// No stage: no safety filter, no passivity layer; where the paper is silent the readings of
/// docs/equations.md apply (the modulation's eigenvalues, the escape's exit rule, the gains the
/// tables leave out).

#include "imavm/control/strategy.hpp"

namespace imavm::strategies {

inline constexpr StrategySpec paper{
    "paper",
    "the paper's method as printed: IM-AVM, deadlock escape, arbitration, Smith predictor, no stage added",
    Shaping::chiral_modulation,
    HapticCue::avoid_and_guide,
    /*escape=*/true,
    /*compliant_gain=*/true,
    StageSet()};

}  // namespace imavm::strategies
