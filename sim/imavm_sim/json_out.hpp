#pragma once
/// @file json_out.hpp
/// The JSON files the simulator and the DDS pair write (summary.json, slave_stats.json,
/// master_stats.json) go through nlohmann-json: ordered objects (keys stay in the order written),
/// escaped strings, and a number that is not finite written as null. Measured values are rounded
/// to six significant digits, so a file reads 0.123457, not 0.12345678901234568.

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <string>

#include <nlohmann/json.hpp>

namespace imavm::sim {

using Json = nlohmann::ordered_json;

/// `v` rounded to `digits` significant digits; null when it is NaN or infinite.
inline Json json_number(double v, int digits = 6) {
  if (!std::isfinite(v)) return nullptr;
  if (std::abs(v) < 1e-12) return 0;
  char b[40];
  std::snprintf(b, sizeof b, "%.*g", digits, v);
  return std::strtod(b, nullptr);
}

/// The text of a JSON file: two-space indent, one trailing newline.
inline std::string json_text(const Json& j) { return j.dump(2) + "\n"; }

}  // namespace imavm::sim
