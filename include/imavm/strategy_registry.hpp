#pragma once
/// @file strategy_registry.hpp
/// Every strategy the loader, imavm_sim --controller, the DDS pair and the campaign accept, in the
/// order they list them. A new strategy: a file under imavm/strategies/ and its line below.

#include <string>

#include "imavm/strategies/apf.hpp"
#include "imavm/strategies/cbf.hpp"
#include "imavm/strategies/imavm.hpp"
#include "imavm/strategies/modulation.hpp"
#include "imavm/strategy.hpp"

namespace imavm {

inline constexpr const StrategySpec* kStrategyRegistry[] = {
    &strategies::imavm,
    &strategies::modulation,
    &strategies::apf,
    &strategies::cbf,
};

/// The registered strategy called `name`, or nullptr.
inline const StrategySpec* find_strategy(const char* name) {
  for (const StrategySpec* s : kStrategyRegistry)
    if (std::strcmp(name, s->name) == 0) return s;
  return nullptr;
}

/// The registered strategies' names joined by `sep` (for --help and error messages).
inline std::string strategy_names(const char* sep = ", ") {
  std::string out;
  for (const StrategySpec* s : kStrategyRegistry) out += (out.empty() ? "" : sep) + std::string(s->name);
  return out;
}

}  // namespace imavm
