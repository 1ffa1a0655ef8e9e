#pragma once
/// @file follower_controller.hpp
/// A follower's controller: at the formation rate (20 Hz) the formation reference through the
/// modulation (Eqs. (16)-(18), (51)-(53)); at the torque rate the ANFTSMC (Eqs. (54)-(59)) on
/// that reference. step_formation() and step_torque() neither allocate nor throw; unusable input
/// yields a zero reference (the robot brakes) and a negative status.

#include <array>
#include <cstddef>

#include "imavm/control/shared_control_params.hpp"
#include "imavm/control/strategies/imavm.hpp"
#include "imavm/control/strategy.hpp"
#include "imavm/formation/directional_gain.hpp"
#include "imavm/formation/formation.hpp"
#include "imavm/formation/leader_side.hpp"
#include "imavm/formation/slew_limit.hpp"
#include "imavm/formation/trail_steering.hpp"
#include "imavm/perception/obstacle_memory.hpp"
#include "imavm/perception/obstacle_tracker.hpp"
#include "imavm/perception/perception.hpp"
#include "imavm/perception/team_filter.hpp"
#include "imavm/safety/safety_filter.hpp"
#include "imavm/shaping/modulation.hpp"
#include "imavm/tracking/velocity_tracker.hpp"

namespace imavm {

/// A follower's Params: the formation's shared blocks (the leader's, SharedControlParams) and its
/// own.
template <typename S = double>
struct FollowerParams : SharedControlParams<S> {
  Vec2<S> offset = Vec2<S>(-1.0, 0.8);  ///< l_i0 of Eq. (16), leader frame [m].
  /// Arc length behind the leader in single file (“The followers' slots lie along the leader's trail”;
  /// column_arcs() over the whole formation) [m], >= 0; 0: formation.column_spacing.
  S column_arc = S(0);
  VelocityTrackerParams<S> tracker{};
  MecanumParams<S> robot{};
  ObstacleMemoryParams<S>
      memory{};  ///< For the trail's sight tests (“A follower remembers what a teammate hides”).

  void validate() const {
    if (!offset.allFinite())
      throw Error("FollowerParams.offset is out of range: allowed finite [x, y] in metres");
    check_non_negative("FollowerParams", "column_arc", column_arc, "m");
    this->validate_shared("FollowerParams");
    memory.validate();
    tracker.validate();
    robot.validate();
  }
};

template <typename S = double>
struct FollowerInput {
  ScanView<S> scan{};
  Pose2<S> pose{};
  LeaderState<S> leader{};
  /// The other robots' poses (the leader's included), which the safety filter keeps clear of;
  /// none by default. Not owned; read during step_formation() only.
  const Pose2<S>* robots = nullptr;
  std::size_t robot_count = 0;
};

template <typename S = double>
struct FollowerOutput {
  Status status = Status::ok;
  Vec2<S> p_d_W = Vec2<S>::Zero();     ///< Eq. (16).
  Vec2<S> p_ref_W = Vec2<S>::Zero();   ///< Where it steers: p_d, or a trail point in sight (“The followers'
                                       ///< slots lie along the leader's trail”).
  Vec2<S> e_p_W = Vec2<S>::Zero();     ///< p_ref - p_i.
  Vec2<S> v_ff_W = Vec2<S>::Zero();    ///< Eq. (17).
  Vec2<S> v_raw_W = Vec2<S>::Zero();   ///< Eq. (52).
  Vec2<S> v_safe_W = Vec2<S>::Zero();  ///< Eq. (53).
  S k_p_star = S(0);                   ///< Eq. (51).
  S column =
      S(0);  ///< “The followers' slots lie along the leader's trail”: 0 in formation, 1 in single file.
  bool on_trail =
      false;  ///< “The followers' slots lie along the leader's trail”: slot hidden, steering for the trail.
  bool giving_way = false;  ///< “The followers' slots lie along the leader's trail”: in the leader's way,
                            ///< moving on ahead of it.
  S give_way =
      S(0);  ///< “A follower's reference changes continuously”: the give-way rule's weight, in [0, 1].
  int k_chi = 1;
  FieldSample<S> field{};
  ModulationFrame<S> modulation{};
  SafetyOutput<S> safety{};
};

template <typename S = double>
class FollowerController {
 public:
  explicit FollowerController(const FollowerParams<S>& p = {})
      : p_((p.validate(), p)),
        perception_(p.linking_in_use(), p.max_beams, p.max_points),
        team_(p.max_beams),
        visibility_(p.visibility, p.max_beams, p.max_points, p.strategy.has(Stage::unseen_space)),
        trail_(trail_params(p)),
        chirality_(p.modulation, p.dt, p.strategy.has(Stage::early_intent)),
        tracker_(p.tracker_in_use(p.tracker), p.robot),
        movers_(p.movers, p.max_beams, p.tracks_obstacles()),
        orca_(p.orca, p.dt),
        safety_(p.safety_in_use(), p.dt) {}

