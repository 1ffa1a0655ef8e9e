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
/// The problem min |v - v_des|^2 subject to the half-planes and the speed disc |v| <= r is solved
/// exactly in closed form: the optimum is v_des, its projection onto one constraint line, the
/// intersection of two, or where one line meets the disc's circle. The disc, r = max(|v_des|,
/// 2 gamma d_safe), changes nothing while standing still is feasible (the optimum is then no faster
/// than v_des, as the projection onto a convex set holding 0); inside the margin it bounds the way
/// out to twice the fastest retreat one constraint asks of a robot that touches nothing (without it
/// two nearly opposite constraints, a wall behind and a neighbour ahead, meet in a vertex metres per
/// second away, and the robot was sent there: docs/equations.md, “The safety filter's speed disc”). Only
/// constraints that can be active enter it: the tightest point per direction sector (`sectors`)
/// plus, after a check over every point, the most violated remaining ones (at most `max_extra`;
/// should that not suffice, v is shrunk until every constraint holds). The first pass skips points
/// with b_i >= a_i . v_des + |v_des| (when standing still is feasible, every v the solves return
/// lies within |v_des| of v_des, so these hold for it and cannot be active; points behind the
/// motion mostly go); the check skips only those with b_i >= |v|, which v satisfies. When the
/// constraints cannot all hold (squeezed inside the margin from opposite sides) the problem is
/// solved with the largest margin that can be kept, never below the present clearance (which
/// standing still keeps), and the output says so. No allocation, no exception.
///
/// Obstacles that move (the moving_obstacles stage): a point p_j that moves at u_j (the obstacle
/// tracker's estimate, covariance Sigma_j) gets the time-varying barrier of the relative motion, with
/// only its closing speed c_j = max(0, -n_j . u_j + kappa sqrt(n_j^T Sigma_j n_j)) counted (kappa =
/// closing_sigmas: the barrier then holds for every velocity whose closing speed lies within kappa
/// standard deviations of the estimate),
///
///   n_j . v <= gamma (d_j - d_safe) - c_j                              (moving CBF)
///
/// so that d_j' = -n_j . (v - u_j) >= -gamma (d_j - d_safe). The distance between the footprint and
/// a point is convex in their relative translation, so the one-step argument above holds with
/// v - u_j for v: a point that keeps its velocity for one period is not approached below the margin
/// at more than the static rate. A receding point loosens nothing (c_j >= 0: the estimate may be
/// wrong), so every moving constraint is at least as tight as the static one of the same point. A
/// closing speed can ask for more than any velocity gives (a walker faster than the robot, straight
/// at it). While any point closes in, the speed disc is therefore the robot's limit `max_speed`: the
/// robot may outrun or sidestep what comes at it faster than it was commanded to move
/// (docs/equations.md, “Obstacles that move”). If the margin cannot be kept even at the present
/// clearance, the largest share s of every closing speed
/// that can be kept is (s c_j for c_j, by bisection; at s = 0 the static problem at the clearance,
/// which standing still solves). Every constraint stays at least as tight as the static one: what
/// the robot cannot outrun, it does not meet half way, and inside the margin it approaches no point.

#include <algorithm>
#include <array>
#include <cmath>
#include <cstddef>
#include <limits>
#include <utility>
#include <vector>

#include "imavm/common.hpp"
#include "imavm/param_schema.hpp"
#include "imavm/shaping/half_planes.hpp"

namespace imavm {

template <typename S = double>
struct SafetyFilterParams {
  S d_safe = S(0.10);       ///< Margin kept between the footprint and every obstacle point [m], >= 0.
  S gamma = S(2.0);         ///< CBF rate [1/s], > 0 and gamma dt <= 1.
  S half_length = S(0.25);  ///< Footprint half extent along the body x axis [m], > 0 (the URDF's).
  S half_width = S(0.20);   ///< Footprint half extent along the body y axis [m], > 0.
  static constexpr int kMaxSectors = 16;
  int sectors = 12;   ///< Direction sectors, one constraint each, in [4, kMaxSectors].
  int max_extra = 8;  ///< Further constraints added after the check over all points, [0, 12].
  /// The robot's speed limit [m/s], > 0 (formation.max_speed): the speed disc's bound while an
  /// obstacle closes in.
  S max_speed = S(1.2);
  /// A moving point's closing speed is counted this many standard deviations of its estimate (along
  /// the constraint's normal) above the estimate, >= 0 (the moving_obstacles stage).
  S closing_sigmas = S(2);

