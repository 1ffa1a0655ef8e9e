#pragma once
/// @file give_way.hpp
/// The give_way stage (followers on the trail; the paper is silent): a follower standing in the
/// way of the leader's nominal motion moves on ahead of it.
///
/// Why: a leader that turns back along its trail (an escape, a retreat from a dead end) and the
/// followers on that trail would each wait for the other: the leader's safety filter holds it off
/// the follower, and the follower's slot lies behind the leader. With the stage the follower in
/// its way (within give_way_range ahead of it and give_way_width of its line) moves on at the
/// leader's nominal velocity and drops the part of its slot correction that points back at the
/// leader (docs/equations.md, “The followers' slots lie along the leader's trail”).
///
/// Continuity (“A follower's reference changes continuously”): the rule takes full effect in that
/// zone and, outside it, with a weight w in [0, 1] that falls linearly to 0 over give_way_ramp
/// beyond the zone's edges (and over a nominal speed of 0.05 down to 0.025 m/s), so the reference
/// is continuous in the follower's position; a follower on the zone's edge is not switched in and
/// out by its own motion.
///
/// What it buys, measured by leaving it out: docs/stages.md (goal). No allocation, no exceptions.

#include <algorithm>
#include <cmath>

#include "imavm/formation/formation.hpp"
#include "imavm/formation/slot_reference.hpp"

namespace imavm {

/// The give-way rule on the follower at p_i with reference o (o.e_p_W already p_ref - p_i).
template <typename S>
void give_way(const FormationParams<S>& f, const LeaderState<S>& L, const Vec2<S>& p_i, SlotReference<S>& o) {
  if (!L.v_nominal_W.allFinite()) return;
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

}  // namespace imavm
