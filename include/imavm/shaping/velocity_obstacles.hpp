#pragma once
/// @file velocity_obstacles.hpp
/// The velocity-obstacle baseline: optimal reciprocal collision avoidance (ORCA; van den Berg, Guy,
/// Lin and Manocha, "Reciprocal n-body collision avoidance", ISRR 2009), from a robot's own scan.
///
/// The robot is a disc of radius r (the footprint's circumradius). Each obstacle B, a disc of radius
/// r_B at relative position p with velocity u_B, forbids the relative velocities that meet it within
/// the time horizon tau: the truncated cone VO = {w : exists t in (0, tau], |w t - p| < r + r_B +
/// margin}. With w_opt = v_opt - u_B (v_opt: the robot's last velocity), u is the smallest change of
/// w_opt that takes it out of VO, n the outward normal of VO there, and the permitted velocities are
/// the half-plane
///
///   ORCA_B = {v : (v - (v_opt + s u)) . n >= 0}
///
/// with s = 1 for an obstacle that does not avoid (a point at rest, a walker) and s = 1/2 for a
/// teammate that runs the same rule. The construction (the cut-off circle, the two legs, and the
/// case of an obstacle already within the radius, resolved within one period) is that of the
/// authors' RVO2 library, written here from the paper. The robot takes the velocity closest to its
/// command within every half-plane and the speed limit (half_planes.hpp); when they have no common
/// point, the velocity of least largest violation (by a search over speeds and headings).
///
/// The obstacles, from the scan alone: the nearest point per direction sector (at rest, radius 0,
/// horizon `time_horizon_static`), every moving track of the obstacle tracker (its centre, half its
/// extent, its velocity; `time_horizon`), and the teammates' footprints (reciprocal, at rest as far as
/// the robot knows). No allocation, no exception.

#include <algorithm>
#include <array>
#include <cmath>
#include <cstddef>
#include <limits>

#include "imavm/common.hpp"
#include "imavm/param_schema.hpp"
#include "imavm/perception/obstacle_tracker.hpp"
#include "imavm/shaping/half_planes.hpp"

namespace imavm {

template <typename S = double>
struct VelocityObstacleParams {
  S time_horizon = S(2.0);         ///< tau for moving obstacles and teammates [s], > 0.
  S time_horizon_static = S(1.0);  ///< tau for points at rest [s], > 0.
  S margin = S(0.10);              ///< Added to every combined radius [m], >= 0.
  static constexpr int kMaxSectors = 16;
  int sectors = 12;  ///< Direction sectors, the nearest point of each, in [4, kMaxSectors].

  template <class Self, class V>
  static void fields(Self& s, V& v) {
    using namespace bounds;
    v.number("time_horizon", s.time_horizon, "s", above(0),
             "ORCA's horizon for moving obstacles and teammates");
    v.number("time_horizon_static", s.time_horizon_static, "s", above(0),
             "ORCA's horizon for points at rest");
    v.number("margin", s.margin, "m", at_least(0), "added to every combined radius");
    v.number("sectors", s.sectors, "", closed(4, kMaxSectors),
             "direction sectors, the nearest point of each");
  }
  void validate() const { validate_fields(*this, "VelocityObstacleParams"); }
};

/// ORCA's half-plane a . v <= b for an obstacle at relative position `p` (obstacle minus robot)
/// with velocity `u`, for a robot whose velocity was `v_opt`, combined radius `radius`, horizon
/// `tau`, control period `dt` and share of the avoidance `share` (1: the obstacle does not avoid).
template <typename S>
HalfPlane<S> orca_half_plane(const Vec2<S>& p, const Vec2<S>& u, const Vec2<S>& v_opt, S radius, S tau, S dt,
                             S share) {
  const Vec2<S> w_opt = v_opt - u;
  const S dist2 = p.squaredNorm(), r2 = radius * radius;
  Vec2<S> dir, du;  // the line's direction (permitted side on its left) and the change u
  if (dist2 > r2) {
    const Vec2<S> w = w_opt - p / tau;  // from the cut-off circle's centre
    const S w2 = w.squaredNorm(), dot = w.dot(p);
    if (dot < S(0) && dot * dot > r2 * w2) {  // nearest the cut-off circle
      const S wl = std::sqrt(w2);
      const Vec2<S> unit = wl > S(0) ? Vec2<S>(w / wl) : Vec2<S>(-p / std::sqrt(dist2));
      dir = Vec2<S>(unit.y(), -unit.x());
      du = (radius / tau - wl) * unit;
    } else {  // nearest a leg
      const S leg = std::sqrt(dist2 - r2);
      if (p.x() * w.y() - p.y() * w.x() > S(0))
        dir = Vec2<S>(p.x() * leg - p.y() * radius, p.x() * radius + p.y() * leg) / dist2;  // left
      else
        dir = -Vec2<S>(p.x() * leg + p.y() * radius, -p.x() * radius + p.y() * leg) / dist2;  // right
      du = w_opt.dot(dir) * dir - w_opt;
    }
  } else {  // already within the radius: out within one period
    const Vec2<S> w = w_opt - p / dt;
    const S wl = w.norm();
    const Vec2<S> unit = wl > S(0) ? Vec2<S>(w / wl) : Vec2<S>(-Vec2<S>::UnitX());
    dir = Vec2<S>(unit.y(), -unit.x());
    du = (radius / dt - wl) * unit;
  }
  const Vec2<S> point = v_opt + share * du;
  // permitted: left of dir through point, i.e. (-dir.y, dir.x) . (v - point) >= 0
  const Vec2<S> a(dir.y(), -dir.x());
  return HalfPlane<S>{a, a.dot(point)};
}

/// The moving tracks a robot gives way to at most (the moving_obstacles stage's soft half-planes).
inline constexpr int kMaxGiveWay = kMaxSoftHalfPlanes;

/// ORCA's half-planes (share 1: walkers do not avoid) of the tracker's moving tracks seen in its
/// last scan, each a disc of half its extent (at least 0.1 m) at its estimated velocity, for a robot
/// of `radius` at `pose` whose velocity was `v_opt`: at most `capacity` written to out; returns how
/// many.
template <typename S>
int moving_half_planes(const ObstacleTracker<S>& tracker, const Pose2<S>& pose, const Vec2<S>& v_opt,
                       S radius, const VelocityObstacleParams<S>& p, S dt, HalfPlane<S>* out, int capacity) {
  int m = 0;
  std::array<S, kMaxGiveWay> gap{};  // nearest first: the order in which a filter keeps them
  for (std::size_t t = 0; t < tracker.size() && m < capacity && m < kMaxGiveWay; ++t) {
    const ObstacleTrack<S>& tr = tracker.tracks()[t];
    if (!tr.moving || tr.cluster < 0) continue;
    const Vec2<S> rel = tr.p - pose.p_W;
    const S combined = radius + std::max(S(0.5) * tr.extent, S(0.1)) + p.margin;
    const HalfPlane<S> h = orca_half_plane(rel, tr.v, v_opt, combined, p.time_horizon, dt, S(1));
    const S g = rel.norm() - combined;
    int k = m++;
    for (; k > 0 && gap[std::size_t(k - 1)] > g; --k) {
      gap[std::size_t(k)] = gap[std::size_t(k - 1)];
      out[k] = out[k - 1];
    }
    gap[std::size_t(k)] = g;
    out[k] = h;
  }
  return m;
}

template <typename S = double>
class VelocityObstacleFilter {
 public:
  static constexpr int kMax = VelocityObstacleParams<S>::kMaxSectors + 40;