  template <class Self, class V>
  static void fields(Self& s, V& v) {
    using namespace bounds;
    v.number("d_safe", s.d_safe, "m", at_least(0),
             "margin kept between the footprint and every obstacle point", Stage::safety_filter);
    v.number("gamma", s.gamma, "1/s", above(0), "CBF rate, gamma dt <= 1", Stage::safety_filter);
    v.internal("half_length", s.half_length, "m", above(0),
               "footprint half extent along the body x axis, from the URDF");
    v.internal("half_width", s.half_width, "m", above(0),
               "footprint half extent along the body y axis, from the URDF");
    v.number("sectors", s.sectors, "", closed(4, kMaxSectors), "direction sectors, one constraint each",
             Stage::safety_filter);
    v.number("max_extra", s.max_extra, "", closed(0, 12),
             "further constraints added after the check over all points", Stage::safety_filter);
    v.internal("max_speed", s.max_speed, "m/s", above(0),
               "the robot's speed limit, from formation.max_speed");
    v.number("closing_sigmas", s.closing_sigmas, "", closed(0, 5),
             "a moving point's closing speed counted this many standard deviations above its estimate",
             Stage::moving_obstacles);
  }
  /// The fields, and gamma dt <= 1 at the control period dt.
  void validate(S dt) const {
    validate_fields(*this, "SafetyFilterParams");
    if (gamma * dt > S(1) + S(1e-12))
      throw Error("SafetyFilterParams.gamma = " + std::to_string(gamma) +
                  " is out of range: allowed (0, 1/dt] = (0, " + std::to_string(S(1) / dt) + "] 1/s");
  }
};

/// Distance from a point to the footprint rectangle, and the outward direction.
template <typename S = double>
struct FootprintDistance {
  S d = std::numeric_limits<S>::infinity();  ///< [m], negative inside the rectangle.
  Vec2<S> n_W = Vec2<S>::UnitX();            ///< Unit vector from the rectangle towards the point.
};

/// Point p (world) in the body frame of a rectangle of half extents (hx, hy) at pose (x, theta):
/// q, and its offset from the rectangle's nearest point (zero inside).
template <typename S>
struct FootprintOffset {
  S qx, qy, nx, ny;
  S outside2() const { return nx * nx + ny * ny; }  ///< squared distance outside, 0 inside
};

template <typename S>
FootprintOffset<S> footprint_offset(const Vec2<S>& p, const Vec2<S>& x, S cos_t, S sin_t, S hx, S hy) {
  const S dx = p.x() - x.x(), dy = p.y() - x.y();
  const S qx = cos_t * dx + sin_t * dy, qy = -sin_t * dx + cos_t * dy;  // body frame
  return {qx, qy, qx - clamp(qx, -hx, hx), qy - clamp(qy, -hy, hy)};
}

/// d and n from the offset of footprint_offset().
template <typename S>
FootprintDistance<S> footprint_distance(const FootprintOffset<S>& o, S cos_t, S sin_t, S hx, S hy) {
  const S qx = o.qx, qy = o.qy;
  S nx = o.nx, ny = o.ny;
  FootprintDistance<S> out;
  const S r2 = o.outside2();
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

/// d and n for point p (world) and a rectangle of half extents (hx, hy) at pose (x, theta).
template <typename S>
FootprintDistance<S> footprint_distance(const Vec2<S>& p, const Vec2<S>& x, S cos_t, S sin_t, S hx, S hy) {
  return footprint_distance(footprint_offset(p, x, cos_t, sin_t, hx, hy), cos_t, sin_t, hx, hy);
}

/// Signed distance between two footprints (rectangles of half extents hx, hy) at poses a and b,
/// and the unit gradient of that distance with respect to a's position (pointing from b to a). For
/// disjoint rectangles the distance is attained at a vertex of one of them, so it is the smallest of
/// the eight vertex-to-rectangle distances; overlapping, the deepest vertex gives it.
template <typename S>
FootprintDistance<S> footprint_separation(const Pose2<S>& a, const Pose2<S>& b, S hx, S hy) {
  const S ca = std::cos(a.theta), sa = std::sin(a.theta), cb = std::cos(b.theta), sb = std::sin(b.theta);
  FootprintDistance<S> best;
  const S sx[4] = {hx, hx, -hx, -hx}, sy[4] = {hy, -hy, -hy, hy};
  for (int k = 0; k < 4; ++k) {
    // a vertex of a against b: moving a moves the vertex, d grows along n (from b to the vertex)
    const Vec2<S> va = a.p_W + Vec2<S>(ca * sx[k] - sa * sy[k], sa * sx[k] + ca * sy[k]);
    const FootprintDistance<S> fa = footprint_distance(va, b.p_W, cb, sb, hx, hy);
    if (fa.d < best.d) best = fa;
    // a vertex of b against a: moving a towards it shrinks d, so the gradient is -n
    const Vec2<S> vb = b.p_W + Vec2<S>(cb * sx[k] - sb * sy[k], sb * sx[k] + cb * sy[k]);
    FootprintDistance<S> fb = footprint_distance(vb, a.p_W, ca, sa, hx, hy);
    fb.n_W = -fb.n_W;
    if (fb.d < best.d) best = fb;
  }
  return best;
}

template <typename S = double>
struct SafetyOutput {
  Vec2<S> v_W = Vec2<S>::Zero();                 ///< The filtered velocity.
  bool modified = false;                         ///< v_W differs from the input.
  bool feasible = true;                          ///< Every constraint holds (false: squeezed).
  bool shrunk = false;                           ///< The extra constraints ran out and v was scaled down.
  bool relaxed = false;                          ///< Squeezed: solved with the margin lowered to `margin`.
  S margin = S(0);                               ///< The margin kept [m]: d_safe unless relaxed.
  S closing_share = S(1);                        ///< The share of the closing speeds kept (moving CBF).
  int constraints = 0;                           ///< Constraints in the final solve.
  S d_min = std::numeric_limits<S>::infinity();  ///< Smallest footprint distance to a point or robot [m].
};

template <typename S = double>
class SafetyFilter {
 public:
  static constexpr int kMax = 44;
  static constexpr int kBisections = 12;  ///< of the squeezed margin: to (d_safe - d_min) / 4096

  /// `capacity`: constraints kept from the first pass for the checks (allocated here, once); a
  /// scene with more near points than that is checked by recomputing every point.
  SafetyFilter(const SafetyFilterParams<S>& p, S dt, std::size_t capacity = 4096)
      : p_((p.validate(dt), p)), near_(capacity) {
    const S w = S(2) * pi<S>() / S(p_.sectors);
    for (int k = 0; k <= p_.sectors; ++k)
      bound_[std::size_t(k)] = Vec2<S>(std::cos(-pi<S>() + S(k) * w), std::sin(-pi<S>() + S(k) * w));
  }

  /// Filters v_des (world frame) for the robot at `pose` among the points pts[0..n) (world frame)
  /// and the other robots' footprints at poses robots[0..n_robots) (from the formation network).
  /// Against another robot the filter takes half the barrier, n . v <= gamma / 2 (d - d_safe): when
  /// both robots run it, their relative velocity keeps the full barrier (the reciprocal form of
  /// Wang, Ames and Egerstedt 2017), with the same one-step guarantee, since the distance between
  /// two convex sets is convex in their relative translation.
  ///
  /// Squeezed (the constraints cannot all hold: inside the margin from opposite sides), the problem
  /// is solved with the margin d_safe lowered to the largest m that can be kept (found by bisection
  /// between d_safe and the robot's present clearance d_min, its smallest distance to a point or a
  /// robot, where every b_i >= 0 and standing still is feasible). The one-step argument with m for
  /// d_safe gives d_i(t + dt) >= m + (1 - gamma dt) (d_i(t) - m) >= min(d_i(t), m) >= d_min(t): the
  /// clearance never shrinks, no point is approached below m, and the robot may still slide along
  /// the squeeze or leave it (docs/equations.md, “Squeezed: the largest margin that can be kept”).
  ///
  /// Soft constraints soft[0..n_soft) (the moving_obstacles stage's give-way half-planes, the most
  /// urgent first) are kept where they fit with the barrier at the full margin: all of them when
  /// they fit together; else each in turn (the first kMaxSoftHalfPlanes) that fits with those kept
  /// before it; none fitting, the problem is solved without them. The barrier is never traded for
  /// them.
  SafetyOutput<S> filter(const Vec2<S>& v_des, const Pose2<S>& pose, const Vec2<S>* pts, std::size_t n,
                         const Pose2<S>* robots = nullptr, std::size_t n_robots = 0,
                         const MovingPoint<S>* movers = nullptr, std::size_t n_movers = 0,
                         const HalfPlane<S>* soft = nullptr, int n_soft = 0) {
    SafetyOutput<S> out;
    out.v_W = v_des;
    if (!v_des.allFinite()) {  // nothing sensible to keep: stand still
      out.v_W = Vec2<S>::Zero();
      out.modified = true;
      out.feasible = false;
      return out;
    }
    if (soft != nullptr && n_soft > 0) {  // with the soft constraints, as many as fit
      const Scene ss{pose, pts,   n, robots, robots ? n_robots : 0, movers, movers ? n_movers : 0,
                     soft, n_soft};
      out = solve_all(v_des, ss, p_.d_safe, S(1));
      if (out.feasible) return out;
    }
    const Scene sc{pose, pts, n, robots, robots ? n_robots : 0, movers, movers ? n_movers : 0, nullptr, 0};
    out = solve_all(v_des, sc, p_.d_safe, S(1));
    if (out.feasible) {
      // not all the soft constraints fit: as many as do, in the order given (the most urgent
      // first), each one kept if it fits with those kept before it. (Where the barrier alone does
      // not fit, none can: each solve's constraints include those of the solve without them.)
      if (soft == nullptr || n_soft < 2) return out;  // none, or the one that did not fit
      std::array<HalfPlane<S>, kMaxSoftHalfPlanes> kept{};
      int n_kept = 0;
      SafetyOutput<S> best;
      for (int k = 0; k < std::min(n_soft, kMaxSoftHalfPlanes); ++k) {
        kept[std::size_t(n_kept)] = soft[k];
        const Scene sk{
            pose,        pts,       n, robots, robots ? n_robots : 0, movers, movers ? n_movers : 0,
            kept.data(), n_kept + 1};
        const SafetyOutput<S> o = solve_all(v_des, sk, p_.d_safe, S(1));
        if (o.feasible) {
          best = o;
          ++n_kept;
        }
      }
      return n_kept > 0 ? best : out;
    }
    // squeezed: the largest margin in [min(d_safe, d_min), d_safe] that can be kept, by bisection
    // (feasibility only grows as the margin falls; at d_min standing still is feasible, unless an
    // obstacle closes in)
    S lo = std::min(p_.d_safe, out.d_min), hi = p_.d_safe;
    SafetyOutput<S> kept;
    bool found = false;  // a feasible margin above lo; else the solve at lo
    for (int k = 0; k < kBisections; ++k) {
      const S mid = S(0.5) * (lo + hi);
      const SafetyOutput<S> o = solve_all(v_des, sc, mid, S(1));
      if (o.feasible) {
        lo = mid;
        kept = o;
        found = true;
      } else {
        hi = mid;
      }
    }
    if (!found) {
      kept = solve_all(v_des, sc, lo, S(1));
      if (!kept.feasible && sc.n_movers > 0) {
        // closing in faster than the margin allows: the largest share of the closing speeds that
        // can be kept at the clearance (at share 0, the static problem there, which 0 solves)
        S s_lo = S(0), s_hi = S(1);
        kept = solve_all(v_des, sc, lo, S(0));
        for (int k = 0; k < kBisections; ++k) {
          const S mid = S(0.5) * (s_lo + s_hi);
          const SafetyOutput<S> o = solve_all(v_des, sc, lo, mid);
          if (o.feasible) {
            s_lo = mid;
            kept = o;
          } else {
            s_hi = mid;
          }
        }
      }
    }
    kept.feasible = false;
    kept.relaxed = true;  // kept.margin: the margin it was solved with
    return kept;
  }

  const SafetyFilterParams<S>& params() const { return p_; }

  /// The sector k of a unit direction a: its angle lies in [-pi + k w, -pi + (k + 1) w), w = 2 pi /
  /// sectors (as floor((atan2(a) + pi) / w), without atan2). A pseudo-angle within 0.071 rad of the
  /// angle picks a sector at most one away (w >= pi / 8); the sector boundaries then settle it.
  int sector_of(const Vec2<S>& a) const {
    const int last = p_.sectors - 1;
    const S l1 = std::abs(a.x()) + std::abs(a.y());
    if (!(l1 > S(0))) return p_.sectors / 2;  // atan2(0, 0) = 0
    const S q = a.y() / l1 * (S(0.5) * pi<S>());
    const S phi = a.x() >= S(0) ? q : (a.y() >= S(0) ? pi<S>() - q : -pi<S>() - q);
    int k = std::min(std::max(int((phi + pi<S>()) * (S(p_.sectors) / (S(2) * pi<S>()))), 0), last);
    auto past = [&](int b) {  // a at or counter-clockwise of boundary b (they are < pi apart)
      const Vec2<S>& e = bound_[std::size_t(b)];
      return e.x() * a.y() - e.y() * a.x() >= S(0);
    };
    while (k > 0 && !past(k)) --k;
    while (k < last && past(k + 1)) ++k;
    return k;
  }
  /// sector_of(a), first trying sector h (in [0, sectors)): a strictly inside h's wedge is in h
  /// (from any first guess within one sector, the boundary tests above settle on h).
  int sector_of(const Vec2<S>& a, int h) const {
    const Vec2<S>&e0 = bound_[std::size_t(h)], &e1 = bound_[std::size_t(h + 1)];
    if (e0.x() * a.y() - e0.y() * a.x() > S(0) && e1.x() * a.y() - e1.y() * a.x() < S(0)) return h;
    return sector_of(a);
  }

 private:
  using Constraint = HalfPlane<S>;  ///< a . v <= b, a the unit normal

  /// What filter() keeps clear of: the robot's pose, the points, the other robots, the moving points.
  struct Scene {
    const Pose2<S>& pose;
    const Vec2<S>* pts;
    std::size_t n;
    const Pose2<S>* robots;
    std::size_t n_robots;
    const MovingPoint<S>* movers;
    std::size_t n_movers;
    const HalfPlane<S>* soft;
    int n_soft;
  };

  /// The filter's problem over every point, robot and moving point, with the barrier's margin
  /// `margin` and the share `share` of the closing speeds.
  SafetyOutput<S> solve_all(const Vec2<S>& v_des, const Scene& sc, S margin, S share) {
    SafetyOutput<S> out;
    out.v_W = v_des;
    out.margin = margin;
    out.closing_share = share;
    const Pose2<S>& pose = sc.pose;
    const Vec2<S>* pts = sc.pts;
    const std::size_t n = sc.n, n_static = sc.n + sc.n_robots;
    const S c = std::cos(pose.theta), s = std::sin(pose.theta);
    const S vmax = v_des.norm();
    // constraint i: the points first, then the robots, then the moving points
    auto of_point = [&](const FootprintDistance<S>& f) {
      return std::make_pair(Constraint{f.n_W, p_.gamma * (f.d - margin)}, f.d);
    };
    S closing_max = S(0);
    auto constraint = [&](std::size_t i) {
      if (i < n) return of_point(footprint_distance(pts[i], pose.p_W, c, s, p_.half_length, p_.half_width));
      if (i >= n_static) {
        const MovingPoint<S>& q = sc.movers[i - n_static];
        auto cd = of_point(footprint_distance(q.p, pose.p_W, c, s, p_.half_length, p_.half_width));
        const Vec2<S>& a = cd.first.a;
        const S var = a.dot(q.v_cov * a);
        const S closing =
            std::max(S(0), -a.dot(q.v) + (var > S(0) ? p_.closing_sigmas * std::sqrt(var) : S(0)));
        closing_max = std::max(closing_max, closing);
        cd.first.b -= share * closing;
        return cd;
      }
      const FootprintDistance<S> f =
          footprint_separation(pose, sc.robots[i - n], p_.half_length, p_.half_width);
      return std::make_pair(Constraint{Vec2<S>(-f.n_W), S(0.5) * p_.gamma * (f.d - margin)}, f.d);
    };
    const std::size_t total = n_static + sc.n_movers;
    // tightest constraint per sector: smallest b_i = gamma (d_i - margin)
    std::array<Constraint, SafetyFilterParams<S>::kMaxSectors> sector{};
    for (auto& k : sector) k.b = std::numeric_limits<S>::infinity();
    // The near constraints are kept for the checks below. With standing still feasible (every
    // b_i >= 0) the solves return v within |v_des| of v_des, for which a_i . v <= a_i . v_des +
    // |v_des|: a constraint with b_i at or above that holds and is not kept.
    const S ball = vmax + S(1e-9);
    std::size_t n_near = 0;
    bool overflow = false, zero_feasible = true;
    // Such a constraint has b_i >= 2 |v_des| at most, so a point farther than max(d_min, d_near)
    // + R from the centre (R: the footprint's circumradius) changes neither d_min nor the near set,
    // and is passed over on its squared centre distance (1e-9 m covers the bound's round-off).
    // Moving points are never passed over (their closing speed lowers b_i).
    const S circumradius = std::sqrt(p_.half_length * p_.half_length + p_.half_width * p_.half_width);
    // With soft constraints (which standing still need not keep) the solution is bounded only by
    // the speed disc: a constraint with b_i >= reach, the largest disc, holds for it.
    const bool soft = sc.n_soft > 0;
    const S reach = std::max({vmax, S(2) * p_.gamma * p_.d_safe, p_.max_speed}) + S(1e-9);
    const S d_near = margin + (soft ? reach : S(2) * ball) / p_.gamma;  // beyond it b_i >= that bound
    // (and the same bound without R on the distance outside the footprint, before its root)
    S far2 = std::numeric_limits<S>::infinity(), out2 = far2;
    int hint = 0;  // the sector of the last near point: neighbours in the scan mostly share one
    auto visit = [&](const Constraint& con, S d) {
      if (d < out.d_min) {
        out.d_min = d;
        const S bound = std::max(d, d_near) + S(1e-9), far = bound + circumradius;
        far2 = far * far;
        out2 = bound * bound;
      }
      if (con.b < S(0)) zero_feasible = false;
      if (soft ? con.b >= reach : con.b >= con.a.dot(v_des) + ball) return;
      if (n_near < near_.size())
        near_[n_near++] = con;
      else
        overflow = true;
      hint = sector_of(con.a, hint);
      const std::size_t k = std::size_t(hint);
      if (con.b < sector[k].b) sector[k] = con;
    };
    // The points in chunks: a chunk whose every point lies beyond the bound is passed over; else
    // the footprint distances and normals of its points are computed branch-free (footprint_distance's
    // arithmetic, the square roots through Eigen's packets), then visited in order. Visiting a point
    // beyond the bound changes nothing, so the result is that of visiting every point.
    constexpr std::size_t kChunk = 32;
    S c2[kChunk], qx[kChunk], qy[kChunk], ox[kChunk], oy[kChunk], r2[kChunk], dist[kChunk], dd[kChunk],
        ax[kChunk], ay[kChunk];
    const S hx = p_.half_length, hy = p_.half_width, px = pose.p_W.x(), py = pose.p_W.y();
    for (std::size_t i0 = 0; i0 < n; i0 += kChunk) {
      const std::size_t m = std::min(kChunk, n - i0);
      const Vec2<S>* const q = pts + i0;
      bool any = false;
      for (std::size_t j = 0; j < m; ++j) {
        const S dx = q[j].x() - px, dy = q[j].y() - py;
        c2[j] = dx * dx + dy * dy;
        any |= !(c2[j] > far2);
      }
      if (!any) continue;
      any = false;
      for (std::size_t j = 0; j < m; ++j) {  // footprint_offset()
        const S dx = q[j].x() - px, dy = q[j].y() - py;
        qx[j] = c * dx + s * dy;
        qy[j] = -s * dx + c * dy;
        ox[j] = qx[j] - std::min(std::max(qx[j], -hx), hx);
        oy[j] = qy[j] - std::min(std::max(qy[j], -hy), hy);
        r2[j] = ox[j] * ox[j] + oy[j] * oy[j];
        any |= !(r2[j] > out2);
      }
      if (!any) continue;
      using Arr = Eigen::Array<S, Eigen::Dynamic, 1>;
      Eigen::Map<Arr>(dist, Eigen::Index(m)) = Eigen::Map<const Arr>(r2, Eigen::Index(m)).sqrt();
      for (std::size_t j = 0; j < m; ++j) {  // footprint_distance()
        const S ex = hx - std::abs(qx[j]), ey = hy - std::abs(qy[j]);
        const bool outside = r2[j] > S(0), x_face = ex < ey;
        const S nx = outside ? ox[j] / dist[j] : (x_face ? (qx[j] >= S(0) ? S(1) : S(-1)) : S(0));
        const S ny = outside ? oy[j] / dist[j] : (x_face ? S(0) : (qy[j] >= S(0) ? S(1) : S(-1)));
        dd[j] = outside ? dist[j] : (x_face ? -ex : -ey);
        ax[j] = c * nx - s * ny;
        ay[j] = s * nx + c * ny;
      }
      for (std::size_t j = 0; j < m; ++j)
        visit(Constraint{Vec2<S>(ax[j], ay[j]), p_.gamma * (dd[j] - margin)}, dd[j]);
    }
    for (std::size_t i = n; i < total; ++i) {
      const auto [con, d] = constraint(i);
      visit(con, d);
    }
    std::array<Constraint, kMax> set{};
    int m = 0;
    for (int k = 0; k < p_.sectors; ++k)
      if (std::isfinite(sector[std::size_t(k)].b)) set[std::size_t(m++)] = sector[std::size_t(k)];
    for (int k = 0; k < sc.n_soft && m < kMax; ++k) set[std::size_t(m++)] = sc.soft[k];
    if (m == 0) return out;
    // the speed disc: the robot's limit while a point closes in
    const S r = std::max({vmax, S(2) * p_.gamma * p_.d_safe, closing_max > S(0) ? p_.max_speed : S(0)});
    Vec2<S> v = closest_in_half_planes(v_des, set.data(), m, r, out.feasible);
    if (!out.feasible) return out;  // squeezed at this margin (never at d_min: 0 satisfies all)
    // every point in range must hold; add the most violated ones and solve again
    const bool near_only = zero_feasible && !overflow;
    for (int extra = 0;; ++extra) {
      S worst = S(1e-9), scale = S(1);
      Constraint add{};
      const S v_norm = v.norm();
      for (std::size_t i = 0, end = near_only ? n_near : total; i < end; ++i) {
        const Constraint con = near_only ? near_[i] : constraint(i).first;
        const S b = con.b;
        if (b >= v_norm) continue;  // a . v <= |v| <= b: holds
        const S nv = con.a.dot(v), viol = nv - b;
        if (viol > S(1e-9) && b >= S(0)) scale = std::min(scale, b / nv);
        if (viol > worst) {
          worst = viol;
          add = con;
        }
      }
      if (!(worst > S(1e-9))) break;
      if (extra >= p_.max_extra || m >= kMax) {
        // the extra constraints ran out: shrink v until every constraint holds (possible whenever
        // standing still is feasible, since then each holds for small enough a multiple of v)
        if (zero_feasible) v *= scale;
        out.feasible = zero_feasible;
        out.shrunk = zero_feasible;
        break;
      }
      set[std::size_t(m++)] = add;
      v = closest_in_half_planes(v_des, set.data(), m, r, out.feasible);
      if (!out.feasible) return out;
    }
    out.constraints = m;
    out.modified = (v - v_des).squaredNorm() > S(1e-24);
    out.v_W = v;
    return out;
  }

  SafetyFilterParams<S> p_;
  std::vector<Constraint> near_;  ///< scratch of filter(): the first pass's near constraints
  std::array<Vec2<S>, SafetyFilterParams<S>::kMaxSectors + 1> bound_{};  ///< sector boundaries, -pi to pi
};

}  // namespace imavm
