#pragma once
/// @file trail_sight.hpp
/// Steering for a point of the leader's trail in sight: the trail_sight stage (followers of
/// large formations; the paper is silent), and what the trail stage does when its own slot is
/// hidden (trail_steering.hpp).
///
/// Why: a formation that keeps Eq. (16)'s slots (more followers than trail_max_followers) can have
/// a follower's slot behind an obstacle the leader went round. Eqs. (51)-(53) then press the
/// follower against the obstacle towards a slot it cannot reach, and it finds its own way round,
/// or none. The leader's trail is a way that is known to be free: a follower whose slot is out of
/// sight (the way there not clear of the obstacle points by trail_clearance) follows it instead
/// (docs/equations.md, “Following the trail out of sight”). In sight, the slot and feedforward are
/// Eq. (16)-(17)'s, untouched.
///
/// What it buys, measured by leaving it out: docs/stages.md (large-formation split time). No
/// allocation, no exceptions.

#include <algorithm>
#include <cmath>

#include "imavm/formation/formation.hpp"
#include "imavm/formation/leader_trail.hpp"
#include "imavm/formation/slot_reference.hpp"

namespace imavm {

/// The leader's speed along its trail's tangent t at the leader: the smaller of its actual and its
/// nominal (before its safety filter) speed, so that a leader that means to back up towards the
/// followers, and is held by them, has them give way.
template <typename S>
S trail_speed(const LeaderState<S>& L, const Vec2<S>& t) {
  const S s_dot = L.v_W.dot(t);
  return L.v_nominal_W.allFinite() ? std::min(s_dot, L.v_nominal_W.dot(t)) : s_dot;
}

/// Steering for the trail point w in sight: the reference is w, the feedforward the leader's trail
/// speed s_dot (never backwards) along the straight way there.
template <typename S>
void steer_for(const TrailSample<S>& w, const Vec2<S>& p_i, S s_dot, SlotReference<S>& o) {
  o.p_ref_W = w.p_W;
  const Vec2<S> e = w.p_W - p_i;
  const S len = e.norm(), v = std::max(s_dot, S(0));
  o.v_ff_W = len > S(1e-6) ? Vec2<S>(v * e / len) : Vec2<S>(v * w.t_W);
  o.on_trail = true;
}

/// The trail_sight stage on the follower at p_i whose Eq. (16) slot o.p_d_W lies at arc length
/// s_form behind the leader; `clear(a, b)`: whether the straight way from a to b is clear. With
/// the slot hidden, from the trail's point nearest the follower it looks forward, towards the
/// leader, one trail_spacing at a time (at most 40 looks, never past the slot's arc length), and
/// steers for the last point in sight before the first one hidden, at the leader's speed along its
/// trail. The target always lies ahead along the leader's way, so a follower left in a dead end
/// the leader backed out of walks out along the trail rather than waiting at the point nearest it.
template <typename S, class Clear>
void steer_along_trail_in_sight(const FormationParams<S>& f, const LeaderTrail<S>& trail,
                                const LeaderState<S>& L, const Vec2<S>& p_i, S s_form, const Clear& clear,
                                SlotReference<S>& o) {
  if (clear(p_i, o.p_d_W)) return;
  const S s_self = trail.nearest_arc(p_i, s_form + S(50));
  bool seen = false;
  TrailSample<S> target;
  for (int k = 0; k < 40; ++k) {
    const S a = s_self - S(k) * f.trail_spacing;
    if (a < s_form && k > 0) break;
    const TrailSample<S> w = trail.sample(std::max(a, S(0)), f.trail_chord);
    if (!clear(p_i, w.p_W)) {
      if (seen) break;
      continue;
    }
    seen = true;
    target = w;
  }
  if (seen) steer_for(target, p_i, trail_speed(L, trail.sample(S(0), f.trail_chord).t_W), o);
}

}  // namespace imavm
