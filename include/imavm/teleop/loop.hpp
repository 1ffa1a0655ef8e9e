#pragma once
/// @file teleop/loop.hpp
/// The one tick loop of the teleoperation of Fig. 1. imavm_sim runs it with both stations in one
/// process (the channel of Eq. (12) emulated in memory, simulated time), imavm_slave with the
/// robot side paced to the wall clock and the commands over Cyclone DDS, imavm_master with the
/// haptic side at the physics rate, and a user's program with its own stations and transport. The
/// loop fixes what a tick does and in which order; the transport and the clock are its policies,
/// and a station that runs in another process is a null pointer:
///
///     t = clock.time(k)
///     slave:   stop when slave.done(t); slave.sense()
///     transport.poll(k, t)               take arrivals, run watchdogs; false ends the run
///     master:  fb = transport.feedback(t)       the feedback that arrived this tick, or nullptr
///              v_s = master.step(t, fb)         Eqs. (8), (45)-(47)
///              transport.send_command(k, t, {v_s, telemetry, t})
///     slave:   every control_ratio() ticks:
///                c = transport.command(t)       the command in force at t, nullptr before the first
///                f = slave.control(t, c->v_s, c->stamp, telemetry)
///                transport.send_feedback(k, t, f)
///              on the other ticks: transport.idle(k, t)
///              slave.physics(t)
///     clock.wait()
///
/// Slave: `int control_ratio()`, `double dt()` (the tick [s]), `bool done(double)`, `void sense()`,
/// `MasterFeedback<double> control(double, const Vec2<double>&, double, const MasterTelemetry<double>&)`
/// (or a type derived from it), `void physics(double)`. Master: `Vec2<double> step(double, const
/// MasterFeedback<double>*)`, `const MasterTelemetry<double>& telemetry()`, `double
/// min_passivity_margin()` (MasterStation is one). Transport: `bool poll(long, double)`, `const
/// Feedback* feedback(double)`, `void send_command(long, double, const SlaveCommand<double>&)`,
/// `const SlaveCommand<double>* command(double)`, `void send_feedback(long, double, const Feedback&)`,
/// `void idle(long, double)`; a transport serving one station implements the other's calls as
/// no-ops. Clock: `double time(long)`, `double period()` (the nominal tick [s]), `void wait()`.
///
/// The operator's figures of the record come from the master when it is in the process (every
/// haptic tick, exact), and otherwise from the telemetry the commands carried to the slave (every
/// control step). The telemetry the slave gets is likewise the master's of this instant in one
/// process and the command's across processes.

#include <algorithm>
#include <cmath>
#include <limits>

#include "imavm/teleop/link.hpp"

namespace imavm {

/// The stations of the process: either or both (a null pointer runs in another process).
template <class Slave, class Master>
struct TeleopStations {
  Slave* slave = nullptr;
  Master* master = nullptr;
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

/// A clock of simulated time: tick k at k dt, no waiting.
struct SimulatedClock {
  double dt;
  double time(long k) const { return double(k) * dt; }
  double period() const { return dt; }
  void wait() {}
};

/// Runs ticks 0, 1, ... up to `max_ticks` until the slave's run is done or the transport ends it.
template <class Slave, class Master, class Transport, class Clock>
TeleopRecord run_teleop(const TeleopStations<Slave, Master>& st, Transport& tr, Clock& clock,
                        long max_ticks) {
  using V2 = Vec2<double>;
  TeleopRecord rec;
  Slave* const slave = st.slave;
  Master* const master = st.master;
  const int ratio = slave ? slave->control_ratio() : 1;
  const double dt_control = slave ? slave->dt() * ratio : 0.0;
  double min_margin = std::numeric_limits<double>::infinity();
  const MasterTelemetry<double> none{};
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
      SlaveCommand<double> c;
      c.v_s = master->step(t, tr.feedback(t));
      c.telemetry = master->telemetry();
      c.stamp = t;
      tr.send_command(k, t, c);
      rec.operator_lateral_effort += std::abs(c.telemetry.intent.y()) * clock.period();
    }
    if (slave) {
      if (k % ratio == 0) {
        const SlaveCommand<double>* c = tr.command(t);
        if (!master && c) {
          rec.operator_lateral_effort += std::abs(c->telemetry.intent.y()) * dt_control;
          min_margin = std::min(min_margin, c->telemetry.passivity_margin);
        }
        const MasterTelemetry<double>& m = master ? master->telemetry() : c ? c->telemetry : none;
        const auto f = slave->control(t, c ? c->v_s : V2::Zero(), c ? c->stamp : -1.0, m);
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

}  // namespace imavm
