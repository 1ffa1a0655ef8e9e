#pragma once
/// @file visibility_memory.hpp
/// The unseen_space stage: unknown is not free. What a robot's sensors saw is remembered for a bounded
/// time as the robot moves; what it has not seen recently counts as occupied.
///
/// Why: with blind sectors (a 270 deg scanner, two on opposite corners: scan_merge.hpp) a direction
/// without returns is not a direction without obstacles. Read as free, the safety filter has no
/// point to keep clear of there and lets the robot back into a wall it cannot see.
///
/// The memory is a square window of `cell`-sized cells around the robot in the odometry frame W (so
/// it moves with the robot, compensated by its odometry). Each covered beam of the merged scan marks
/// the cells along it free up to its return and the return's cell occupied; the last observation of
/// a cell wins and is forgotten after `memory` seconds. Along each blind beam the memory is read out
/// from the footprint's edge: the first remembered return becomes that beam's range (so the field,
/// the indices and the escape see what was seen), and the first cell not seen within `memory`, if it
/// lies within `horizon` of the footprint, bounds the beam's known free space (`known()`) and
/// becomes a point of unknown space (`unknown_points()`).
///
/// The controllers give the unknown points to the safety filter and cut the escape's free space at
/// `known()`. With the filter's barrier n.v <= gamma (d - d_safe) (safety_filter.hpp), a robot never
/// comes closer than d_safe to a cell it has not seen, and its velocity into one at distance d is at
/// most gamma (d - d_safe): stopping from it at deceleration a takes v^2 / (2 a), less than d
/// whenever a >= gamma v / 2. Unknown cells beyond the horizon are not points: they cannot bind
/// while horizon >= d_safe + max_speed / gamma (checked in SharedControlParams::validate()).
///
/// Memory is reserved at construction; update() never allocates or throws.

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <vector>

#include "imavm/common.hpp"
#include "imavm/param_schema.hpp"
#include "imavm/perception/scan.hpp"
#include "imavm/perception/scan_merge.hpp"

namespace imavm {

template <typename S = double>
struct VisibilityParams {
  S cell = S(0.10);    ///< Cell size of the memory [m], in [0.02, 0.5].
  S memory = S(30.0);  ///< How long a seen cell is remembered [s], in [0, 3600].
  S horizon = S(1.0);  ///< Unseen cells within this distance of the footprint count as occupied [m].
  S extent = S(6.0);   ///< Half side of the remembered window around the robot [m], in [1, 60].
  /// Turn first, then back up: in ESCAPE, a leader whose retreat would lead into unseen space turns
  /// until that direction lies this far inside a covered sector [rad], in [0, 1.5]; see turn_to_see().
  S look_margin = S(0.35);
  bool look = true;  ///< Whether the leader turns to see where it would retreat (turn_to_see()).

  template <class Self, class V>
  static void fields(Self& s, V& v) {
    using namespace bounds;
    v.number("cell", s.cell, "m", closed(0.02, 0.5), "cell size of the visibility memory",
             Stage::unseen_space);
    v.number("memory", s.memory, "s", closed(0, 3600), "how long a seen cell is remembered",
             Stage::unseen_space);
    v.number("horizon", s.horizon, "m", closed(0.05, 10),
             "unseen cells within this distance of the footprint count as occupied", Stage::unseen_space);
    v.number("extent", s.extent, "m", closed(1, 60), "half side of the remembered window around the robot",
             Stage::unseen_space);
    v.number("look_margin", s.look_margin, "rad", closed(0, 1.5),
             "in ESCAPE the leader turns until its retreat lies this far inside a covered sector",
             Stage::unseen_space);
    v.flag("look", s.look, "in ESCAPE the leader turns to see unseen space its retreat would enter",
           Stage::unseen_space);
    v.require(s.extent >= s.horizon + S(1), "extent", "extent >= horizon + 1 m");
  }
  void validate() const { validate_fields(*this, "VisibilityParams"); }
};

template <typename S = double>
class VisibilityMemory {
 public:
  /// `max_beams`: the largest merged scan; `max_points`: the largest point set with_unknown() joins
  /// to; `active`: false reserves nothing (the stage is off).
  VisibilityMemory(const VisibilityParams<S>& p, std::size_t max_beams, std::size_t max_points, bool active)
      : p_(p),
        side_(active ? window_side(p) : 0),
        mask_(side_ - 1),
        cells_(std::size_t(side_ * side_)),
        ranges_(active ? max_beams : 0),
        known_(active ? max_beams : 0, std::numeric_limits<S>::infinity()),
        unknown_(active ? 2 * max_beams : 0),
        joined_(active ? max_points + 2 * max_beams : 0),
        directions_(active ? max_beams : 0) {
    reset();
  }

