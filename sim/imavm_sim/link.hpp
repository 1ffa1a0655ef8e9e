#pragma once
/// @file link.hpp
/// The link types of the core (imavm/teleop/link.hpp) as the simulator and the DDS pair name them.

#include "imavm/common.hpp"
#include "imavm/teleop/link.hpp"

namespace imavm::sim {

using V2 = Vec2<double>;
using V3 = Vec3<double>;

/// Slave -> master: the environment feedback and the leader's pose.
using Feedback = imavm::MasterFeedback<double>;
/// Master -> slave, with the command: what the master measured, for the slave's log.
using MasterTelemetry = imavm::MasterTelemetry<double>;
/// Master -> slave: one haptic tick's command v_s of Eq. (8), stamped, with its telemetry.
using Command = imavm::SlaveCommand<double>;

}  // namespace imavm::sim
