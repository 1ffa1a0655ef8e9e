#pragma once
/// @file follower_controller.hpp
/// A follower's controller: at the formation rate (20 Hz) the formation reference through the
/// modulation (Eqs. (16)-(18), (51)-(53)); at the torque rate the ANFTSMC (Eqs. (54)-(59)) on
/// that reference. step_formation() and step_torque() neither allocate nor throw; unusable input
/// yields a zero reference (the robot brakes) and a negative status.

#include <cstddef>

#include "imavm/formation.hpp"
#include "imavm/leader_trail.hpp"
#include "imavm/modulation.hpp"
#include "imavm/obstacle_memory.hpp"
#include "imavm/perception.hpp"
#include "imavm/safety_filter.hpp"
#include "imavm/shared_control_params.hpp"
#include "imavm/strategies/imavm.hpp"
#include "imavm/strategy.hpp"
#include "imavm/team_filter.hpp"
#include "imavm/velocity_tracker.hpp"

namespace imavm {

/// A follower's Params: the formation's shared blocks (the leader's, SharedControlParams) and its
/// own.
template <typename S = double>
struct FollowerParams : SharedControlParams<S> {
  Vec2<S> offset = Vec2<S>(-1.0, 0.8);  ///< l_i0 of Eq. (16), leader frame [m].
  /// Arc length behind the leader in single file (point 50; column_arcs() over the whole
  /// formation) [m], >= 0; 0: formation.column_spacing.
  S column_arc = S(0);
  VelocityTrackerParams<S> tracker{};
  MecanumParams<S> robot{};
  ObstacleMemoryParams<S> memory{};  ///< For the trail's sight tests (point 65).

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

/// What the follower knows of the leader (over the formation network).
template <typename S = double>
struct LeaderState {
  Pose2<S> pose{};
  Vec2<S> v_W = Vec2<S>::Zero();  ///< v_L of Eq. (17), world frame.
  S omega = S(0);                 ///< omega_L [rad/s].
  S sigma = S(1);                 ///< Current formation scaling.
  int k_chi = 0;                  ///< The side the leader last took (Eq. (19)), 0: not known: the
                                  ///< followers turn the same way (docs/equations.md points 47, 61).
  /// The leader's velocity before its safety filter (Eq. (39)); NaN when not known. Where it
  /// backs up towards the followers they give way along the trail (point 50).
  Vec2<S> v_nominal_W = Vec2<S>::Constant(std::numeric_limits<S>::quiet_NaN());
  /// The passage width w_obs of Eq. (48) at the leader [m]; +inf when not known (never narrow).
  S w_obs = std::numeric_limits<S>::infinity();
  /// The passage width ahead of the leader (passage_width_ahead()) [m]; +inf when not known.
  S w_ahead = std::numeric_limits<S>::infinity();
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
  Vec2<S> p_ref_W = Vec2<S>::Zero();   ///< Where it steers: p_d, or a trail point in sight (point 50).
  Vec2<S> e_p_W = Vec2<S>::Zero();     ///< p_ref - p_i.
  Vec2<S> v_ff_W = Vec2<S>::Zero();    ///< Eq. (17).
  Vec2<S> v_raw_W = Vec2<S>::Zero();   ///< Eq. (52).
  Vec2<S> v_safe_W = Vec2<S>::Zero();  ///< Eq. (53).
  S k_p_star = S(0);                   ///< Eq. (51).
  S column = S(0);                     ///< Point 50: 0 in formation, 1 in single file.
  bool on_trail = false;               ///< Point 50: slot hidden, steering for the trail.
  bool giving_way = false;             ///< Point 50: in the leader's way, moving on ahead of it.
  S give_way = S(0);                   ///< Point 64: the give-way rule's weight, in [0, 1].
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
        memory_(p.memory),
        chirality_(p.modulation, p.dt, p.strategy.has(Stage::early_intent)),
        tracker_(p.tracker_in_use(p.tracker), p.robot),
        safety_(p.safety, p.dt) {}

  void reset(const Pose2<S>& pose) {
    heading_ = HeadingTracker<S>();
    heading_.reset(pose.theta);
    chirality_.reset();
    memory_.reset();
    tracker_.reset(pose.theta);
    trail_.reset();
    column_ = hemmed_ = S(0);
  }

