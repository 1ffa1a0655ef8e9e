#pragma once
/// @file safety_filter.hpp
/// The final safety filter on a robot's commanded velocity: a discrete-time control barrier
/// function over the obstacle points, for the robot's rectangular footprint. What makes Theorem 2
/// (forward invariance of the free set, Eqs. (69)-(74)) true for the real robot; see
/// docs/equations.md, "Safety filter".
///
/// For obstacle point p_i let d_i(x) be the distance from p_i to the footprint rectangle placed at
/// position x (heading held; negative inside) and n_i the unit vector from the rectangle's closest
/// point to p_i, so that grad_x d_i = -n_i. The filter returns the velocity closest to v_des that
/// satisfies, for every point,
///
///   n_i . v <= gamma (d_i - d_safe)                                    (CBF)
///
/// i.e. d_i' >= -gamma (d_i - d_safe). Because the distance from a point to a translated convex set
/// is a convex function of the translation, d_i(x + v dt) >= d_i(x) - dt n_i . v, so a velocity
/// held for one period dt satisfies d_i(t + dt) - d_safe >= (1 - gamma dt) (d_i(t) - d_safe) for
/// every point: with gamma dt <= 1 no point that is outside the margin gets inside it, and one
/// inside it is never approached (d_i is non-decreasing). That is exact for the points of the scan
/// (and the virtual points of Eq. (14)); between samples the margin d_safe covers the sampling,
/// and the velocity tracker's error and the heading's drift are covered by it too.
///
/// The problem min |v - v_des|^2 subject to the half-planes is solved exactly in closed form: the
/// optimum is v_des, its projection onto one constraint line, or the intersection of two. Only
/// constraints that can be active enter it: the tightest point per direction sector (`sectors`)
/// plus, after a check over every point in range, the most violated remaining ones (at most
/// `max_extra`). Points with gamma (d_i - d_safe) >= 2 |v_des| cannot be active (0 is feasible, so
/// the optimum is within |v_des| of v_des) and are skipped. When the constraints cannot all hold
/// (squeezed inside the margin from opposite sides) the candidate with the smallest worst violation
/// is returned and the output says so. No allocation, no exception.

#include <algorithm>
#include <array>
#include <cmath>
#include <cstddef>
#include <limits>

#include "imavm/common.hpp"

namespace imavm {

template <typename S = double>
struct SafetyFilterParams {
  bool enabled = true;     ///< false: the command passes unchanged.
  S d_safe = S(0.10);      ///< Margin kept between the footprint and every obstacle point [m], >= 0.
  S gamma = S(2.0);        ///< CBF rate [1/s], > 0 and gamma dt <= 1.
  S half_length = S(0.25); ///< Footprint half extent along the body x axis [m], > 0 (the URDF's).
  S half_width = S(0.20);  ///< Footprint half extent along the body y axis [m], > 0.
  int sectors = 12;        ///< Direction sectors, one constraint each, in [4, 16].
  int max_extra = 4;       ///< Further constraints added after the check over all points, [0, 8].

  void validate(S dt) const {
    const char* o = "SafetyFilterParams";
    check_non_negative(o, "d_safe", d_safe, "m");
    check_positive(o, "gamma", gamma, "1/s");
    if (gamma * dt > S(1) + S(1e-12))
      throw Error("SafetyFilterParams.gamma = " + std::to_string(gamma) +
                  " is out of range: allowed (0, 1/dt] = (0, " + std::to_string(S(1) / dt) + "] 1/s");
    check_positive(o, "half_length", half_length, "m");
    check_positive(o, "half_width", half_width, "m");
    if (sectors < 4 || sectors > 16)
      throw Error("SafetyFilterParams.sectors = " + std::to_string(sectors) + " is out of range: allowed [4, 16]");
    if (max_extra < 0 || max_extra > 8)
      throw Error("SafetyFilterParams.max_extra = " + std::to_string(max_extra) + " is out of range: allowed [0, 8]");
  }
};

/// Distance from a point to the footprint rectangle, and the outward direction.
template <typename S = double>
struct FootprintDistance {
  S d = std::numeric_limits<S>::infinity();  ///< [m], negative inside the rectangle.
  Vec2<S> n_W = Vec2<S>::UnitX();            ///< Unit vector from the rectangle towards the point.
};

/// d and n for point p (world) and a rectangle of half extents (hx, hy) at pose (x, theta).
template <typename S>
FootprintDistance<S> footprint_distance(const Vec2<S>& p, const Vec2<S>& x, S cos_t, S sin_t, S hx, S hy) {
  const S dx = p.x() - x.x(), dy = p.y() - x.y();
  const S qx = cos_t * dx + sin_t * dy, qy = -sin_t * dx + cos_t * dy;  // body frame
  const S cx = clamp(qx, -hx, hx), cy = clamp(qy, -hy, hy);
  S nx = qx - cx, ny = qy - cy;
  FootprintDistance<S> out;
  const S r2 = nx * nx + ny * ny;
  if (r2 > S(0)) {
    const S r = std::sqrt(r2);
    out.d = r;
    nx /= r;
    ny /= r;
  } else {  // inside: the nearest face
    const S ex = hx - std::abs(qx), ey = hy - std::abs(qy);
    if (ex < ey) {
      out.d = -ex;
      nx = qx >= S(0) ? S(1) : S(-1);
      ny = S(0);
    } else {
      out.d = -ey;
      nx = S(0);
      ny = qy >= S(0) ? S(1) : S(-1);
    }
  }
  out.n_W = Vec2<S>(cos_t * nx - sin_t * ny, sin_t * nx + cos_t * ny);
  return out;
}

template <typename S = double>
struct SafetyOutput {
  Vec2<S> v_W = Vec2<S>::Zero();                 ///< The filtered velocity.
  bool modified = false;                         ///< v_W differs from the input.
  bool feasible = true;                          ///< Every constraint holds (false: squeezed).
  int constraints = 0;                           ///< Constraints in the final solve.
  S d_min = std::numeric_limits<S>::infinity();  ///< Smallest footprint distance to a point [m].
};

template <typename S = double>
class SafetyFilter {
 public:
  static constexpr int kMax = 24;

