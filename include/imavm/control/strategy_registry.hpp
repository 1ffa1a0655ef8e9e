#pragma once
/// @file strategy_registry.hpp
/// Every base the loader, imavm_sim --controller, the DDS pair and the campaign accept, in the
/// order they list them, and the parser of a controller's name (`BASE`, `BASE-STAGE`,
/// `BASE+STAGE`, any number of stages; strategy.hpp). A new base: a file under
/// imavm/control/strategies/ and its line below.

#include <cstdio>
#include <optional>
#include <string>

#include "imavm/control/strategies/apf.hpp"
#include "imavm/control/strategies/cbf.hpp"
#include "imavm/control/strategies/imavm.hpp"
#include "imavm/control/strategies/modulation.hpp"
#include "imavm/control/strategies/orca.hpp"
#include "imavm/control/strategies/paper.hpp"
#include "imavm/control/strategy.hpp"

namespace imavm {

inline constexpr const StrategySpec* kStrategyRegistry[] = {
    &strategies::imavm, &strategies::paper, &strategies::modulation,
    &strategies::apf,   &strategies::cbf,   &strategies::orca,
};

/// The registered base called `name`, or nullptr.
inline const StrategySpec* find_base(const std::string& name) {
  for (const StrategySpec* s : kStrategyRegistry)
    if (name == s->name) return s;
  return nullptr;
}

/// The registered bases' names joined by `sep` (for --help and error messages).
inline std::string strategy_names(const char* sep = ", ") {
  std::string out;
  for (const StrategySpec* s : kStrategyRegistry) out += (out.empty() ? "" : sep) + std::string(s->name);
  return out;
}

/// Every stage's name joined by `sep`.
inline std::string stage_names(const char* sep = ", ") {
  std::string out;
  for (const StageInfo& s : kStages) out += (out.empty() ? "" : sep) + std::string(s.name);
  return out;
}

/// `base` with `stages`, named canonically: the base's name, then `-stage` for each stage of the
/// base left out and `+stage` for each added, in kStages order.
inline StrategySpec with_stages(const StrategySpec& base, StageSet stages) {
  StrategySpec s = base;
  s.stages = stages;
  std::string name = base.name;
  for (const StageInfo& st : kStages) {
    const bool in_base = base.stages.has(st.stage), in = stages.has(st.stage);
    if (in_base != in) name += (in ? "+" : "-") + std::string(st.name);
  }
  std::snprintf(s.name, sizeof s.name, "%s", name.c_str());
  return s;
}

/// The controller `name` (`BASE`, then any number of `-STAGE` / `+STAGE`), or nothing with the
/// reason in `*error` (naming the allowed bases or stages).
inline std::optional<StrategySpec> parse_strategy(const std::string& name, std::string* error = nullptr) {
  auto fail = [&](const std::string& e) -> std::optional<StrategySpec> {
    if (error) *error = e;
    return std::nullopt;
  };
  const std::size_t cut = name.find_first_of("+-");
  const std::string base_name = name.substr(0, cut);
  const StrategySpec* base = find_base(base_name);
  if (!base) return fail("'" + base_name + "' is not a controller (allowed: " + strategy_names(" | ") + ")");
  StageSet stages = base->stages;
  for (std::size_t i = cut; i != std::string::npos;) {
    const char op = name[i];
    const std::size_t next = name.find_first_of("+-", i + 1);
    const std::string stage =
        name.substr(i + 1, next == std::string::npos ? std::string::npos : next - i - 1);
    const Stage st = find_stage(stage.c_str());
    if (st == Stage::count_)
      return fail("'" + stage + "' in '" + name + "' is not a stage (allowed: " + stage_names(" | ") + ")");
    if (op == '-' && !stages.has(st))
      return fail("'" + name + "' leaves out '" + stage + "', which it does not have");
    if (op == '+' && stages.has(st)) return fail("'" + name + "' adds '" + stage + "', which it already has");
    stages = op == '-' ? stages.without(st) : stages.with(st);
    i = next;
  }
  const StrategySpec s = with_stages(*base, stages);
  if (std::string(s.name).size() + 1 >= sizeof s.name)
    return fail("'" + name + "' is too long (at most " + std::to_string(sizeof s.name - 2) + " characters)");
  return s;
}

}  // namespace imavm
