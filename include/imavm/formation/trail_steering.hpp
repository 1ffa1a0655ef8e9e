#pragma once
/// @file trail_steering.hpp
/// The trail stages of a follower (docs/stages.md): where it steers when the leader's trail, not
/// the rigid slot of Eq. (16), is the way to go.
///  - trail (here): in formations of at most formation.trail_max_followers the slot is laid along
///    the leader's loop-erased trail (leader_trail.hpp), in single file through passages narrower
///    than sigma_min allows; a hidden slot is reached along the trail.
///  - trail_sight (trail_sight.hpp): in larger formations the slot stays Eq. (16)'s; a follower
///    whose slot is out of sight steers for the last point of the trail it can see.
///  - obstacle_memory (obstacle_memory.hpp): the sight tests also see what a teammate hid from
///    the scan.
///  - give_way (give_way.hpp): a follower in the way of the leader's nominal motion moves on ahead
///    of it.
/// TrailSteering records the leader's trail and runs those of the stages the strategy holds. Every
/// reference still goes through Eqs. (51)-(53) and the safety filter. No allocation, no
/// exceptions after construction.

#include <algorithm>
#include <cmath>
#include <cstddef>

#include "imavm/formation/formation.hpp"
#include "imavm/formation/give_way.hpp"
#include "imavm/formation/leader_trail.hpp"
#include "imavm/formation/slot_reference.hpp"
#include "imavm/formation/trail_sight.hpp"
#include "imavm/perception/obstacle_memory.hpp"
#include "imavm/perception/scan.hpp"

namespace imavm {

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
    if (p_.give_way) imavm::give_way(p_.formation, L, pose.p_W, o);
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

  /// The trail_sight stage (trail_sight.hpp), on the trail recorded here.
  void sight_of_trail(const LeaderState<S>& L, const Vec2<S>& p_i, SlotReference<S>& o) {
    const FormationParams<S>& f = p_.formation;
    const S s_form = std::max(-p_.offset.x(), S(0));
    trail_.update(L.pose.p_W, L.pose.theta, L.sigma, false, f.trail_spacing, f.trail_erase,
                  s_form + S(2) * f.column_spacing);
    auto clear = [this](const Vec2<S>& a, const Vec2<S>& b) { return way_clear(a, b); };
    steer_along_trail_in_sight(f, trail_, L, p_i, s_form, clear, o);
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