  SafetyFilter(const SafetyFilterParams<S>& p, S dt) : p_((p.validate(dt), p)) {}

  /// Filters v_des (world frame) for the robot at `pose` among the points pts[0..n) (world frame).
  SafetyOutput<S> filter(const Vec2<S>& v_des, const Pose2<S>& pose, const Vec2<S>* pts, std::size_t n) const {
    SafetyOutput<S> out;
    out.v_W = v_des;
    if (!p_.enabled || !v_des.allFinite()) return out;
    const S c = std::cos(pose.theta), s = std::sin(pose.theta);
    const S vmax = v_des.norm();
    // tightest constraint per sector: smallest b_i = gamma (d_i - d_safe)
    std::array<Constraint, 16> sector{};
    for (auto& k : sector) k.b = std::numeric_limits<S>::infinity();
    const S skip = S(2) * vmax + S(1e-9);
    const S inv_sector = S(p_.sectors) / (S(2) * pi<S>());
    for (std::size_t i = 0; i < n; ++i) {
      const FootprintDistance<S> f = footprint_distance(pts[i], pose.p_W, c, s, p_.half_length, p_.half_width);
      out.d_min = std::min(out.d_min, f.d);
      const S b = p_.gamma * (f.d - p_.d_safe);
      if (b >= skip) continue;
      int k = int((std::atan2(f.n_W.y(), f.n_W.x()) + pi<S>()) * inv_sector);
      k = std::min(std::max(k, 0), p_.sectors - 1);
      if (b < sector[std::size_t(k)].b) sector[std::size_t(k)] = Constraint{f.n_W, b};
    }
    std::array<Constraint, kMax> set{};
    int m = 0;
    for (int k = 0; k < p_.sectors; ++k)
      if (std::isfinite(sector[std::size_t(k)].b)) set[std::size_t(m++)] = sector[std::size_t(k)];
    if (m == 0) return out;
    Vec2<S> v = solve(v_des, set.data(), m, out.feasible);
    // every point in range must hold; add the most violated ones and solve again
    for (int extra = 0; extra < p_.max_extra && m < kMax; ++extra) {
      S worst = S(1e-9);
      Constraint add{};
      for (std::size_t i = 0; i < n; ++i) {
        const FootprintDistance<S> f = footprint_distance(pts[i], pose.p_W, c, s, p_.half_length, p_.half_width);
        const S b = p_.gamma * (f.d - p_.d_safe);
        if (b >= skip) continue;
        const S viol = f.n_W.dot(v) - b;
        if (viol > worst) {
          worst = viol;
          add = Constraint{f.n_W, b};
        }
      }
      if (!(worst > S(1e-9))) break;
      set[std::size_t(m++)] = add;
      v = solve(v_des, set.data(), m, out.feasible);
    }
    out.constraints = m;
    out.modified = (v - v_des).squaredNorm() > S(1e-24);
    out.v_W = v;
    return out;
  }

  const SafetyFilterParams<S>& params() const { return p_; }

 private:
  struct Constraint {
    Vec2<S> a = Vec2<S>::Zero();  ///< unit normal: a . v <= b
    S b = S(0);
  };

  static S violation(const Vec2<S>& v, const Constraint* c, int m) {
    S w = -std::numeric_limits<S>::infinity();
    for (int i = 0; i < m; ++i) w = std::max(w, c[i].a.dot(v) - c[i].b);
    return w;
  }

  /// min |v - v_des|^2 s.t. a_i . v <= b_i: the best feasible candidate among v_des, the
  /// projections onto each line and the pairwise intersections; if none is feasible, the
  /// candidate (0 included) with the smallest worst violation.
  static Vec2<S> solve(const Vec2<S>& v_des, const Constraint* c, int m, bool& feasible) {
    constexpr S tol = S(1e-9);
    Vec2<S> best = v_des, least = v_des;
    S best_cost = std::numeric_limits<S>::infinity(), least_viol = violation(v_des, c, m);
    auto consider = [&](const Vec2<S>& v) {
      const S viol = violation(v, c, m);
      if (viol <= tol) {
        const S cost = (v - v_des).squaredNorm();
        if (cost < best_cost) {
          best_cost = cost;
          best = v;
        }
      } else if (viol < least_viol) {
        least_viol = viol;
        least = v;
      }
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
      for (int j = i + 1; j < m; ++j) {
        const S det = c[i].a.x() * c[j].a.y() - c[i].a.y() * c[j].a.x();
        if (std::abs(det) < S(1e-9)) continue;
        consider(Vec2<S>((c[i].b * c[j].a.y() - c[j].b * c[i].a.y()) / det,
                         (c[i].a.x() * c[j].b - c[j].a.x() * c[i].b) / det));
      }
    }
    feasible = std::isfinite(best_cost);
    return feasible ? best : least;
  }

  SafetyFilterParams<S> p_;
};

}  // namespace imavm