  /// The window's side in cells: the power of two that holds 2 extent / cell + 1.
  static long window_side(const VisibilityParams<S>& p) {
    const long need = 2 * long(std::ceil(p.extent / p.cell)) + 1;
    long side = 1;
    while (side < need) side *= 2;
    return side;
  }

  /// Forgets everything (every cell unseen).
  void reset() {
    for (Cell& c : cells_) c = Cell{};
    t_ = S(0);
    unknown_.clear();
  }

  /// True when this memory has storage (the stage is on).
  bool active() const { return side_ > 0; }

  /// One scan taken at `pose` (odometry), `dt` after the last: remembers its covered beams and
  /// returns the scan with its blind beams read from memory (a view of this object's buffer until
  /// the next update()). A scan with every beam covered, or with more beams than the capacity, is
  /// returned unchanged and leaves no unknown points. `hx`, `hy`: the footprint's half extents;
  /// `margin`: an unseen cell closer than this to the footprint counts at this distance along its
  /// footprint normal (the safety filter's d_safe: the robot does not move towards it and is not
  /// pushed away from it).
  ScanView<S> update(const ScanView<S>& scan, const Pose2<S>& pose, S dt, S hx, S hy, S margin) {
    t_ += dt;
    unknown_.clear();
    if (!active() || scan.covered == nullptr || scan.count > ranges_.size() || !directions_.update(scan))
      return scan;
    const S inf = std::numeric_limits<S>::infinity();
    const S c = std::cos(pose.theta), s = std::sin(pose.theta);
    const S reach = std::min(scan.range_max, p_.extent - p_.cell);
    const float now = float(t_);
    // covered beams: free up to the return, then the returns (every return, covered or not)
    for (std::size_t b = 0; b < scan.count; ++b) {
      const S r = scan.ranges[b];
      if (!(r >= S(0))) return scan;  // unusable: the perception reports it
      if (!scan.covered[b]) continue;
      const S end = std::min(r < scan.range_max ? r - S(0.5) * p_.cell : reach, reach);
      walk(pose.p_W, world(directions_[b], c, s), end, [&](std::int32_t kx, std::int32_t ky, S) {
        at(kx, ky).t_free = now;
        return true;
      });
    }
    for (std::size_t b = 0; b < scan.count; ++b) {
      const S r = scan.ranges[b];
      if (r < scan.range_max && r <= reach) {
        const Vec2<S> q = pose.p_W + r * world(directions_[b], c, s);
        at(key(q.x()), key(q.y())).t_occ = now;
      }
    }
    // blind beams: read out from the footprint's edge
    const float forget = float(t_ - p_.memory);
    for (std::size_t b = 0; b < scan.count; ++b) {
      ranges_[b] = scan.ranges[b];
      known_[b] = inf;
      if (scan.covered[b]) continue;
      const Vec2<S> u = world(directions_[b], c, s);
      const S d0 = footprint_exit(hx, hy, directions_[b]);
      walk(Vec2<S>(pose.p_W + d0 * u), u, reach - d0, [&](std::int32_t kx, std::int32_t ky, S t) {
        const Cell& cl = peek(kx, ky);
        const bool seen = cl.valid && std::max(cl.t_free, cl.t_occ) >= forget;
        if (seen && cl.t_occ < cl.t_free) return true;  // seen free: look further
        const S d = d0 + t;
        if (seen) {  // a remembered return
          ranges_[b] = std::min(ranges_[b], d);
        } else if (t <= p_.horizon) {
          known_[b] = d;
          push_unseen(directions_[b], d, pose, c, s, hx, hy, margin);
        }
        return false;
      });
    }
    ScanView<S> out = scan;
    out.ranges = ranges_.data();
    return out;
  }

  /// Per beam of the last update()'s scan: the distance from the centre to the first unseen cell
  /// within the horizon, +inf where there is none (and on every covered beam).
  const S* known() const { return known_.data(); }
  /// The points of unseen space of the last update() (world frame): one or two for the first unseen
  /// cell of each blind beam within the horizon (push_unseen()).
  const PointBuffer<S>& unknown_points() const { return unknown_; }