  void reset(const Pose2<S>& pose) {
    visibility_.reset();
    movers_.reset();
    orca_.reset();
    heading_ = HeadingTracker<S>();
    heading_.reset(pose.theta);
    chirality_.reset();
    trail_.reset();
    tracker_.reset(pose.theta);
  }

  /// Formation-rate step: the paper's follower pipeline, Eqs. (16)-(18), (51)-(53), with the
  /// strategy's stages in brackets. Sets the torque loop's reference (ANFTSMC, Eqs. (54)-(59)).
  FollowerOutput<S> step_formation(const FollowerInput<S>& in) {
    FollowerOutput<S> o;
    o.k_chi = chirality_.k_chi();
    const LeaderState<S>& L = in.leader;
    if (!in.pose.p_W.allFinite() || !std::isfinite(in.pose.theta) || !L.pose.p_W.allFinite() ||
        !std::isfinite(L.pose.theta) || !L.v_W.allFinite() || !std::isfinite(L.omega) ||
        !std::isfinite(L.sigma)) {
      return safe(o, Status::non_finite_input);
    }
    const Status st = sense(in);  // scan [team_filter] -> virtual linking (14) -> P_aug
    if (!is_ok(st)) return safe(o, st);
    slot(in, o);  // (16)-(17) [trail | trail_sight, obstacle_memory, give_way]
    const S theta_h = heading_.update(Vec2<S>(o.v_ff_W + p_.formation.k_p * o.e_p_W), in.pose.theta);
    o.field = perception_.field_at(p_.field, in.pose.p_W, theta_h);  // (13), (15)
    pull(in.pose.p_W, o);                                            // (51)-(52) [directional_gain]
    shape(in, o);                                                    // (19), (53) [leader_side]
    o.v_safe_W = saturate_norm(o.v_safe_W, p_.formation.max_speed);
    if (p_.strategy.has(Stage::slew_limit))  // [slew_limit] by at most accel_max dt from the last reference
      o.v_safe_W = slew_limited(tracker_.reference(), o.v_safe_W, p_.formation.accel_max, p_.dt);
    if (p_.strategy.has(Stage::safety_filter)) {
      const auto& pts = visibility_.with_unknown(perception_.augmented());  // [unseen_space]
      // [moving_obstacles] the closing speeds in the barrier; and giving way (as the leader)
      const bool relative = p_.strategy.has(Stage::moving_obstacles);
      std::array<HalfPlane<S>, kMaxGiveWay> give{};
      const int n_give = relative
                             ? moving_half_planes(movers_.tracker(), in.pose, tracker_.reference(),
                                                  std::hypot(p_.safety.half_length, p_.safety.half_width),
                                                  p_.orca, p_.dt, give.data(), kMaxGiveWay)
                             : 0;
      o.safety = safety_.filter(o.v_safe_W, in.pose, pts.data(), pts.size(), in.robots, in.robot_count,
                                relative ? movers_.points() : nullptr, movers_.count(), give.data(), n_give);
      o.v_safe_W = o.safety.v_W;
    }
    tracker_.set_reference(o.v_safe_W, L.pose.theta);  // (54)-(59) at the torque rate
    o.status = o.safety.feasible ? st : worst(st, Status::blocked);
    return o;
  }

