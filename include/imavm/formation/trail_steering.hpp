#pragma once
/// @file trail_steering.hpp
/// The trail stages of a follower (docs/stages.md): where it steers when the leader's trail, not
/// the rigid slot of Eq. (16), is the way to go.
///  - trail: in formations of at most formation.trail_max_followers the slot is laid along the
///    leader's loop-erased trail (leader_trail.hpp), in single file through passages narrower than
///    sigma_min allows; a hidden slot is reached along the trail.
///  - trail_sight: in larger formations the slot stays Eq. (16)'s; a follower whose slot is out of
///    sight steers for the last point of the trail it can see.
///  - obstacle_memory: the sight tests also see what a teammate hid from the scan.
///  - give_way: a follower in the way of the leader's nominal motion moves on ahead of it.
/// Every reference still goes through Eqs. (51)-(53) and the safety filter. No allocation, no
/// exceptions after construction.

#include <algorithm>
#include <cmath>
#include <cstddef>

#include "imavm/formation/formation.hpp"
#include "imavm/formation/leader_trail.hpp"
#include "imavm/perception/obstacle_memory.hpp"
#include "imavm/perception/scan.hpp"

namespace imavm {

/// Where a follower steers this step, and why.
template <typename S = double>
struct SlotReference {
  Vec2<S> p_d_W = Vec2<S>::Zero();    ///< The slot: Eq. (16), or laid along the trail.
  Vec2<S> p_ref_W = Vec2<S>::Zero();  ///< Where it steers: p_d, or a trail point in sight.
  Vec2<S> v_ff_W = Vec2<S>::Zero();   ///< Eq. (17), or the leader's speed along the trail.
  Vec2<S> e_p_W = Vec2<S>::Zero();    ///< p_ref - p_i (give way drops its part towards the leader).
  S column = S(0);                    ///< 0 in formation, 1 in single file.
  bool on_trail = false;              ///< Steering for a trail point in sight.
  bool giving_way = false;            ///< In the leader's way, moving on ahead of it.
  S give_way = S(0);                  ///< The give-way rule's weight, in [0, 1].
};

/// The trail stages' parameters: the follower's (FollowerParams) and which stages run.
template <typename S = double>
struct TrailSteeringParams {
  FormationParams<S> formation{};
  Vec2<S> offset = Vec2<S>(-1.0, 0.8);  ///< l_i0 of Eq. (16) [m].
  S column_arc = S(0);                  ///< Arc length in single file [m]; 0: column_spacing.
  S dt = S(0.05);                       ///< Control period [s].
  ObstacleMemoryParams<S> memory{};
  bool trail = false, sight = false, remember = false, give_way = false;  ///< The stages.
};

template <typename S = double>
class TrailSteering {
 public:
  explicit TrailSteering(const TrailSteeringParams<S>& p) : p_(p), memory_(p.memory) {}

  /// Whether any trail stage runs (else steer() is never needed).
  bool active() const { return p_.trail || p_.sight; }

  void reset() {
    memory_.reset();
    trail_.reset();
    column_ = hemmed_ = S(0);
  }

  /// One formation step. `o` holds Eq. (16)-(17)'s slot and feedforward on entry; on return it
  /// holds where the follower steers. `scan`, `pose`, `points`: this step's canonical scan, pose and
  /// sensed points (for the memory); `pts[0..n)`: the augmented points the way must clear.
  void steer(const LeaderState<S>& L, const ScanView<S>& scan, const Pose2<S>& pose,
             const PointBuffer<S>& points, const Vec2<S>* pts, std::size_t n, SlotReference<S>& o) {
    pts_ = pts;
    n_pts_ = n;
    if (p_.remember) memory_.update(scan, pose, points, p_.dt);
    if (p_.trail)
      trail_slot(L, pose.p_W, o);
    else if (p_.sight)
      sight_of_trail(L, pose.p_W, o);
    o.e_p_W = o.p_ref_W - pose.p_W;
    if (p_.give_way) give_way(L, pose.p_W, o);
  }

  const TrailSteeringParams<S>& params() const { return p_; }

