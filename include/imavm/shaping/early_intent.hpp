#pragma once
/// @file early_intent.hpp
/// The early_intent stage (leader, followers; the paper is silent): a lean the operator gives
/// before the obstacle is in range picks the side Eq. (19) takes when it comes into range.
///
/// Why: an operator leans before the obstacle is in range (Fig. 15c: a brief lateral intent
/// "before the long wall"). Eq. (19) reads the lean only while an obstacle is in range, so a lean
/// given early, and released by the time the wall is reached, would be lost and the detour would
/// take the default side.
///
/// How: while no obstacle is in range, the command's lean is measured against its own recent
/// direction (an average over about 1 s of the commands that did not lean). A lean beyond
/// delta_hyst is remembered, and the next obstacle met within intent_memory takes that side. With
/// the obstacle ahead (n ~ -forward) this is the k_chi Eq. (19) would give for the same lean in
/// range. The average follows the command only while it does not lean, so the return from a lean
/// does not read as a lean the other way.
///
/// What it buys, measured by leaving it out: docs/stages.md. No allocation, no exceptions.

#include <cmath>
#include <limits>

#include "imavm/common.hpp"

namespace imavm {

template <typename S = double>
class EarlyIntent {
 public:
  /// delta_hyst of Eq. (19) (on the sine of the lean), intent_memory [s], the control period [s].
  EarlyIntent(S delta_hyst, S intent_memory, S dt) : delta_(delta_hyst), memory_(intent_memory), dt_(dt) {}

  void reset() {
    forget();
    forward_ = Vec2<S>::Zero();
  }
  /// One control period passes.
  void tick() { age_ += dt_; }
  /// A command u (unit length) with no obstacle in range: a lean beyond delta_hyst from the
  /// command's recent direction is remembered as the side it asks for; otherwise the recent
  /// direction follows u.
  void observe(const Vec2<S>& u) {
    const S fn = forward_.norm();
    const S c = fn > S(0.5) ? cross2(Vec2<S>(forward_ / fn), u) : S(0);
    if (std::abs(c) > delta_) {
      side_ = c > S(0) ? -1 : 1;
      age_ = S(0);
    } else {
      forward_ += S(0.05) * (u - forward_);  // ~1 s average at 20 Hz
    }
  }
  /// An obstacle has come into range: the side remembered (+1 or -1) if the lean was given within
  /// intent_memory, else 0; either way it is forgotten.
  int take() {
    const int k = age_ <= memory_ ? side_ : 0;
    forget();
    return k;
  }
  /// Forgets the lean (a side handed over by the escape overrides it).
  void forget() { age_ = std::numeric_limits<S>::infinity(); }

 private:
  S delta_, memory_, dt_;
  int side_ = 1;
  S age_ = std::numeric_limits<S>::infinity();  ///< Time since the lean [s].
  Vec2<S> forward_ = Vec2<S>::Zero();           ///< The command's recent direction.
};

}  // namespace imavm