  /// Formation-rate step: Eqs. (16)-(18), (51)-(53). Sets the torque loop's reference.
  FollowerOutput<S> step_formation(const FollowerInput<S>& in) {
    FollowerOutput<S> o;
    o.k_chi = chirality_.k_chi();
    const LeaderState<S>& L = in.leader;
    if (!in.pose.p_W.allFinite() || !std::isfinite(in.pose.theta) || !L.pose.p_W.allFinite() ||
        !std::isfinite(L.pose.theta) || !L.v_W.allFinite() || !std::isfinite(L.omega) ||
        !std::isfinite(L.sigma)) {
      return safe(o, Status::non_finite_input);
    }
    // point 51: the returns on the teammates are dropped (with team barriers: all of them, kept
    // apart by the safety filter; else, as published, the other followers seen, the leader dropped)
    const bool whole_team = p_.strategy.has(Stage::team_filter);
    const Status st = perception_.sense(
        team_.apply(in.scan.canonical(), in.pose, whole_team ? in.robots : &L.pose,
                    whole_team ? in.robot_count : 1,
                    {p_.safety.half_length, p_.safety.half_width, p_.formation.team_margin}),
        in.pose);
    if (!is_ok(st)) return safe(o, st);

    const S sigma = clamp(L.sigma, p_.formation.sigma_min, S(1));
    const bool on_trail = p_.strategy.has(Stage::trail);
    const bool sight = !on_trail && p_.strategy.has(Stage::trail_sight);
    // what a teammate hides, for the sight tests of the trail (none without them)
    if ((on_trail || sight) && p_.strategy.has(Stage::obstacle_memory))
      memory_.update(in.scan.canonical(), in.pose, perception_.points(), p_.dt);
    if (on_trail) {
      trail_slot(L, in.pose.p_W, o);
    } else {
      o.p_d_W = o.p_ref_W = desired_position(L.pose.p_W, L.pose.theta, sigma, p_.offset);
      o.v_ff_W = feedforward_velocity(L.v_W, L.omega, L.pose.theta, sigma, p_.offset);
      if (sight) sight_of_trail(L, in.pose.p_W, o);
    }
    o.e_p_W = o.p_ref_W - in.pose.p_W;
    if ((on_trail || sight) && p_.strategy.has(Stage::give_way)) give_way(L, in.pose.p_W, o);
    const S theta_h = heading_.update(Vec2<S>(o.v_ff_W + p_.formation.k_p * o.e_p_W), in.pose.theta);
    o.field = perception_.field_at(p_.field, in.pose.p_W, theta_h);
    if (!p_.strategy.compliant_gain) {
      o.k_p_star = p_.formation.k_p;
      o.v_raw_W = raw_reference(p_.formation, o.v_ff_W, o.p_d_W, in.pose.p_W, o.k_p_star);
    } else {
      // Eq. (51) and (52). With the directional_gain stage the compliance relaxes only the pull
      // *into* the obstacles: a correction that leads away from them (e_p . n >= 0) keeps the full
      // gain, otherwise a follower pressed against a wall could never be pulled off it (k_p* -> 0
      // exactly where the correction is needed), and so does the braking of a follower ahead of
      // its slot (compliant_reference). A trail point in sight is clear of the obstacles by
      // construction: full gain.
      const bool directional = p_.strategy.has(Stage::directional_gain);
      const bool away = directional && o.e_p_W.dot(o.field.n_W) >= S(0) && o.field.has_obstacle();
      o.k_p_star = o.on_trail || away ? p_.formation.k_p : compliant_gain(p_.formation, o.field.F_env_W);
      o.v_raw_W = directional
                      ? compliant_reference(p_.formation, o.v_ff_W, o.e_p_W, o.k_p_star)
                      : saturate_norm(Vec2<S>(o.v_ff_W + o.k_p_star * o.e_p_W), p_.formation.max_speed);
    }
    switch (p_.strategy.shaping) {
      case Shaping::chiral_modulation:
      case Shaping::symmetric_modulation: {
        const bool chiral = p_.strategy.shaping == Shaping::chiral_modulation;
        if (chiral) {
          o.k_chi = chirality_.update(o.field.n_W, o.v_raw_W, o.field.has_obstacle());
          if (p_.strategy.has(Stage::leader_side) && (L.k_chi == 1 || L.k_chi == -1))
            o.k_chi = L.k_chi;  // the leader's side
        }
        // steering for a trail point in sight, the straight way there is clear by
        // trail_clearance: no vortex takes it round to either side, and M keeps the normal of
        // Theorem 2
        o.modulation = modulation_matrix(p_.modulation, o.field, o.k_chi, o.v_raw_W,
                                         !chiral      ? ModulationVariant::symmetric
                                         : o.on_trail ? ModulationVariant::straight
                                                      : ModulationVariant::chiral);
        o.v_safe_W = o.modulation.M * o.v_raw_W;
        break;
      }
      case Shaping::repulsion:
        o.v_safe_W = apf_velocity(o.v_raw_W, o.field.F_env_W, p_.k_apf, p_.formation.max_speed);
        break;
      case Shaping::none:
        o.v_safe_W = o.v_raw_W;
        break;
    }
    o.v_safe_W = saturate_norm(o.v_safe_W, p_.formation.max_speed);
    // the command changes from the reference last given by at most accel_max dt
    if (p_.strategy.has(Stage::slew_limit)) {
      const Vec2<S>& last = tracker_.reference();
      o.v_safe_W = last + saturate_norm(Vec2<S>(o.v_safe_W - last), p_.formation.accel_max * p_.dt);
    }
    if (p_.strategy.has(Stage::safety_filter)) {
      const auto& pts = perception_.augmented();
      o.safety = safety_.filter(o.v_safe_W, in.pose, pts.data(), pts.size(), in.robots, in.robot_count);
      o.v_safe_W = o.safety.v_W;
    }
    tracker_.set_reference(o.v_safe_W, L.pose.theta);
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
  /// Point 50: the slot laid along the leader's trail. The follower's arc length behind the
  /// leader blends from -l_x (in formation) to its column_arc (single file) as the column factor
  /// c goes 0 -> 1; c follows, at the rate beta of Eq. (50), whether the trail from the leader to
  /// trail_lookahead behind the slot met a passage narrower than the formation at sigma_min.
  /// Across the trail's tangent it stands (1 - c) sigma l_y off, sigma the smallest the trail
  /// recorded from trail_lookahead ahead of the slot to the slot. Feedforward: the leader's speed
  /// along its trail, carried along the tangent at the slot; the smaller of its actual and its
  /// nominal speed (before its safety filter), so that a leader that means to back up towards the
  /// followers, and is held by them, has them give way.
  void trail_slot(const LeaderState<S>& L, const Vec2<S>& p_i, FollowerOutput<S>& o) {
    const FormationParams<S>& f = p_.formation;
    const S s_form = std::max(-p_.offset.x(), S(0));
    const S s_col = p_.column_arc > S(0) ? p_.column_arc : f.column_spacing;
    const bool narrow = std::min(L.w_obs, L.w_ahead) - f.d_off < f.sigma_min * f.w_nom;
    trail_.update(L.pose.p_W, L.pose.theta, L.sigma, narrow, f.trail_spacing, f.trail_erase,
                  std::max(s_form, s_col) + S(2) * f.column_spacing);
    S sig;
    bool narrow_ahead;
    trail_.scan(S(0), std::max(s_form, s_col) + f.trail_lookahead, sig, narrow_ahead);
    auto clear = [this](const Vec2<S>& a, const Vec2<S>& b) { return way_clear(a, b); };
    // the slot laid off the trail at arc length a, lateral offset l: off the trail only as far as
    // the way there is clear (the trail itself is: the leader passed) and the leader stays in
    // sight from the slot; returns the lateral offset kept
    const TrailSample<S> lead = trail_.sample(S(0), f.trail_chord);
    const S ahead = std::max(p_.offset.x(), S(0));  // a slot beside the leader stays on its tangent
    auto lay = [&](S a, S l, TrailSample<S>& q, Vec2<S>& base, Vec2<S>& left) {
      q = trail_.sample(a, f.trail_chord);
      base = q.p_W + ahead * lead.t_W;
      left = Vec2<S>(-q.t_W.y(), q.t_W.x());
      for (int k = 1; l != S(0); ++k) {
        const Vec2<S> slot = base + l * left;
        if (clear(base, slot) && clear(slot, L.pose.p_W)) break;
        l = k < 4 ? l * S(0.5) : S(0);
      }
      return l;
    };
    // a follower whose own formation slot is hemmed in (kept less than half its lateral offset)
    // goes into single file as well, until 1 s after: otherwise two of one row could meet on the
    // trail
    TrailSample<S> q;
    Vec2<S> base, left;
    S sig_form;
    bool unused;
    trail_.scan(std::max(s_form - f.trail_lookahead, S(0)), s_form, sig_form, unused);
    const S l_form = clamp(sig_form, f.sigma_min, S(1)) * p_.offset.y();
    S lateral = lay(s_form, l_form, q, base, left);
    if (std::abs(lateral) < S(0.5) * std::abs(l_form))
      hemmed_ = S(1);
    else
      hemmed_ = std::max(hemmed_ - p_.dt, S(0));
    column_ += f.beta * ((narrow_ahead || hemmed_ > S(0) ? S(1) : S(0)) - column_);
    const S s = (S(1) - column_) * s_form + column_ * s_col;
    if (column_ != S(0)) {  // else the slot is the formation slot just laid
      trail_.scan(std::max(s - f.trail_lookahead, S(0)), s, sig, narrow_ahead);
      const S sigma = clamp(sig, f.sigma_min, S(1));
      lateral = lay(s, (S(1) - column_) * sigma * p_.offset.y(), q, base, left);
    }
    o.p_d_W = base + lateral * left;
    const S s_dot = trail_speed(L, lead.t_W);
    o.v_ff_W = s_dot * q.t_W;
    o.column = column_;
    o.p_ref_W = o.p_d_W;
    steer_in_sight(p_i, s, s_dot, o);
  }

  /// Point 62: a formation that keeps Eq. (16)'s slots (more followers than
  /// trail_max_followers) still records the leader's trail, and a follower whose slot is out of
  /// sight (the way there not clear of the obstacle points by trail_clearance) follows the trail
  /// instead of finding its own way round: from the trail's point nearest the follower it looks
  /// forward, towards the leader, one trail_spacing at a time (at most 40 looks, never past the
  /// slot's arc length), and steers for the last point in sight before the first one hidden, at
  /// the leader's speed along its trail. The target always lies ahead along the leader's way, so
  /// a follower left in a dead end the leader backed out of walks out along the trail rather than
  /// waiting at the point nearest it. In sight, the slot and feedforward are Eq. (16)-(17)'s,
  /// untouched.
  void sight_of_trail(const LeaderState<S>& L, const Vec2<S>& p_i, FollowerOutput<S>& o) {
    const FormationParams<S>& f = p_.formation;
    const S s_form = std::max(-p_.offset.x(), S(0));
    trail_.update(L.pose.p_W, L.pose.theta, L.sigma, false, f.trail_spacing, f.trail_erase,
                  s_form + S(2) * f.column_spacing);
    auto clear = [this](const Vec2<S>& a, const Vec2<S>& b) { return way_clear(a, b); };
    if (clear(p_i, o.p_d_W)) return;
    const S s_self = trail_.nearest_arc(p_i, s_form + S(50));
    bool seen = false;
    TrailSample<S> target;
    for (int k = 0; k < 40; ++k) {
      const S a = s_self - S(k) * f.trail_spacing;
      if (a < s_form && k > 0) break;
      const TrailSample<S> w = trail_.sample(std::max(a, S(0)), f.trail_chord);
      if (!clear(p_i, w.p_W)) {
        if (seen) break;
        continue;
      }
      seen = true;
      target = w;
    }
    if (seen) steer_for(target, p_i, trail_speed(L, trail_.sample(S(0), f.trail_chord).t_W), o);
  }

  /// Point 50: the trail slot o.p_d_W hidden (the way there not clear of the obstacle points by
  /// trail_clearance), steer for the point of the trail in sight that is nearest the slot, from
  /// its arc length s looking back along the trail as far as the point nearest the follower (at
  /// most 20 looks a step), at the leader's speed along its trail, s_dot.
  void steer_in_sight(const Vec2<S>& p_i, S s, S s_dot, FollowerOutput<S>& o) const {
    const FormationParams<S>& f = p_.formation;
    auto clear = [this](const Vec2<S>& a, const Vec2<S>& b) { return way_clear(a, b); };
    if (clear(p_i, o.p_d_W)) return;
    const S s_self = trail_.nearest_arc(p_i, s + S(50));
    const S stride = std::max((s_self - s) / S(20), S(0.25));
    for (S a = s; a <= s_self + stride; a += stride) {
      const TrailSample<S> w = trail_.sample(std::min(a, s_self), f.trail_chord);
      if (!clear(p_i, w.p_W)) continue;
      steer_for(w, p_i, s_dot, o);
      return;
    }
  }

  /// The leader's speed along its trail's tangent t at the leader: the smaller of its actual and
  /// its nominal (before its safety filter) speed, so that a leader that means to back up towards
  /// the followers, and is held by them, has them give way (points 50, 62).
  static S trail_speed(const LeaderState<S>& L, const Vec2<S>& t) {
    const S s_dot = L.v_W.dot(t);
    return L.v_nominal_W.allFinite() ? std::min(s_dot, L.v_nominal_W.dot(t)) : s_dot;
  }

  /// Steering for the trail point w in sight (points 50, 62): the reference is w, the feedforward
  /// the leader's trail speed s_dot (never backwards) along the straight way there.
  static void steer_for(const TrailSample<S>& w, const Vec2<S>& p_i, S s_dot, FollowerOutput<S>& o) {
    o.p_ref_W = w.p_W;
    const Vec2<S> e = w.p_W - p_i;
    const S len = e.norm(), v = std::max(s_dot, S(0));
    o.v_ff_W = len > S(1e-6) ? Vec2<S>(v * e / len) : Vec2<S>(v * w.t_W);
    o.on_trail = true;
  }

  /// Point 50: a follower standing in the way of the leader's nominal motion (within
  /// give_way_range ahead of it and give_way_width of its line) moves on ahead at the leader's
  /// nominal velocity and drops the part of its slot correction that points back at the leader;
  /// otherwise a leader that turns back along its trail (an escape, a retreat from a dead end)
  /// and the followers on that trail would each wait for the other. Point 64: the rule takes
  /// full effect in that zone, and outside it with a weight w in [0, 1] that falls linearly to 0
  /// over give_way_ramp beyond the zone's edges (and over a nominal speed of 0.05 down to 0.025
  /// m/s), so the reference is continuous in the follower's position: a follower on the zone's
  /// edge, switched in and out by its own motion, swung its reference by up to 1.5 m/s between
  /// control steps.
  void give_way(const LeaderState<S>& L, const Vec2<S>& p_i, FollowerOutput<S>& o) const {
    if (!L.v_nominal_W.allFinite()) return;
    const FormationParams<S>& f = p_.formation;
    const S vn = L.v_nominal_W.norm();
    const Vec2<S> u = L.v_nominal_W / std::max(vn, S(1e-9)), r = p_i - L.pose.p_W;
    const S a = r.dot(u), b = (r - a * u).norm();
    auto ramp = [](S x) { return clamp(x, S(0), S(1)); };
    const S g = f.give_way_ramp;
    const S w = ramp(vn / S(0.025) - S(1)) * ramp((a + g) / g) * ramp((f.give_way_range + g - a) / g) *
                ramp((f.give_way_width + g - b) / g);
    if (!(w > S(0))) return;
    o.v_ff_W += w * (L.v_nominal_W - o.v_ff_W);
    o.e_p_W -= w * std::min(o.e_p_W.dot(u), S(0)) * u;
    o.giving_way = true;
    o.give_way = w;
  }

  /// Whether the straight way from a to b is clear of this step's obstacle points by
  /// formation.trail_clearance (points 50, 62).
  bool way_clear(const Vec2<S>& a, const Vec2<S>& b) const {
    const auto& pts = perception_.augmented();
    const auto& old = memory_.recalled();  // point 65: what a teammate hides
    return segment_clear(a, b, pts.data(), pts.size(), p_.formation.trail_clearance) &&
           segment_clear(a, b, old.data(), old.size(), p_.formation.trail_clearance);
  }

  FollowerOutput<S>& safe(FollowerOutput<S>& o, Status st) {
    o.status = st;
    tracker_.set_reference(Vec2<S>::Zero(), std::numeric_limits<S>::quiet_NaN());
    return o;
  }

  FollowerParams<S> p_;
  ObstaclePerception<S> perception_;
  TeamFilter<S> team_;
  ObstacleMemory<S> memory_;
  HeadingTracker<S> heading_{};
  ChiralitySelector<S> chirality_;
  VelocityTracker<S> tracker_;
  SafetyFilter<S> safety_;
  LeaderTrail<S> trail_{};
  S column_ = S(0);  ///< Point 50's column factor c.
  S hemmed_ = S(0);  ///< Time left [s] in single file for a hemmed-in slot (point 50).
};

}  // namespace imavm
