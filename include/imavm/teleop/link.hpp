#pragma once
/// @file teleop/link.hpp
/// What crosses the teleoperation channel of Eq. (12) between the master station and the slave
/// station, independent of the transport (the in-process delay line of imavm_sim, Cyclone DDS, or
/// a user's own): the slave's feedback and the master's command with its telemetry.

#include <limits>

#include "imavm/common.hpp"
#include "imavm/deadlock/deadlock.hpp"

namespace imavm {

/// Slave -> master: the environment feedback of one control step (what the master station needs)
/// and the leader's pose at that step, which is what the operator sees of the remote site, as late
/// as the force.
template <typename S = double>
struct MasterFeedback {
  Vec2<S> F = Vec2<S>::Zero();  ///< F_final of Eq. (44), leader body frame [N].
  /// The target the slave's low-pass of Eq. (43) was converging to at that step (F_avoid + F_guide,
  /// leader body frame) [N]; not finite: unknown (F_recv is not led, “The master leads the received force”).
  Vec2<S> F_target = Vec2<S>::Constant(std::numeric_limits<S>::quiet_NaN());
  Mode mode = Mode::assist;
  S echo_stamp = S(-1);  ///< Stamp of the command the slave used, on the master's clock [s]; < 0: none.
  Pose2<S> leader{};     ///< The leader's pose at the control step (W).
};

/// Master -> slave, with the command: what the master measured, for the slave's log.
template <typename S = double>
struct MasterTelemetry {
  Vec2<S> intent = Vec2<S>::Zero();  ///< Operator intent, body frame [m/s].
  Vec2<S> f_m = Vec2<S>::Zero();     ///< Force on the operator's hand [N].
  S rtt = S(0);                      ///< Round-trip delay the master uses [s].
  S passivity_margin = S(0);         ///< The passivity observer's margin [J].
};

/// Master -> slave: one haptic tick's command v_s of Eq. (8), stamped on the master's clock, with
/// the telemetry of that tick.
template <typename S = double>
struct SlaveCommand {
  Vec2<S> v_s = Vec2<S>::Zero();
  MasterTelemetry<S> telemetry{};
  S stamp = S(-1);  ///< Master time of the tick [s]; < 0: none.
};

}  // namespace imavm
