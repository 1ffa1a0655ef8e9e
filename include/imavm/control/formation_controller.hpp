#pragma once
/// @file formation_controller.hpp
/// The robot side of Fig. 1 as one object: the leader controller (Sections 3.1-3.5) and its ANFTSMC
/// torque loop, and every follower's formation controller (Section 3.6) with its own, composed as
/// the paper composes them. At the control rate step() runs the leader, hands its state (pose,
/// v_L, sigma, side, passage widths) to every follower, and applies Eq. (37) to every tracker when
/// the leader enters ESCAPE; at the physics rate step_torque() runs one robot's torque loop. One
/// brake() stops the whole formation (the link watchdog), one reset_integral() resets every
/// integral state, and one status covers every robot. imavm_sim's and imavm_slave's slave station
/// runs it; a user's robots run it the same way.
///
/// Storage is allocated at construction; step(), step_torque(), brake() and reset_integral()
/// never allocate and never throw.

#include <cmath>
#include <cstddef>
#include <limits>
#include <string>
#include <vector>

#include "imavm/control/follower_controller.hpp"
#include "imavm/control/leader_controller.hpp"
#include "imavm/formation/formation.hpp"
#include "imavm/tracking/velocity_tracker.hpp"

namespace imavm {

template <typename S = double>
struct FormationControllerParams {
  LeaderParams<S> leader{};
  VelocityTrackerParams<S> leader_tracker{};  ///< The leader's torque loop.
  MecanumParams<S> robot{};                   ///< Every robot's model (the leader's tracker too).
  /// Every follower's own blocks (the tracker); its shared blocks (SharedControlParams: strategy,
  /// field, linking, modulation, formation, safety filter, period) are the leader's, its chassis is
  /// `robot`, and offset and column_arc are set per follower: see follower_params().
  FollowerParams<S> follower{};
  std::vector<Vec2<S>> offsets;  ///< l_i0 of Eq. (16) per follower, leader frame [m]; 0 to any number.
  S leader_heading = S(0);       ///< The yaw the leader's torque loop holds [rad].

  /// Whether the followers hold slots along the leader's trail: the strategy has the trail stage
  /// and the formation has at most formation.trail_max_followers.
  bool trail_slots() const {
    return leader.strategy.has(Stage::trail) &&
           offsets.size() <= std::size_t(leader.formation.trail_max_followers);
  }

  /// A follower's Params before its offset and column place: `follower` with the leader's shared
  /// blocks and `robot` (one value of each paper symbol for the whole formation).
  FollowerParams<S> follower_params() const {
    FollowerParams<S> f = follower;
    static_cast<SharedControlParams<S>&>(f) = leader;
    f.robot = robot;
    return f;
  }

  void validate() const {
    leader.validate();
    leader_tracker.validate();
    robot.validate();
    follower_params().validate();
    if (!std::isfinite(leader_heading))
      throw Error("FormationControllerParams.leader_heading is out of range: allowed a finite angle in rad");
    for (std::size_t i = 0; i < offsets.size(); ++i)
      if (!offsets[i].allFinite())
        throw Error("FormationControllerParams.offsets[" + std::to_string(i) +
                    "] is out of range: allowed finite [x, y] in metres");
  }
};

/// One control step's input: every robot's scan, odometry pose and velocity, [0] the leader.
template <typename S = double>
struct FormationInput {
  const ScanView<S>* scans = nullptr;   ///< n scans (body frame).
  const Pose2<S>* poses = nullptr;      ///< n odometry poses (W).
  const Vec3<S>* velocities = nullptr;  ///< n measured velocities [vx, vy, omega] (W).
  Vec2<S> v_cmd_B = Vec2<S>::Zero();    ///< The operator's (delayed) command, leader body frame [m/s].
};

template <typename S = double>
class FormationController {
 public:
  explicit FormationController(const FormationControllerParams<S>& p)
      : p_((p.validate(), p)),
        n_(1 + p.offsets.size()),
        leader_(p.leader),
        leader_tracker_(p.leader.tracker_in_use(p.leader_tracker), p.robot),
        trail_(p.trail_slots()),
        neighbours_(n_),
        follower_out_(p.offsets.size()) {
    const std::vector<S> arcs = column_arcs(p.offsets, p.leader.formation.column_spacing);
    followers_.reserve(p.offsets.size());
    for (std::size_t i = 0; i < p.offsets.size(); ++i) {
      FollowerParams<S> fp = p.follower_params();
      fp.offset = p.offsets[i];
      fp.column_arc = arcs[i];
      if (!trail_)  // Eq. (16) for the whole formation (trail_sight, if the strategy has it)
        fp.strategy.stages = fp.strategy.stages.without(Stage::trail);
      followers_.emplace_back(fp);
    }
  }

  /// Restarts every controller at rest at `poses` (n of them, [0] the leader).
  void reset(const Pose2<S>* poses) {
    leader_.reset();
    leader_tracker_.reset(p_.leader_heading);
    for (std::size_t i = 0; i < followers_.size(); ++i) followers_[i].reset(poses[1 + i]);
    braking_ = false;
    looking_ = false;
    look_yaw_ = p_.leader_heading;
  }

