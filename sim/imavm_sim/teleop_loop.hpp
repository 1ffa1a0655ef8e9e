#pragma once
/// @file teleop_loop.hpp
/// The one tick loop of the teleoperation of Fig. 1, run by imavm_sim (both stations in one
/// process, the channel of Eq. (12) emulated in memory, simulated time), by imavm_slave (the robot
/// side paced to the wall clock, the commands over Cyclone DDS) and by imavm_master (the haptic side
/// at the physics rate). The loop fixes what a tick does and in which order; the transport and the
/// clock are its policies, and a station that runs in the other process is a null pointer:
///
///     t = clock.time(k)
///     slave:   stop when slave.done(t); slave.sense()
///     transport.poll(k, t)               take arrivals, run watchdogs; false ends the run
///     master:  fb = transport.feedback(t)       the feedback that arrived this tick, or nullptr
///              leader_seen = fb->leader         the operator steers by what reached the master
///              v_s = master.step(t, leader_seen, fb)            Eqs. (8), (45)-(47)
///              transport.send_command(k, t, {v_s, telemetry, t})
///     slave:   every control_ratio() ticks:
///                c = transport.command(t)       the command in force at t, nullptr before the first
///                f = slave.control(t, c->v_s, c->stamp, telemetry)
///                transport.send_feedback(k, t, f)
///              on the other ticks: transport.idle(k, t)
///              slave.physics(t)
///     clock.wait()
///
/// Transport: `bool poll(long, double)`, `const Feedback* feedback(double)`,
/// `void send_command(long, double, const Command&)`, `const Command* command(double)`,
/// `void send_feedback(long, double, const Feedback&)`, `void idle(long, double)`; a transport
/// serving one station only implements the other's calls as no-ops. Clock: `double time(long)`,
/// `double period()` (the nominal tick [s]), `void wait()`.
///
/// The operator's figures of the run's summary come from the master when it is in the process
/// (every haptic tick, exact), and otherwise from the telemetry the commands carried to the slave
/// (every control step; imavm_master's master_stats.json has the exact minimum). The telemetry the
/// slave logs is likewise the master's of this instant in one process (signals.csv then shows the
/// operator's intent ahead of the delayed command) and the command's over DDS.

#include <algorithm>
#include <cmath>
#include <limits>

#include "imavm_sim/link.hpp"
#include "imavm_sim/master_station.hpp"
#include "imavm_sim/slave_station.hpp"

namespace imavm::sim {

/// The stations of the process: either or both.
struct TeleopStations {
  SlaveStation* slave = nullptr;
  MasterStation* master = nullptr;
  /// The leader's pose the operator sees before the first feedback (the scenario's start).
  Pose2<double> leader_start;
};

/// What the loop measured of the run.
struct TeleopRecord {
  long ticks = 0;                      ///< ticks run
  double t_end = 0;                    ///< time of the last tick [s]
  bool ended_by_transport = false;     ///< poll() returned false (a stop, a lost link, a signal)
  double operator_lateral_effort = 0;  ///< integral of |intent_y| dt [m]
  /// The passivity observer's smallest margin [J] (0 when the master never reported one).
  double min_passivity_margin = 0;
};

/// A clock of simulated time: tick k at k dt, no waiting (imavm_sim).
struct SimulatedClock {
  double dt;
  double time(long k) const { return double(k) * dt; }
  double period() const { return dt; }
  void wait() {}
};

/// Runs ticks 0, 1, ... up to `max_ticks` (the slave's steps() when it is in the process) until
/// the slave's run is done or the transport ends it.
template <class Transport, class Clock>
TeleopRecord run_teleop(const TeleopStations& st, Transport& tr, Clock& clock, long max_ticks) {
  TeleopRecord rec;
  SlaveStation* const slave = st.slave;
  MasterStation* const master = st.master;
  const int ratio = slave ? slave->control_ratio() : 1;
  const double dt_control = slave ? slave->dt() * ratio : 0.0;
  Pose2<double> leader_seen = st.leader_start;
  double min_margin = std::numeric_limits<double>::infinity();
  const MasterTelemetry none{};
  long k = 0;
  for (; k < max_ticks; ++k) {
    const double t = clock.time(k);
    rec.t_end = t;
    if (slave) {
      if (slave->done(t)) break;
      slave->sense();
    }
    if (!tr.poll(k, t)) {
      rec.ended_by_transport = true;
      break;
    }
    if (master) {
      const Feedback* fb = tr.feedback(t);
      if (fb) leader_seen = fb->leader;
      Command c;
      c.v_s = master->step(t, leader_seen, fb);
      c.telemetry = master->telemetry();
      c.stamp = t;
      tr.send_command(k, t, c);
      rec.operator_lateral_effort += std::abs(c.telemetry.intent.y()) * clock.period();
    }
    if (slave) {
      if (k % ratio == 0) {
        const Command* c = tr.command(t);
        if (!master && c) {
          rec.operator_lateral_effort += std::abs(c->telemetry.intent.y()) * dt_control;
          min_margin = std::min(min_margin, c->telemetry.passivity_margin);
        }
        const MasterTelemetry& m = master ? master->telemetry() : c ? c->telemetry : none;
        const Feedback f = slave->control(t, c ? c->v_s : V2::Zero(), c ? c->stamp : -1.0, m);
        tr.send_feedback(k, t, f);
      } else {
        tr.idle(k, t);
      }
      slave->physics(t);
    }
    clock.wait();
  }
  rec.ticks = k;
  if (master) min_margin = master->min_passivity_margin();
  rec.min_passivity_margin = std::isfinite(min_margin) ? min_margin : 0.0;
  return rec;
}

}  // namespace imavm::sim
