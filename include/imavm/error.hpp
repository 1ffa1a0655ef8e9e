#pragma once
/// @file error.hpp
/// The exception imavm throws at configuration time (never on a real-time path) and the status
/// codes its real-time step() functions return instead.

#include <stdexcept>
#include <string>

namespace imavm {

/// Thrown by Params::validate() and constructors when a configuration is unusable. The message
/// names the field, the value given and the range allowed, e.g.
/// "ModulationParams.rho_0 = -1 is out of range: allowed (0, inf) m".
class Error : public std::runtime_error {
 public:
  explicit Error(const std::string& what) : std::runtime_error(what) {}
};

/// Result of a real-time step. Values >= 0 mean the output is the normal control output;
/// negative values mean the input could not be used and the output is the documented safe output
/// (zero velocity, zero force, zero torque).
enum class Status : int {
  ok = 0,                 ///< Normal output.
  truncated = 1,          ///< Normal output, but the input had more points than the capacity; the
                          ///< excess was ignored.
  blocked = 2,            ///< Normal output, but no velocity keeps every obstacle and robot beyond
                          ///< d_safe (closed in on all sides, or pushed inside d_safe): the safety
                          ///< filter returned the least-violating velocity, which backs away.
  non_finite_input = -1,  ///< A NaN or Inf in an input that must be finite: safe output.
  invalid_input = -2,     ///< An input out of its domain (negative range, size mismatch): safe output.
};

/// True when the step produced its normal output.
constexpr bool is_ok(Status s) noexcept { return static_cast<int>(s) >= 0; }

/// Human-readable name of a status, for logs.
constexpr const char* to_string(Status s) noexcept {
  switch (s) {
    case Status::ok:
      return "ok";
    case Status::truncated:
      return "truncated";
    case Status::blocked:
      return "blocked";
    case Status::non_finite_input:
      return "non_finite_input";
    case Status::invalid_input:
      return "invalid_input";
  }
  return "unknown";
}

/// The worse (more negative, else the larger warning) of two statuses.
constexpr Status worst(Status a, Status b) noexcept {
  const int ia = static_cast<int>(a), ib = static_cast<int>(b);
  if (ia < 0 || ib < 0) return ia < ib ? a : b;
  return ia > ib ? a : b;
}

}  // namespace imavm
