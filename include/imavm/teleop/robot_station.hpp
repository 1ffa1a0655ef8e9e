#pragma once
/// @file teleop/robot_station.hpp
/// The robot side of Fig. 1 over any robots: a user's robots implement FormationRobots (sense:
/// scans and odometry; apply: body velocities, or wheel torques at the inner rate), and
/// RobotStation runs the whole leader + followers pipeline (FormationController) on them at the
/// control rate and returns the feedback for the master. It is a Slave of run_teleop()
/// (teleop/loop.hpp), so a user's program runs the same tick loop as imavm_sim and imavm_slave
/// with its own transport and clock.
///
/// A missing reading (sense() returns false) or a controller that rejects its input stops every
/// robot (zero velocity, heading held; Status in status()) until the readings return; so does a
/// lost link (set_braking(), from the transport's watchdog) until it is back. No command yet
/// (stamp < 0) is a zero command. control() and physics() neither allocate nor throw.

#include <cstddef>
#include <limits>
#include <vector>

#include "imavm/control/formation_controller.hpp"
#include "imavm/error.hpp"
#include "imavm/param_schema.hpp"
#include "imavm/teleop/link.hpp"

namespace imavm {

/// How a robot's base takes its commands.
enum class Actuation : int {
  body_velocity,  ///< A velocity reference per control step; the base's own wheel loop tracks it.
  wheel_torque,   ///< Wheel torques at the inner rate from the ANFTSMC of Eqs. (54)-(59).
};

/// The robots of a formation, leader first, as the robot station senses and commands them.
template <typename S = double>
class FormationRobots {
 public:
  virtual ~FormationRobots() = default;
  virtual std::size_t size() const = 0;
  virtual Actuation actuation() const { return Actuation::body_velocity; }
  /// Once per control step at time t: every robot's newest scan (body frame; the ranges must stay
  /// valid until the next call), odometry pose (W) and velocity [vx, vy, omega] (W). False when a
  /// reading is missing or stale: the station stops the robots.
  virtual bool sense(S t, ScanView<S>* scans, Pose2<S>* poses, Vec3<S>* velocities) = 0;
  /// body_velocity: robot i's velocity reference (W) [m/s] for the next control period.
  virtual void apply_velocity(std::size_t i, const Vec2<S>& v_W) = 0;
  /// wheel_torque, once per inner step: robot i's pose (W) and velocity [vx, vy, omega] (W) ...
  virtual void joint_state(std::size_t, Vec3<S>& q, Vec3<S>& qdot) {
    q.setZero();
    qdot.setZero();
  }
  /// ... and the torque loop's output: apply out.tau_wheels [N m] (zero when !is_ok(out.status)).
  virtual void apply_torque(std::size_t, const TorqueOutput<S>&) {}
};

template <typename S = double>
struct RobotStationParams {
  FormationControllerParams<S> formation{};
  S duration = std::numeric_limits<S>::infinity();  ///< done() from this time on [s], > 0.
  /// Inner (torque) steps per control step, >= 1; with Actuation::body_velocity the loop's tick is
  /// the control period divided by this.
  int control_ratio = 1;

  /// The leaves of this block (formation validates its own).
  template <class Self, class V>
  static void fields(Self& s, V& v) {
    using namespace bounds;
    v.number("duration", s.duration, "s", left_open(0, kInf), "done() from this time on");
    v.number("control_ratio", s.control_ratio, "", closed(1, 1e6), "inner (torque) steps per control step");
  }
  void validate() const {
    formation.validate();
    validate_fields(*this, "RobotStationParams");
  }
};

template <typename S = double>
class RobotStation {
 public:
  /// Throws imavm::Error when the parameters are invalid or `robots` has another size than the
  /// formation (1 + offsets).
  RobotStation(const RobotStationParams<S>& p, FormationRobots<S>& robots)
      : p_((p.validate(), p)),
        robots_(robots),
        formation_(p.formation),
        n_(formation_.robots()),
        scans_(n_),
        poses_(n_),
        velocities_(n_) {
    if (robots.size() != n_)
      throw Error("RobotStation: the robots are " + std::to_string(robots.size()) + ", the formation " +
                  std::to_string(n_) + " (1 + formation.offsets)");
  }

