#pragma once
/// @file strategy.hpp
/// The shared-control strategies behind one controller interface: IM-AVM (the paper) and the two
/// baselines the paper compares against.

#include <cstring>

#include "imavm/common.hpp"

namespace imavm {

enum class Strategy {
  imavm,       ///< Intent-mediated asymmetric vortex modulation with deadlock escape (the paper).
  apf,         ///< Conventional APF: command plus repulsion (Eq. (15)), raw force haptics, no escape.
  modulation,  ///< Plain modulation (Khansari-Zadeh & Billard 2012): symmetric M, fixed tangent
               ///< side, no intent chirality, no escape.
};

constexpr const char* to_string(Strategy s) {
  switch (s) {
    case Strategy::imavm:
      return "imavm";
    case Strategy::apf:
      return "apf";
    case Strategy::modulation:
      return "modulation";
  }
  return "unknown";
}

/// Parses "imavm" | "apf" | "modulation"; returns false for anything else.
inline bool parse_strategy(const char* name, Strategy& out) {
  for (Strategy s : {Strategy::imavm, Strategy::apf, Strategy::modulation}) {
    if (std::strcmp(name, to_string(s)) == 0) {
      out = s;
      return true;
    }
  }
  return false;
}

/// APF baseline velocity: v = v_cmd + k_apf F_env (no modulation), saturated at max_speed.
template <typename S>
Vec2<S> apf_velocity(const Vec2<S>& v_cmd_W, const Vec2<S>& F_env_W, S k_apf, S max_speed) {
  return saturate_norm(Vec2<S>(v_cmd_W + k_apf * F_env_W), max_speed);
}

}  // namespace imavm
