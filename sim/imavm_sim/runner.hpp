#pragma once
/// @file runner.hpp
/// One closed-loop run of a scenario: operator model -> virtual haptic device (Eq. (10)) with the
/// Smith predictor and damping injection at the physics rate -> delayed channel (Eq. (12)) ->
/// leader and formation control at the control rate -> ANFTSMC torque loop at the physics rate ->
/// ODE. Writes DIR/NAME/{signals.csv, contacts.csv, summary.json, scenario.yaml} atomically (a temporary
/// directory renamed at the end), so a failed run leaves nothing half-written.

#include <atomic>
#include <cmath>
#include <functional>
#include <limits>
#include <string>
#include <vector>

#include "imavm_sim/number_format.hpp"
#include "imavm_sim/scenario.hpp"

namespace imavm::sim {

/// One contact onset, as the run's contacts.csv lists it (the counts of RunSummary are these
/// onsets counted by kind).
struct ContactEvent {
  enum class Kind { obstacle, robot, moving_obstacle };
  double t = 0;           ///< control tick the contact was seen at [s]
  std::size_t robot = 0;  ///< 0: the leader, i: follower i
  Kind kind = Kind::obstacle;
  long other = -1;  ///< the other robot (robot) or the moving obstacle's index (moving_obstacle); -1: none
  /// moving_obstacle: the robot's velocity towards the obstacle's centre at the onset [m/s] (> 0.05:
  /// counted at fault) and its commanded velocity towards it (> 0.05: counted commanded); NaN
  /// otherwise or not known
  double closing_mps = std::numeric_limits<double>::quiet_NaN();
  double commanded_mps = std::numeric_limits<double>::quiet_NaN();
  /// moving_obstacle: the robot touched something else at the onset (another moving obstacle, an
  /// obstacle or a robot; what may have pushed it there)
  bool touching_other = false;
};

struct RunSummary {
  std::string scenario, controller;
  bool success = false;
  double time_to_goal_s = -1;          ///< < 0: not reached
  int collisions = 0;                  ///< contacts of every kind (the four counts below, summed)
  int contacts_leader_obstacle = 0;    ///< contact onsets of the leader with an obstacle at rest
  int contacts_follower_obstacle = 0;  ///< contact onsets of any follower with an obstacle at rest
  int contacts_robot_robot = 0;        ///< contact onsets of any pair of robots
  int contacts_moving_obstacle = 0;    ///< contact onsets of any robot with a moving obstacle
  /// ... of them, those where the robot was moving towards the obstacle at the onset (its velocity
  /// towards the obstacle's centre above 0.05 m/s at the control tick before the contact was
  /// seen): the robot's doing, not only the obstacle's.
  int contacts_moving_obstacle_at_fault = 0;
  /// Of those, the ones where the robot's commanded velocity pointed at the obstacle at over 0.05 m/s.
  int contacts_moving_obstacle_commanded = 0;
  double min_clearance_m = 0;            ///< footprint to anything (obstacle or robot) [m]
  double min_clearance_leader_m = 0;     ///< leader footprint to the obstacles [m]
  double min_clearance_followers_m = 0;  ///< followers' footprints to the obstacles (+inf: none) [m]
  double min_robot_separation_m = 0;     ///< between any two footprints (+inf: one robot) [m]
  double min_clearance_moving_m = 0;     ///< any footprint to any moving obstacle (+inf: none) [m]
  /// Time [s] in which the operator commands motion (|v_cmd| > 0.05 m/s) but the leader's net
  /// displacement over the last 10 s is under 0.5 m (a progress checker as Nav2's counts it).
  double stuck_time_s = 0;
  /// Time [s] in which the straight segment from some follower to the leader crosses an obstacle.
  double formation_split_s = 0;
  /// The longest stretch [s] of split time without a break: how long the formation took, at worst,
  /// to rejoin (every follower in sight of the leader again) after it split; a split still open
  /// when the run ends counts to the end.
  double formation_rejoin_s = 0;
  /// With goal.formation_tolerance > 0: when [s] the formation arrived after the leader reached the
  /// goal (every follower within the tolerance of its slot and in sight of the leader); < 0: not
  /// measured (tolerance 0) or not arrived when the run ended.
  double formation_arrival_s = -1;
  double formation_rms_m = 0;
  int escape_activations = 0;
  double max_haptic_force_n = 0;
  double operator_lateral_effort = 0;
  double mean_speed_mps = 0;
  double sim_time_s = 0;
  double wall_time_s = 0;
  double real_time_factor = 0;
  double sigma_min = 1;
  double min_passivity_margin_j = 0;
  double max_rtt_s = 0;
  /// The yardstick (shortest_path.hpp): the shortest path a robot of the formation could take from
  /// the leader's start into the goal circle, single file among the obstacles [m]; NaN without a
  /// goal, +inf when there is none.
  double shortest_path_m = std::nan("");
  double path_length_m = 0;  ///< the leader's path, to the goal when it reached it [m]
  /// shortest_path_m / path_length_m when the goal was reached (1: the shortest path), else NaN.
  double path_efficiency = std::nan("");
  /// (shortest_path_m / the operator's speed) / time_to_goal_s when the goal was reached, else NaN.
  double time_efficiency = std::nan("");
  std::string output_dir;
};

/// One haptic tick as the master saw it (RunOptions::haptic_trace).
struct HapticTraceSample {
  double t = 0;             ///< [s]
  V2 f_h = V2::Zero();      ///< operator force on the device [N]
  V2 xdot = V2::Zero();     ///< device velocity before the tick [m/s]
  V2 F_recv = V2::Zero();   ///< feedback force the master holds, as received over the channel [N]
  V2 F_slave = V2::Zero();  ///< feedback force the slave computed last, undelayed [N]
  V2 F_target_recv =
      V2::Zero();  ///< Eq. (43)'s input sent with F_recv [N] (“The master leads the received force”)
  V2 F_target_slave = V2::Zero();  ///< Eq. (43)'s input the slave computed last [N]
  double since = 0;                ///< time since the feedback the master holds arrived [s]
  Mode mode = Mode::assist;        ///< mode of the received feedback
  double rtt = 0;                  ///< round trip the master uses [s]
};

struct RunOptions {
  std::string out_dir = "out";
  bool write = true;  ///< false: run only (benchmarks)
  /// Called at most ~50 times per run with the fraction done, for a progress bar.
  std::function<void(double)> progress;
  /// Called at every haptic tick when set (the haptic benchmark records force streams with it).
  std::function<void(const HapticTraceSample&)> haptic_trace;
  /// Called with signals.csv's header and then each row as it is written (the console streams them).
  std::function<void(const std::string& line, bool header)> row_tap;
  /// Called at each control tick with the leader's P_aug and its virtual links (world frame):
  /// `points` x, y pairs, `links` ax, ay, bx, by quadruples (the console draws them live).
  std::function<void(double t, const double* points, std::size_t n_points, const double* links,
                     std::size_t n_links)>
      scan_tap;
  /// > 0: the run is paced to the wall clock, `pace` simulated seconds per second (1: real time);
  /// 0: as fast as it computes.
  double pace = 0;
  /// When set, the operator's body-frame intent [m/s] at time t comes from here (the console's
  /// keyboard or gamepad) instead of the scenario's operator model.
  std::function<V2(double t)> intent;
  /// When set and true, the run ends at the next tick (SIGINT in a live run); its files are
  /// written as for a run that reached its end.
  const std::atomic<bool>* stop = nullptr;
};

/// Columns of signals.csv for `robots` robots (leader included): t, six per robot, the leader's
/// block (slave_station.cpp declares it once for the header and the rows), three per follower,
/// min_clearance.
std::size_t signals_columns(std::size_t robots, std::size_t movers = 0);
/// An upper bound of the bytes a run of the full duration writes: a signals.csv row per control
/// step, each number at most 13 characters and its comma (summary and scenario files are a few kB).
inline double estimated_output_bytes(const Scenario& sc) {
  const double rows = sc.duration * sc.control_rate + 1;
  return rows * double(signals_columns(1 + sc.follower_offsets.size(), sc.movers.size())) * 14.0 + 65536.0;
}

/// Runs the scenario; throws InputError (bad URDF) or imavm::Error (internal failure).
RunSummary run_scenario(const Scenario& sc, const RunOptions& opt);

/// A number as the run's files write it (number_format.hpp's append_number), as a string.
std::string format_number(double v);

/// One figure of a run's summary, as summary.json and the campaign's results.csv write it.
struct SummaryFigure {
  enum class Kind { boolean, integer, real };
  const char* name;
  Kind kind;
  double (*value)(const RunSummary&);  ///< NaN: not defined (null in JSON, empty in CSV)
};

/// The figures every run reports, declared once, in their order in both files (success ..
/// sim_time_s; summary.json adds the scenario and controller before and the timing keys after).
const std::vector<SummaryFigure>& summary_figures();

/// summary.json text (keys in a fixed order; the timing keys last).
std::string summary_json(const RunSummary& s);

}  // namespace imavm::sim
