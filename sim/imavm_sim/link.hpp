#pragma once
/// @file link.hpp
/// What crosses the teleoperation channel of Eq. (12) between the master station and the slave
/// station, independent of the transport (the in-process delay line of imavm_sim, or Cyclone DDS).

#include "imavm/common.hpp"
#include "imavm/master_station.hpp"

namespace imavm::sim {

using V2 = Vec2<double>;

/// Slave -> master: the environment feedback (F_final, mode, the echoed stamp: what the master
/// station needs) and the leader's pose at the control step (world frame): what the operator sees
/// of the remote site, as late as the force.
struct Feedback : MasterFeedback<double> {
  Pose2<double> leader;
};

/// Master -> slave, with the command: what the master measured, for the slave's log.
using MasterTelemetry = imavm::MasterTelemetry<double>;

/// Master -> slave: one haptic tick's command v_s of Eq. (8), stamped on the master's clock, with
/// the telemetry of that tick.
struct Command {
  V2 v_s = V2::Zero();
  MasterTelemetry telemetry;
  double stamp = -1;  ///< master time of the tick [s]; < 0: none
};

}  // namespace imavm::sim