  /// Torque-rate step (ANFTSMC) with the measured pose and generalized velocity.
  TorqueOutput<S> step_torque(const Vec3<S>& q, const Vec3<S>& qdot) { return tracker_.step(q, qdot); }

  /// Link lost: brake to rest (zero velocity reference, heading held) until the next step_formation().
  void brake() { tracker_.set_reference(Vec2<S>::Zero(), std::numeric_limits<S>::quiet_NaN()); }

  /// Eq. (37), called when the leader enters ESCAPE.
  void reset_integral() { tracker_.reset_integral(); }

  const FollowerParams<S>& params() const { return p_; }
  const VelocityTracker<S>& tracker() const { return tracker_; }

 private:
  /// The scan with the teammates' returns dropped (the team_filter stage: all of them, kept apart
  /// by the safety filter's robot barriers; else, as published, the leader's alone), through the
  /// perception of the leader's: points, virtual linking (14), P_aug.
  Status sense(const FollowerInput<S>& in) {
    const bool whole_team = p_.strategy.has(Stage::team_filter);
    const ScanView<S> own =
        team_.apply(in.scan.canonical(), in.pose, whole_team ? in.robots : &in.leader.pose,
                    whole_team ? in.robot_count : 1,
                    {p_.safety.half_length, p_.safety.half_width, p_.formation.team_margin});
    movers_.update(own, in.scan.canonical(), in.pose, p_.dt);  // [moving_obstacles]
    return perception_.sense(
        visibility_.update(own, in.pose, p_.dt, p_.safety.half_length, p_.safety.half_width,
                           p_.safety.d_safe),  // [unseen_space] blind beams from memory
        in.pose);
  }

  /// Eqs. (16)-(17): the slot p_d, its feedforward v_ff and the error e_p; the trail stages may
  /// lay the slot along the leader's trail or steer for a trail point in sight (trail_steering.hpp).
  void slot(const FollowerInput<S>& in, FollowerOutput<S>& o) {
    const LeaderState<S>& L = in.leader;
    const S sigma = clamp(L.sigma, p_.formation.sigma_min, S(1));
    SlotReference<S> r;
    r.p_d_W = r.p_ref_W = desired_position(L.pose.p_W, L.pose.theta, sigma, p_.offset);
    r.v_ff_W = feedforward_velocity(L.v_W, L.omega, L.pose.theta, sigma, p_.offset);
    r.e_p_W = r.p_ref_W - in.pose.p_W;
    if (trail_.active()) {
      const auto& pts = perception_.augmented();
      trail_.steer(L, in.scan.canonical(), in.pose, perception_.points(), pts.data(), pts.size(), r);
    }
    o.p_d_W = r.p_d_W;
    o.p_ref_W = r.p_ref_W;
    o.v_ff_W = r.v_ff_W;
    o.e_p_W = r.e_p_W;
    o.column = r.column;
    o.on_trail = r.on_trail;
    o.giving_way = r.giving_way;
    o.give_way = r.give_way;
  }

  /// Eqs. (51)-(52): v_raw = v_ff + k_p* e_p, k_p* = k_p / (1 + lambda_c |F_env|); Eq. (18) (k_p)
  /// for a strategy without the compliant gain. With the directional_gain stage the compliance
  /// relaxes only the pull *into* the obstacles: a correction that leads away from them
  /// (e_p . n >= 0) keeps the full gain, otherwise a follower pressed against a wall could never
  /// be pulled off it (k_p* -> 0 exactly where the correction is needed), and so does the braking
  /// of a follower ahead of its slot (compliant_reference). A trail point in sight is clear of the
  /// obstacles by construction: full gain.
  void pull(const Vec2<S>& p_i, FollowerOutput<S>& o) const {
    const FormationParams<S>& f = p_.formation;
    if (!p_.strategy.compliant_gain) {
      o.k_p_star = f.k_p;
      o.v_raw_W = raw_reference(f, o.v_ff_W, o.p_d_W, p_i, o.k_p_star);
      return;
    }
    if (p_.strategy.has(Stage::directional_gain)) {  // [directional_gain]
      o.k_p_star = directional_gain(f, o.e_p_W, o.field, o.on_trail);
      o.v_raw_W = compliant_reference(f, o.v_ff_W, o.e_p_W, o.k_p_star);
      return;
    }
    o.k_p_star = o.on_trail ? f.k_p : compliant_gain(f, o.field.F_env_W);
    o.v_raw_W = saturate_norm(Vec2<S>(o.v_ff_W + o.k_p_star * o.e_p_W), f.max_speed);
  }