  /// Starts the controllers from these poses (leader first); without it the first readings do.
  void reset(const Pose2<S>* poses) {
    formation_.reset(poses);
    started_ = true;
  }
  /// The link is lost (on) or back (off): every robot stops at once, Eq. (37)'s reset, until off.
  void set_braking(bool on) {
    link_lost_ = on;
    formation_.set_braking(on || stopped_);
  }
  bool braking() const { return formation_.braking(); }

  // run_teleop's Slave
  int control_ratio() const { return p_.control_ratio; }
  /// The loop's tick [s].
  double dt() const { return double(p_.formation.leader.dt) / p_.control_ratio; }
  bool done(double t) const { return t >= double(p_.duration); }
  void sense() {}

  /// One control step at time t: reads the robots, runs the formation with the command v_cmd_B
  /// (leader body frame [m/s]; zero before the first, stamp < 0), applies the references, and
  /// returns the feedback for the master (the stamp echoed).
  MasterFeedback<S> control(S t, const Vec2<S>& v_cmd_B, S stamp, const MasterTelemetry<S>&) {
    const bool read = robots_.sense(t, scans_.data(), poses_.data(), velocities_.data());
    if (read && !started_) reset(poses_.data());
    if (read) {
      if (stopped_ && !link_lost_) formation_.set_braking(false);
      FormationInput<S> in;
      in.scans = scans_.data();
      in.poses = poses_.data();
      in.velocities = velocities_.data();
      in.v_cmd_B = stamp < S(0) ? Vec2<S>::Zero() : v_cmd_B;
      status_ = formation_.step(in);
    } else {
      status_ = Status::invalid_input;
    }
    stopped_ = !is_ok(status_);
    if (stopped_) formation_.set_braking(true);  // zero references, integrals reset (Eq. (37))
    if (robots_.actuation() == Actuation::body_velocity)
      for (std::size_t i = 0; i < n_; ++i) robots_.apply_velocity(i, reference(i));
    MasterFeedback<S> fb;
    const LeaderOutput<S>& lo = formation_.leader_output();
    if (!stopped_) {
      fb.F = lo.haptic.F_final_B;
      fb.F_target = lo.haptic.F_target_B;
      fb.mode = lo.mode;
    }
    fb.echo_stamp = stamp;
    fb.leader = poses_[0];
    return fb;
  }

  /// One inner step (wheel_torque robots): the torque loops of Eqs. (54)-(59).
  void physics(S) {
    if (robots_.actuation() != Actuation::wheel_torque || !started_) return;
    for (std::size_t i = 0; i < n_; ++i) {
      Vec3<S> q, qdot;
      robots_.joint_state(i, q, qdot);
      robots_.apply_torque(i, formation_.step_torque(i, q, qdot));
    }
  }

  /// Robot i's velocity reference of the last control step (W) [m/s]; zero while braking.
  Vec2<S> reference(std::size_t i) const {
    if (formation_.braking()) return Vec2<S>::Zero();
    return i == 0 ? formation_.leader_output().v_L_W : formation_.follower_output(i - 1).v_safe_W;
  }
  /// ok, or why the robots were stopped in the last control step.
  Status status() const { return status_; }
  bool stopped() const { return stopped_; }
  const FormationController<S>& formation() const { return formation_; }

 private:
  RobotStationParams<S> p_;
  FormationRobots<S>& robots_;
  FormationController<S> formation_;
  std::size_t n_;
  std::vector<ScanView<S>> scans_;
  std::vector<Pose2<S>> poses_;
  std::vector<Vec3<S>> velocities_;
  Status status_ = Status::ok;
  bool started_ = false, stopped_ = false, link_lost_ = false;
};

}  // namespace imavm
