#pragma once
/// @file input_error.hpp
/// Errors in user input (scenario YAML, parameter files, URDF, command line). The message names
/// the file, line and column, the key path, what was found and what is allowed:
///   config/scenarios/u_trap.yaml:12:15: world.obstacles[1].radius: -0.3 is out of range (allowed: > 0 m)
/// imavm_sim exits with code 2 on an InputError and writes nothing.

#include <string>

#include "imavm/error.hpp"

namespace imavm::sim {

class InputError : public Error {
 public:
  explicit InputError(const std::string& what) : Error(what) {}
};

}  // namespace imavm::sim