  VelocityObstacleFilter(const VelocityObstacleParams<S>& p, S dt) : p_((p.validate(), p)), dt_(dt) {}

  void reset() { v_last_ = Vec2<S>::Zero(); }

  /// The ORCA velocity for command v_des of the robot (a disc of `radius`) at `pose`, among the
  /// points pts[0..n), the teammates at robots[0..n_robots) (discs of the same radius) and the
  /// tracker's moving tracks, within `max_speed`.
  Vec2<S> filter(const Vec2<S>& v_des, const Pose2<S>& pose, S radius, S max_speed, const Vec2<S>* pts,
                 std::size_t n, const Pose2<S>* robots, std::size_t n_robots,
                 const ObstacleTracker<S>* tracker) {
    if (!v_des.allFinite()) return v_last_ = Vec2<S>::Zero();
    std::array<HalfPlane<S>, std::size_t(kMax)> c{};
    int m = 0;
    // the nearest point per sector, at rest
    std::array<S, VelocityObstacleParams<S>::kMaxSectors> best{};
    std::array<Vec2<S>, VelocityObstacleParams<S>::kMaxSectors> near{};
    best.fill(std::numeric_limits<S>::infinity());
    const S w = S(2) * pi<S>() / S(p_.sectors);
    for (std::size_t i = 0; i < n; ++i) {
      const Vec2<S> d = pts[i] - pose.p_W;
      const S d2 = d.squaredNorm();
      int k = int((std::atan2(d.y(), d.x()) + pi<S>()) / w);
      k = std::min(std::max(k, 0), p_.sectors - 1);
      if (d2 < best[std::size_t(k)]) {
        best[std::size_t(k)] = d2;
        near[std::size_t(k)] = d;
      }
    }
    for (int k = 0; k < p_.sectors; ++k)
      if (std::isfinite(best[std::size_t(k)]))
        c[std::size_t(m++)] = orca_half_plane(near[std::size_t(k)], Vec2<S>::Zero().eval(), v_last_,
                                              radius + p_.margin, p_.time_horizon_static, dt_, S(1));
    for (std::size_t j = 0; robots && j < n_robots && m < kMax; ++j)
      c[std::size_t(m++)] = orca_half_plane(Vec2<S>(robots[j].p_W - pose.p_W), Vec2<S>::Zero().eval(),
                                            v_last_, S(2) * radius + p_.margin, p_.time_horizon, dt_, S(0.5));
    if (tracker) m += moving_half_planes(*tracker, pose, v_last_, radius, p_, dt_, c.data() + m, kMax - m);
    bool feasible = true;
    Vec2<S> v = closest_in_half_planes(v_des, c.data(), m, max_speed, feasible);
    if (!feasible) v = least_violation(c.data(), m, max_speed);
    return v_last_ = v;
  }

  const VelocityObstacleParams<S>& params() const { return p_; }

 private:
  /// The velocity within max_speed of least largest violation: every heading at 5 degrees and
  /// eight speeds, and standing still.
  static Vec2<S> least_violation(const HalfPlane<S>* c, int m, S max_speed) {
    Vec2<S> best = Vec2<S>::Zero();
    S worst = half_plane_violation(best, c, m);
    for (int h = 0; h < 72; ++h) {
      const S a = S(h) * pi<S>() / S(36);
      const Vec2<S> u(std::cos(a), std::sin(a));
      for (int k = 1; k <= 8; ++k) {
        const Vec2<S> v = (max_speed * S(k) / S(8)) * u;
        const S viol = half_plane_violation(v, c, m);
        if (viol < worst) {
          worst = viol;
          best = v;
        }
      }
    }
    return best;
  }

  VelocityObstacleParams<S> p_;
  S dt_;
  Vec2<S> v_last_ = Vec2<S>::Zero();
};

}  // namespace imavm
