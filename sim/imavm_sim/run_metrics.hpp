#pragma once
/// @file run_metrics.hpp
/// What a run is judged by (RunSummary), measured at every control tick from the true poses,
/// never from what the controllers see: contact onsets by kind, clearances, the time stuck, the
/// time split, the formation error to the slots, the goal and when the run ends. The slave station
/// feeds it; it reads the world (contacts ODE reported) and its own exact clearance queries (FCL).

#include <vector>

#include "imavm/control/leader_controller.hpp"
#include "imavm_sim/clearance.hpp"
#include "imavm_sim/link.hpp"
#include "imavm_sim/physics_world.hpp"
#include "imavm_sim/runner.hpp"
#include "imavm_sim/scenario.hpp"

namespace imavm::sim {

class RunMetrics {
 public:
  /// One control tick, as the metrics read it.
  struct Tick {
    double t;                        ///< [s]
    const std::vector<V3>& poses;    ///< every robot's true [x, y, theta] (W), leader first
    const std::vector<V2>& slots;    ///< each follower's slot (W) at this tick
    const V2& v_cmd;                 ///< the command the leader used [m/s]
    bool braking;                    ///< the link watchdog holds the robots
    const LeaderOutput<double>& lo;  ///< the leader controller's output
    double rtt;                      ///< the round-trip delay the master uses [s]
    int escape_activations;          ///< ASSIST -> ESCAPE switches so far
    /// Each robot's commanded velocity (W, leader first: v_L after the filter, each follower's
    /// reference); nullptr: not known.
    const std::vector<V2>* v_refs = nullptr;
  };

  RunMetrics(const Scenario& sc, const RobotModel& model, PhysicsWorld& world);

  /// Measures one control tick; returns the smallest clearance of any robot to anything [m].
  double control_tick(const Tick& k);
  /// The run's physics time so far: t + dt after the last physics step.
  void physics_tick(double t_end) { sum_.sim_time_s = t_end; }
  /// True when the run is over at t: the duration, or 2 s after the goal (and the formation's
  /// arrival, with goal.formation_tolerance).
  bool done(double t) const { return t >= stop_at_; }

  /// Each robot's distance to its slot at the last tick [m] (the leader's: 0).
  const std::vector<double>& formation_errors() const { return f_err_; }
  /// Robot i touches an obstacle or another robot at the last tick.
  bool in_contact(std::size_t i) const { return in_collision_[i]; }
  const RunSummary& summary() const { return sum_; }
  /// Every contact onset so far, in order (what contacts.csv lists).
  const std::vector<ContactEvent>& contacts() const { return contacts_; }
  /// Completes the summary with the figures known at the end (the master's and the wall clock's).
  RunSummary& finish(double wall_s, double lateral_effort, double min_passivity);

 private:
  double update_contacts(double t, const std::vector<V3>& poses, const V2& v_cmd, bool brake,
                         const std::vector<V2>* v_refs);

  const Scenario& sc_;
  PhysicsWorld& world_;  ///< read, and its touches of moving obstacles taken
  ClearanceMonitor clearance_;
  std::size_t n_;
  double footprint_radius_;
  double stop_at_;
  RunSummary sum_;
  std::vector<double> f_err_;
  std::vector<bool> in_collision_;      ///< per robot: touching an obstacle or another robot now
  std::vector<bool> obstacle_contact_;  ///< per robot: touching an obstacle now
  std::vector<bool> pair_contact_;      ///< [i * n + j], i < j: robots i and j touching now
  std::vector<bool> mover_contact_;     ///< [i * m + k]: robot i touching moving obstacle k now
  std::vector<V2> last_v_;              ///< each robot's velocity at the last tick (W)
  std::vector<ContactEvent> contacts_;  ///< every contact onset
  std::vector<V2> progress_;            ///< leader positions of the last 10 s (ring)
  std::size_t progress_head_ = 0, progress_count_ = 0;
  double formation_sq_ = 0;
  long formation_samples_ = 0;
  double split_stretch_s_ = 0;  ///< the split stretch in progress [s] (> 0: split at the last tick)
  double path_len_ = 0;
  V2 last_leader_;
};

}  // namespace imavm::sim