 private:
  /// “The followers' slots lie along the leader's trail”: the slot laid along the leader's trail. The
  /// follower's arc length behind the leader blends from -l_x (in formation) to its column_arc (single file)
  /// as the column factor c goes 0 -> 1; c follows, at the rate beta of Eq. (50), whether the trail from the
  /// leader to trail_lookahead behind the slot met a passage narrower than the formation at sigma_min. Across
  /// the trail's tangent it stands (1 - c) sigma l_y off, sigma the smallest the trail recorded from
  /// trail_lookahead ahead of the slot to the slot. Feedforward: the leader's speed along its trail, carried
  /// along the tangent at the slot; the smaller of its actual and its nominal speed (before its safety
  /// filter), so that a leader that means to back up towards the followers, and is held by them, has them
  /// give way.
  void trail_slot(const LeaderState<S>& L, const Vec2<S>& p_i, SlotReference<S>& o) {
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

  /// “Following the trail out of sight”: a formation that keeps Eq. (16)'s slots (more followers than
  /// trail_max_followers) still records the leader's trail, and a follower whose slot is out of
  /// sight (the way there not clear of the obstacle points by trail_clearance) follows the trail
  /// instead of finding its own way round: from the trail's point nearest the follower it looks
  /// forward, towards the leader, one trail_spacing at a time (at most 40 looks, never past the
  /// slot's arc length), and steers for the last point in sight before the first one hidden, at
  /// the leader's speed along its trail. The target always lies ahead along the leader's way, so
  /// a follower left in a dead end the leader backed out of walks out along the trail rather than
  /// waiting at the point nearest it. In sight, the slot and feedforward are Eq. (16)-(17)'s,
  /// untouched.
  void sight_of_trail(const LeaderState<S>& L, const Vec2<S>& p_i, SlotReference<S>& o) {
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

  /// “The followers' slots lie along the leader's trail”: the trail slot o.p_d_W hidden (the way there not
  /// clear of the obstacle points by trail_clearance), steer for the point of the trail in sight that is
  /// nearest the slot, from its arc length s looking back along the trail as far as the point nearest the
  /// follower (at most 20 looks a step), at the leader's speed along its trail, s_dot.
  void steer_in_sight(const Vec2<S>& p_i, S s, S s_dot, SlotReference<S>& o) const {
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
  /// the followers, and is held by them, has them give way (“The followers' slots lie along the leader's
  /// trail”, “Following the trail out of sight”).
  static S trail_speed(const LeaderState<S>& L, const Vec2<S>& t) {
    const S s_dot = L.v_W.dot(t);
    return L.v_nominal_W.allFinite() ? std::min(s_dot, L.v_nominal_W.dot(t)) : s_dot;
  }

  /// Steering for the trail point w in sight (“The followers' slots lie along the leader's trail”, “Following
  /// the trail out of sight”): the reference is w, the feedforward the leader's trail speed s_dot (never
  /// backwards) along the straight way there.
  static void steer_for(const TrailSample<S>& w, const Vec2<S>& p_i, S s_dot, SlotReference<S>& o) {
    o.p_ref_W = w.p_W;
    const Vec2<S> e = w.p_W - p_i;
    const S len = e.norm(), v = std::max(s_dot, S(0));
    o.v_ff_W = len > S(1e-6) ? Vec2<S>(v * e / len) : Vec2<S>(v * w.t_W);
    o.on_trail = true;
  }

  /// “The followers' slots lie along the leader's trail”: a follower standing in the way of the leader's
  /// nominal motion (within give_way_range ahead of it and give_way_width of its line) moves on ahead at the
  /// leader's nominal velocity and drops the part of its slot correction that points back at the leader;
  /// otherwise a leader that turns back along its trail (an escape, a retreat from a dead end)
  /// and the followers on that trail would each wait for the other. “A follower's reference changes
  /// continuously”: the rule takes full effect in that zone, and outside it with a weight w in [0, 1] that
  /// falls linearly to 0 over give_way_ramp beyond the zone's edges (and over a nominal speed of 0.05 down to
  /// 0.025 m/s), so the reference is continuous in the follower's position: a follower on the zone's edge,
  /// switched in and out by its own motion, swung its reference by up to 1.5 m/s between control steps.
  void give_way(const LeaderState<S>& L, const Vec2<S>& p_i, SlotReference<S>& o) const {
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
  /// formation.trail_clearance (“The followers' slots lie along the leader's trail”, “Following the trail out
  /// of sight”).
  bool way_clear(const Vec2<S>& a, const Vec2<S>& b) const {
    const auto& old = memory_.recalled();  // the obstacle_memory stage: what a teammate hides
    return segment_clear(a, b, pts_, n_pts_, p_.formation.trail_clearance) &&
           segment_clear(a, b, old.data(), old.size(), p_.formation.trail_clearance);
  }

  TrailSteeringParams<S> p_;
  ObstacleMemory<S> memory_;
  LeaderTrail<S> trail_{};
  S column_ = S(0);               ///< The column factor c of trail_slot().
  S hemmed_ = S(0);               ///< Time left [s] in single file for a hemmed-in slot.
  const Vec2<S>* pts_ = nullptr;  ///< This step's augmented points (steer()).
  std::size_t n_pts_ = 0;
};

}  // namespace imavm
