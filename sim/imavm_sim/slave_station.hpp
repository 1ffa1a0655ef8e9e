#pragma once
/// @file slave_station.hpp
/// The robot side of Fig. 1: the ODE world with its robots and LiDARs as the core's
/// FormationRobots, driven by the core's RobotStation (the leader controller and the follower
/// controllers at the control rate, the ANFTSMC torque loops at the physics rate), plus the
/// metrics (clearance, collisions, formation error) and the run's log. Used by imavm_sim (with the
/// master station in the same process) and by imavm_slave (with the master across Cyclone DDS).
///
/// A run's files go to DIR/.NAME.tmp and are renamed to DIR/NAME by finish(), so a failed or
/// interrupted run leaves nothing half-written.

#include <memory>
#include <random>
#include <string>

#include "imavm/control/leader_controller.hpp"
#include "imavm_sim/link.hpp"
#include "imavm_sim/runner.hpp"
#include "imavm_sim/scenario.hpp"

namespace imavm::sim {

/// One robot's state as the slave publishes it.
struct RobotState {
  Vec3<double> pose = Vec3<double>::Zero();      ///< [x, y, theta] (W)
  Vec3<double> velocity = Vec3<double>::Zero();  ///< [vx, vy, omega] (W)
  bool in_contact = false;
};

class SlaveStation {
 public:
  /// Builds the world and the controllers. `noise` drives every random input (sensor noise,
  /// odometry noise, disturbances); imavm_sim shares it with its channel so a seed fixes the run.
  /// write: open the log in DIR/.NAME.tmp. Throws InputError (bad URDF) or imavm::Error.
  SlaveStation(const Scenario& sc, std::mt19937_64& noise, const RunOptions& opt);
  ~SlaveStation();
  SlaveStation(const SlaveStation&) = delete;
  SlaveStation& operator=(const SlaveStation&) = delete;

  double dt() const;          ///< physics period [s]
  long steps() const;         ///< physics steps in the scenario's duration
  int control_ratio() const;  ///< physics steps per control period
  std::size_t robots() const;

  /// True when the run is over at time t: the duration, or 2 s after the goal was reached.
  bool done(double t) const;
  /// Reads the robots' poses and velocities from the world (call once per physics step, first).
  void sense();
  Pose2<double> leader_pose() const;
  RobotState robot(std::size_t i) const;
  /// Leader output of the last control step.
  double sigma() const;
  Mode mode() const;
  /// Everything the leader controller produced in the last control step.
  const LeaderOutput<double>& leader_output() const;
  /// The summary so far (success, collisions, ...; the timing figures only after finish()).
  const RunSummary& summary() const;

  /// Control step at time t [s] with the command the leader uses (and its stamp, echoed back) and
  /// the master's telemetry (for the log). Returns the feedback for the master.
  Feedback control(double t, const V2& v_cmd, double cmd_stamp, const MasterTelemetry& m);
  /// The link is lost (on) or back (off). On: at once, every robot's velocity reference goes to zero
  /// (heading held) with the integral states reset as on a mode switch (Eq. (37)), and until it is
  /// off the leader ignores v_cmd and the followers hold still.
  void set_braking(bool on);
  bool braking() const;
  /// Torque loops and one physics step.
  void physics(double t);

  /// Ends the run: summary with the master-side figures, files renamed into place (when writing).
  RunSummary finish(double wall_time_s, double operator_lateral_effort, double min_passivity_margin);

 private:
  struct Impl;
  std::unique_ptr<Impl> d_;
};

}  // namespace imavm::sim
