#pragma once
/// @file link.hpp
/// What crosses the teleoperation channel of Eq. (12) between the master station and the slave
/// station, independent of the transport (the in-process delay line of imavm_sim, or Cyclone DDS).

#include "imavm/common.hpp"
#include "imavm/deadlock.hpp"

namespace imavm::sim {

/// Slave -> master: the environment feedback.
struct Feedback {
  Vec2<double> F = Vec2<double>::Zero();  ///< F_final of Eq. (44), leader body frame [N]
  Mode mode = Mode::assist;
  double echo_stamp = -1;  ///< stamp of the command the slave used, on the master's clock [s]
};

/// Master -> slave, with the command: what the master measured, for the slave's log.
struct MasterTelemetry {
  Vec2<double> intent = Vec2<double>::Zero();  ///< operator intent, body frame [m/s]
  Vec2<double> f_m = Vec2<double>::Zero();     ///< force on the operator's hand [N]
  double rtt = 0;                              ///< round-trip delay the master uses [s]
  double passivity_margin = 0;                 ///< passivity observer's margin [J]
};

}  // namespace imavm::sim
