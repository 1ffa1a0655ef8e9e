#pragma once
/// @file half_planes.hpp
/// The velocity closest to a desired one under half-plane constraints a_i . v <= b_i, and
/// optionally a speed disc |v| <= r: the small 2-D quadratic program behind the safety filter's
/// barrier and the modulation's constraints at concave corners.
///
/// min |v - v_des|^2 is solved exactly by enumeration: the optimum of a convex quadratic over a
/// polygon is v_des itself, its projection onto one constraint line, the intersection of two
/// lines or, for a finite r, where a line meets the circle |v| = r. Each candidate is checked
/// against every constraint and the nearest feasible one is returned: O(m^3) for m constraints at
/// worst, which is what a handful of active ones costs (a candidate no nearer than the best one
/// found is not checked). No allocation, no exception.

#include <cmath>
#include <limits>

#include "imavm/common.hpp"

namespace imavm {

/// Soft half-planes (the moving_obstacles stage's give-way constraints) a filter takes at most.
inline constexpr int kMaxSoftHalfPlanes = 16;

/// One constraint a . v <= b, a a unit vector.
template <typename S = double>
struct HalfPlane {
  Vec2<S> a = Vec2<S>::Zero();
  S b = S(0);
};

/// max_i (a_i . v - b_i): positive when v violates a constraint (-inf for m = 0).
template <typename S>
S half_plane_violation(const Vec2<S>& v, const HalfPlane<S>* c, int m) {
  S w = -std::numeric_limits<S>::infinity();
  for (int i = 0; i < m; ++i) w = std::max(w, c[i].a.dot(v) - c[i].b);
  return w;
}

/// The best feasible candidate among v_des, the projections onto each line, the pairwise
/// intersections and, for a finite r, the points where each line meets the circle |v| = r (a
/// candidate outside the disc taken at the circle on its ray); if none is feasible, 0 with
/// `feasible` false. With the disc active only with a line (v_des lies inside it), the optimum is
/// one of these.
template <typename S>
Vec2<S> closest_in_half_planes_and_disc(const Vec2<S>& v_des, const HalfPlane<S>* c, int m, S r,
                                        bool& feasible) {
  constexpr S tol = S(1e-9);
  Vec2<S> best = Vec2<S>::Zero();
  S best_cost = std::numeric_limits<S>::infinity();
  // a candidate no nearer than the best so far is passed over before its O(m) check, and the
  // check stops at the first constraint it breaks: the candidate taken is the same
  auto consider = [&](const Vec2<S>& v_in) {
    const Vec2<S> v = saturate_norm(v_in, r);  // a candidate outside the disc: on its circle
    const S cost = (v - v_des).squaredNorm();
    if (!(cost < best_cost)) return;
    for (int i = 0; i < m; ++i)
      if (c[i].a.dot(v) - c[i].b > tol) return;
    best_cost = cost;
    best = v;
  };
  consider(v_des);
  if (best_cost == S(0)) {
    feasible = true;
    return v_des;
  }
  consider(Vec2<S>::Zero());
  for (int i = 0; i < m; ++i) {
    const S e = c[i].a.dot(v_des) - c[i].b;
    if (e > S(0)) consider(Vec2<S>(v_des - e * c[i].a));
    if (std::isfinite(r) && std::abs(c[i].b) <= r) {  // the line meets the circle at b a +- h a_perp
      const S h = std::sqrt(r * r - c[i].b * c[i].b);
      const Vec2<S> foot = c[i].b * c[i].a, along(-c[i].a.y(), c[i].a.x());
      consider(Vec2<S>(foot + h * along));
      consider(Vec2<S>(foot - h * along));
    }
    for (int j = i + 1; j < m; ++j) {
      const S det = c[i].a.x() * c[j].a.y() - c[i].a.y() * c[j].a.x();
      if (std::abs(det) < S(1e-9)) continue;
      consider(Vec2<S>((c[i].b * c[j].a.y() - c[j].b * c[i].a.y()) / det,
                       (c[i].a.x() * c[j].b - c[j].a.x() * c[i].b) / det));
    }
  }
  feasible = std::isfinite(best_cost);
  return best;
}

/// min |v - v_des|^2 s.t. a_i . v <= b_i and |v| <= r (|v_des| <= r). Without the disc first:
/// when that optimum lies in the disc it is the answer (always so while standing still is
/// feasible and r >= |v_des|: the projection onto a convex set holding 0 is no faster than v_des).
template <typename S>
Vec2<S> closest_in_half_planes(const Vec2<S>& v_des, const HalfPlane<S>* c, int m, S r, bool& feasible) {
  const Vec2<S> v =
      closest_in_half_planes_and_disc(v_des, c, m, std::numeric_limits<S>::infinity(), feasible);
  if (feasible && v.squaredNorm() <= r * r) return v;
  return closest_in_half_planes_and_disc(v_des, c, m, r, feasible);
}

}  // namespace imavm