  /// `pts` and the unknown points of the last update(), for the safety filter: `pts` itself when
  /// there are none, else a copy in this object's buffer (valid until the next call).
  const PointBuffer<S>& with_unknown(const PointBuffer<S>& pts) {
    if (unknown_.empty()) return pts;
    typename PointBuffer<S>::Appender out(joined_);
    for (std::size_t i = 0; i < pts.size(); ++i) out.push(pts[i], pts.range(i), pts.beam(i));
    for (std::size_t i = 0; i < unknown_.size(); ++i) out.push(unknown_[i], unknown_.range(i));
    return joined_;
  }

  /// Cuts the free ranges of the last update()'s scan (e.g. cut_at_links' output, one per beam) at
  /// the known free space.
  void cut_free(S* free_ranges, std::size_t count) const {
    if (unknown_.empty()) return;
    for (std::size_t b = 0; b < count && b < known_.size(); ++b)
      free_ranges[b] = std::min(free_ranges[b], known_[b]);
  }

 private:
  struct Cell {
    std::int32_t kx = 0, ky = 0;
    float t_free = -std::numeric_limits<float>::infinity(), t_occ = -std::numeric_limits<float>::infinity();
    bool valid = false;
  };
  /// The points of unseen space for the first unseen cell q_B = d u_B of a blind beam (body frame):
  /// q itself when it is `margin` or more from the footprint; else the point where the beam meets
  /// the footprint grown by the margin (rounded at the corners, so that the blind beams' points
  /// cover every normal of the blind sector) and q moved out along its own footprint normal to
  /// the margin (on the edge: the normal of the nearer side) (the two share their nearest footprint point and
  /// normal, so the filter's n.v <= gamma (margin - margin) = 0 for it keeps q's distance from
  /// decreasing: convexity, safety_filter.hpp). Either way no point is closer than the margin, and
  /// the filter never pushes the robot away from what it has not seen.
  void push_unseen(const Vec2<S>& u_B, S d, const Pose2<S>& pose, S c, S s, S hx, S hy, S margin) {
    const Vec2<S> q_B = d * u_B;
    const Vec2<S> near(clamp(q_B.x(), -hx, hx), clamp(q_B.y(), -hy, hy));
    const Vec2<S> off = q_B - near;
    const S dq = off.norm();
    if (dq >= margin) {
      unknown_.push(Vec2<S>(pose.p_W + world(q_B, c, s)), d);
      return;
    }
    margin += S(1e-6);  // just outside, so that standing still satisfies its constraint despite round-off
    const S d_ray = footprint_exit(hx, hy, u_B, margin);
    unknown_.push(Vec2<S>(pose.p_W + world(Vec2<S>(d_ray * u_B), c, s)), d_ray);
    // q's own normal; on the edge (where the walk's first cell starts), that of the nearer side
    const Vec2<S> n = dq > S(1e-9)                                       ? Vec2<S>(off / dq)
                      : hx - std::abs(q_B.x()) <= hy - std::abs(q_B.y()) ? Vec2<S>(sgn(q_B.x()), S(0))
                                                                         : Vec2<S>(S(0), sgn(q_B.y()));
    unknown_.push(Vec2<S>(pose.p_W + world(Vec2<S>(near + margin * n), c, s)), d);
  }
  static Vec2<S> world(const Vec2<S>& u_B, S c, S s) {
    return Vec2<S>(c * u_B.x() - s * u_B.y(), s * u_B.x() + c * u_B.y());
  }
  std::int32_t key(S x) const { return std::int32_t(std::floor(x / p_.cell)); }
  std::size_t slot(std::int32_t kx, std::int32_t ky) const {
    return std::size_t((long(ky) & mask_) * side_ + (long(kx) & mask_));
  }
  /// Calls f(kx, ky, t) for the cells the ray p0 + t u, t in [0, length), passes through, in order,
  /// t where it enters each (0 for the first), until f returns false (Amanatides and Woo's walk).
  template <typename F>
  void walk(const Vec2<S>& p0, const Vec2<S>& u, S length, F&& f) const {
    const S inf = std::numeric_limits<S>::infinity();
    std::int32_t kx = key(p0.x()), ky = key(p0.y());
    const std::int32_t sx = u.x() > S(0) ? 1 : -1, sy = u.y() > S(0) ? 1 : -1;
    const S ax = std::abs(u.x()), ay = std::abs(u.y());
    const S dx = ax > S(0) ? p_.cell / ax : inf, dy = ay > S(0) ? p_.cell / ay : inf;
    // distance to the first vertical and horizontal cell boundary
    S tx = ax > S(0) ? ((sx > 0 ? S(kx + 1) * p_.cell - p0.x() : p0.x() - S(kx) * p_.cell) / ax) : inf;
    S ty = ay > S(0) ? ((sy > 0 ? S(ky + 1) * p_.cell - p0.y() : p0.y() - S(ky) * p_.cell) / ay) : inf;
    S t = S(0);
    while (t < length) {
      if (!f(kx, ky, t)) return;
      if (tx < ty) {
        t = tx;
        tx += dx;
        kx += sx;
      } else {
        t = ty;
        ty += dy;
        ky += sy;
      }
    }
  }
  /// Cell (kx, ky), recycled (forgotten) when its slot held another cell.
  Cell& at(std::int32_t kx, std::int32_t ky) {
    Cell& c = cells_[slot(kx, ky)];
    if (!c.valid || c.kx != kx || c.ky != ky) {
      c = Cell{};
      c.kx = kx;
      c.ky = ky;
      c.valid = true;
    }
    return c;
  }
  /// Cell (kx, ky) as remembered (invalid when its slot holds another cell).
  const Cell& peek(std::int32_t kx, std::int32_t ky) const {
    static const Cell kUnseen{};
    const Cell& c = cells_[slot(kx, ky)];
    return c.valid && c.kx == kx && c.ky == ky ? c : kUnseen;
  }

