#pragma once
/// @file number_format.hpp
/// How the run's files write a number: %.6g, with |v| < 1e-12 written as 0 (so that round-off
/// around zero does not show as 1e-17 or -0). signals.csv, summary.json, the campaign's rows and
/// the master console's rows all use it, so that they agree to the character.

#include <cmath>
#include <cstdio>
#include <string>

namespace imavm::sim {

/// Appends v to `out` in the run's number format (no allocation once `out` has the capacity).
inline void append_number(std::string& out, double v) {
  char b[32];
  const int n = std::snprintf(b, sizeof b, "%.6g", std::abs(v) < 1e-12 ? 0.0 : v);
  out.append(b, std::size_t(n));
}

}  // namespace imavm::sim