  /// One control step. While braking, the leader still runs (its indices and haptics stay live)
  /// with a zero command, and every robot's reference stays at rest. Status: the worst of every
  /// robot's; when the leader rejects its input every robot brakes.
  Status step(const FormationInput<S>& in) {
    LeaderInput<S> li;
    li.scan = in.scans[0];
    li.robots = others(in.poses, 0);
    li.robot_count = n_ - 1;
    li.v_cmd_B = braking_ ? Vec2<S>::Zero() : in.v_cmd_B;
    li.pose = in.poses[0];
    li.v_W = in.velocities[0].template head<2>();
    lo_ = leader_.step(li);
    status_ = lo_.status;
    if (!is_ok(lo_.status)) {
      stop();
      return status_;
    }
    if (braking_)
      leader_tracker_.set_reference(Vec2<S>::Zero(), std::numeric_limits<S>::quiet_NaN());
    else
      leader_tracker_.set_reference(lo_.v_L_W, leader_yaw(li.pose.theta));
    if (lo_.escape_entered) reset_integral();  // Eq. (37)
    ls_.pose = li.pose;
    ls_.v_W = lo_.v_L_W;
    ls_.omega = in.velocities[0](2);
    if (looking_) {  // the leader turns alone: the formation keeps its heading (Eqs. (16)-(17))
      ls_.pose.theta = p_.leader_heading;
      ls_.omega = S(0);
    }
    ls_.sigma = lo_.sigma;
    // “The followers keep the side the leader last took”: the side the leader last took, also once its
    // obstacle is out of its range (the rear rows of a large formation reach the obstacle after the leader
    // has left it)
    ls_.k_chi = lo_.k_chi;
    if (std::isfinite(lo_.w_obs)) ls_.w_obs = lo_.w_obs;
    if (!std::isnan(lo_.w_ahead)) ls_.w_ahead = lo_.w_ahead;
    ls_.v_nominal_W = lo_.v_nominal_W;
    for (std::size_t i = 0; i < followers_.size(); ++i) {
      if (braking_) {
        followers_[i].brake();
        continue;
      }
      FollowerInput<S> fi;
      fi.scan = in.scans[1 + i];
      fi.pose = in.poses[1 + i];
      fi.leader = ls_;
      fi.robots = others(in.poses, 1 + i);
      fi.robot_count = n_ - 1;
      follower_out_[i] = followers_[i].step_formation(fi);  // sets the torque loop's reference
      status_ = worst(status_, follower_out_[i].status);
    }
    return status_;
  }

  /// One torque-loop step of robot i (0 the leader) with its measured pose q and velocity qdot (W).
  TorqueOutput<S> step_torque(std::size_t i, const Vec3<S>& q, const Vec3<S>& qdot) {
    return i == 0 ? leader_tracker_.step(q, qdot) : followers_[i - 1].step_torque(q, qdot);
  }

  /// The link is lost (on) or back (off). On: at once every robot's velocity reference goes to zero
  /// (heading held) and the integral states are reset as on a mode switch (Eq. (37)); until it is
  /// off the leader ignores the command and the followers hold still.
  void set_braking(bool on) {
    if (on && !braking_) reset_integral();
    braking_ = on;
    if (on) stop();
  }
  bool braking() const { return braking_; }

  /// Eq. (37) for every robot: the ANFTSMC integral states to zero.
  void reset_integral() {
    leader_tracker_.reset_integral();
    for (auto& f : followers_) f.reset_integral();
  }

  std::size_t robots() const { return n_; }
  /// The followers hold trail slots (“The followers' slots lie along the leader's trail”) rather than Eq.
  /// (16)'s.
  bool trail_slots() const { return trail_; }
  /// The worst status of the last step over every robot.
  Status status() const { return status_; }
  const LeaderOutput<S>& leader_output() const { return lo_; }
  /// Follower i's output of the last step (i from 0); not updated while braking.
  const FollowerOutput<S>& follower_output(std::size_t i) const { return follower_out_[i]; }
  /// The leader's state as the followers received it in the last step.
  const LeaderState<S>& leader_state() const { return ls_; }
  int escape_activations() const { return leader_.escape_activations(); }
  const LeaderController<S>& leader() const { return leader_; }
  const FormationControllerParams<S>& params() const { return p_; }

 private:
  /// The yaw the leader's torque loop holds: the formation's heading, except that in ESCAPE the leader
  /// turns to see where it would retreat (LeaderOutput::look_yaw_W, the unseen_space stage: “turn
  /// first, then back up”), and turns back once in ASSIST. It turns only while the turn is clear
  /// (LeaderOutput::turn_clear), else it holds the yaw it has.
  S leader_yaw(S theta) {
    if (std::isfinite(lo_.look_yaw_W)) {
      look_yaw_ = lo_.look_yaw_W;
      looking_ = true;
    } else if (looking_ && lo_.mode == Mode::assist) {
      look_yaw_ = p_.leader_heading;
      if (std::abs(wrap_angle(theta - p_.leader_heading)) < S(0.02)) looking_ = false;
    }
    if (!looking_) return p_.leader_heading;
    return lo_.turn_clear ? look_yaw_ : theta;
  }

  /// Every robot's velocity reference to rest, heading held.
  void stop() {
    leader_tracker_.set_reference(Vec2<S>::Zero(), std::numeric_limits<S>::quiet_NaN());
    for (auto& f : followers_) f.brake();
  }
  /// The other robots' poses as robot i sees them (the formation network).
  const Pose2<S>* others(const Pose2<S>* poses, std::size_t i) {
    std::size_t k = 0;
    for (std::size_t j = 0; j < n_; ++j)
      if (j != i) neighbours_[k++] = poses[j];
    return neighbours_.data();
  }

  FormationControllerParams<S> p_;
  std::size_t n_;
  LeaderController<S> leader_;
  VelocityTracker<S> leader_tracker_;
  std::vector<FollowerController<S>> followers_;
  bool trail_;
  bool looking_ = false;  ///< the leader has turned away from the formation's heading (leader_yaw())
  S look_yaw_ = S(0);
  std::vector<Pose2<S>> neighbours_;
  std::vector<FollowerOutput<S>> follower_out_;
  LeaderOutput<S> lo_{};
  LeaderState<S> ls_{};
  Status status_ = Status::ok;
  bool braking_ = false;
};

}  // namespace imavm