  VisibilityParams<S> p_;
  long side_, mask_;  ///< cells per side of the window (a power of two), and side - 1
  std::vector<Cell> cells_;
  std::vector<S> ranges_, known_;
  PointBuffer<S> unknown_, joined_;
  BeamDirections<S> directions_;
  S t_ = S(0);
};

/// Turn first, then back up (the unseen_space stage's escape): the yaw at which body direction
/// `target` (beam index of a merged scan with per-beam coverage `covered`, 1 = covered) falls on the
/// covered beam nearest to it that has `margin_beams` covered beams on either side, turning the
/// robot (now at `yaw`) the least; NaN when the target is covered already or no such beam exists.
/// The scan's beams span a full circle (a merged scan, ScanView::is_full_circle()).
template <typename S>
S turn_to_see(const unsigned char* covered, std::size_t count, std::size_t target, long margin_beams, S yaw,
              S angle_increment) {
  const long n = long(count);
  if (covered == nullptr || target >= count || covered[target] || n == 0 || 2 * margin_beams + 1 > n)
    return std::numeric_limits<S>::quiet_NaN();
  auto is_covered = [&](long k) { return covered[std::size_t(((k % n) + n) % n)] != 0; };
  // the run of covered beams around k, tested outwards from the target on both sides at once
  auto inside = [&](long k) {
    for (long j = -margin_beams; j <= margin_beams; ++j)
      if (!is_covered(k + j)) return false;
    return true;
  };
  for (long step = 1; step <= n / 2; ++step) {
    for (const long k : {long(target) + step, long(target) - step})
      if (inside(k)) return wrap_angle(yaw + S(long(target) - k) * angle_increment);
  }
  return std::numeric_limits<S>::quiet_NaN();
}

/// Whether the robot can turn in place: nothing in `pts` (obstacle points, seen or unseen, W) lies
/// within `margin` of the circle of radius `radius` about `x` (what its corners sweep), and no other
/// robot (`robots`, n of them, each within the same radius of its centre) within 2 radius + margin.
template <typename S>
bool turn_clear(const PointBuffer<S>& pts, const Pose2<S>* robots, std::size_t n, const Vec2<S>& x, S radius,
                S margin) {
  const S r2 = (radius + margin) * (radius + margin);
  for (std::size_t i = 0; i < pts.size(); ++i)
    if ((pts[i] - x).squaredNorm() < r2) return false;
  const S rr = (S(2) * radius + margin) * (S(2) * radius + margin);
  for (std::size_t i = 0; i < n; ++i)
    if ((robots[i].p_W - x).squaredNorm() < rr) return false;
  return true;
}

}  // namespace imavm
