#pragma once
/// @file directional_gain.hpp
/// The directional_gain stage (docs/stages.md; docs/equations.md, 26c):
/// Eq. (51)'s compliance relaxes only the pull *into* the obstacles.
///
/// As printed, k_p* = k_p / (1 + lambda_c |F_env|) scales the whole formation correction of
/// Eq. (52) down near obstacles, so a follower pressed against a wall is never pulled off it:
/// k_p* -> 0 exactly where the correction is needed. With this stage,
///  - a correction that leads away from the obstacles (e_p . n >= 0, n the field's normal) keeps
///    the full gain k_p, and so does a follower steering for a trail point in sight (clear of the
///    obstacles by construction);
///  - the part of the correction against the formation's motion (the follower is ahead of its
///    slot and brakes) keeps k_p too (compliant_reference): slowing down cannot drive a follower
///    into an obstacle.
/// What it buys, measured by leaving it out on held-out worlds: clearance (docs/stages.md).

#include <algorithm>

#include "imavm/common.hpp"
#include "imavm/formation/formation.hpp"
#include "imavm/perception/anisotropic_field.hpp"

namespace imavm {

/// The gain of Eq. (52) with the stage: k_p for a correction away from the obstacles (or on the
/// trail), else k_p* of Eq. (51).
template <typename S>
S directional_gain(const FormationParams<S>& p, const Vec2<S>& e_p, const FieldSample<S>& field,
                   bool on_trail) {
  const bool away = e_p.dot(field.n_W) >= S(0) && field.has_obstacle();
  return on_trail || away ? p.k_p : compliant_gain(p, field.F_env_W);
}

/// Eq. (52) with the directional compliance: the relaxed gain k (k_p* of
/// Eq. (51), or k_p) acts on the formation error e_p = p_id - p_i, except on its part against the
/// formation's motion u = v_ff / |v_ff| (the follower is ahead of its slot), which keeps k_p:
///   v_raw = v_ff + k e_p + (k_p - k) min(e_p . u, 0) u,   saturated at max_speed keeping the direction.
/// Slowing down cannot drive a follower into an obstacle; with k on that part, lambda_t > 1 along a
/// wall would carry it ahead of its slot.
template <typename S>
Vec2<S> compliant_reference(const FormationParams<S>& p, const nd<Vec2<S>>& v_ff, const nd<Vec2<S>>& e_p,
                            nd<S> k) {
  Vec2<S> v = v_ff + k * e_p;
  const S speed = v_ff.norm();
  if (speed > S(1e-6) && k < p.k_p) {
    const Vec2<S> u = v_ff / speed;
    v += (p.k_p - k) * std::min(e_p.dot(u), S(0)) * u;
  }
  return saturate_norm(v, p.max_speed);
}

}  // namespace imavm