  /// Eq. (53): v_safe = M v_raw, M on the follower's own chirality (19) or, with the leader_side
  /// stage, the leader's. Steering for a trail point in sight, the straight way there is clear
  /// by trail_clearance: no vortex takes it round to either side, and M keeps the normal of
  /// Theorem 2. The baselines shape as they were published.
  void shape(const FollowerInput<S>& in, FollowerOutput<S>& o) {
    const LeaderState<S>& L = in.leader;
    switch (p_.strategy.shaping) {
      case Shaping::chiral_modulation:
      case Shaping::symmetric_modulation: {
        const bool chiral = p_.strategy.shaping == Shaping::chiral_modulation;
        if (chiral) {
          o.k_chi = chirality_.update(o.field.n_W, o.v_raw_W, o.field.has_obstacle());
          if (p_.strategy.has(Stage::leader_side))
            o.k_chi = follower_chirality(o.k_chi, L.k_chi);  // [leader_side]
        }
        const ModulationVariant variant = !chiral      ? ModulationVariant::symmetric
                                          : o.on_trail ? ModulationVariant::straight
                                                       : ModulationVariant::chiral;
        o.modulation = modulation_matrix(p_.modulation, o.field, o.k_chi, o.v_raw_W, variant);
        o.v_safe_W = modulated_velocity(p_.modulation, o.field, o.modulation, o.v_raw_W, variant);
        break;
      }
      case Shaping::repulsion:
        o.v_safe_W = apf_velocity(o.v_raw_W, o.field.F_env_W, p_.k_apf, p_.formation.max_speed);
        break;
      case Shaping::velocity_obstacles: {
        const auto& pts = perception_.augmented();
        o.v_safe_W = orca_.filter(o.v_raw_W, in.pose, std::hypot(p_.safety.half_length, p_.safety.half_width),
                                  p_.formation.max_speed, pts.data(), pts.size(), in.robots, in.robot_count,
                                  &movers_.tracker());
        break;
      }
      case Shaping::none:
        o.v_safe_W = o.v_raw_W;
        break;
    }
  }

  FollowerOutput<S>& safe(FollowerOutput<S>& o, Status st) {
    o.status = st;
    tracker_.set_reference(Vec2<S>::Zero(), std::numeric_limits<S>::quiet_NaN());
    return o;
  }

  static TrailSteeringParams<S> trail_params(const FollowerParams<S>& p) {
    TrailSteeringParams<S> t;
    t.formation = p.formation;
    t.offset = p.offset;
    t.column_arc = p.column_arc;
    t.dt = p.dt;
    t.memory = p.memory;
    t.trail = p.strategy.has(Stage::trail);
    t.sight = !t.trail && p.strategy.has(Stage::trail_sight);
    t.remember = p.strategy.has(Stage::obstacle_memory);
    t.give_way = p.strategy.has(Stage::give_way);
    return t;
  }

  FollowerParams<S> p_;
  ObstaclePerception<S> perception_;
  TeamFilter<S> team_;
  VisibilityMemory<S> visibility_;
  TrailSteering<S> trail_;
  HeadingTracker<S> heading_{};
  ChiralitySelector<S> chirality_;
  VelocityTracker<S> tracker_;
  MovingObstacles<S> movers_;
  VelocityObstacleFilter<S> orca_;
  SafetyFilter<S> safety_;
};

}  // namespace imavm
