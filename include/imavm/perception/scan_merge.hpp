#pragma once
/// @file scan_merge.hpp
/// Several LiDARs mounted on one robot as the one body-frame scan the controllers read: the scan of
/// a virtual sensor at the robot's centre, full circle, with each beam marked covered or blind.
///
/// Why: every equation that reads the scan (Eqs. (14), (23), (33), (48)) reads one scan from the
/// robot's centre. A 270 deg scanner at the front, or two on opposite corners, see from elsewhere
/// and leave blind sectors. Merging keeps those equations as printed, and the coverage mask tells
/// the unseen_space stage (visibility_memory.hpp) which directions the sensors do not see.
///
/// Merge: each return p_B = m_k + r R(yaw_k) u(phi) of mount k (body frame) goes to the centre beam
/// of its bearing atan2(p_B), which keeps the nearest; beams whose ray leaves the mount through
/// the robot's own footprint are dropped (the chassis, which real drivers filter out). A run of at
/// most `max_fill` empty covered beams between two returns that lie within `fill_jump` of each
/// other is filled by linear interpolation: one surface seen from off-centre spreads its returns
/// unevenly over the centre beams, and a hole in it would read as a gap (Eq. (14)) or free flux
/// (Eq. (33)).
///
/// Coverage: centre beam b is covered when some mount sees the point `probe` beyond the footprint's
/// edge along it: within the mount's field of view and not behind the chassis.
///
/// The geometry is set once (configure(), which allocates); merge() never allocates or throws.

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <limits>
#include <string>
#include <vector>

#include "imavm/common.hpp"
#include "imavm/perception/scan.hpp"

namespace imavm {

/// Distance from the centre of a footprint rectangle (half extents hx, hy) along the unit vector u
/// (body frame) to where a point is `margin` >= 0 from the rectangle: its edge for margin 0, else
/// the boundary of the rectangle grown by margin (rounded at the corners).
template <typename S>
S footprint_exit(S hx, S hy, const Vec2<S>& u, S margin = S(0)) {
  const S ax = std::abs(u.x()), ay = std::abs(u.y()), inf = std::numeric_limits<S>::infinity();
  const S tx = ax > S(1e-12) ? (hx + margin) / ax : inf;  // through a side x = +-(hx + margin)
  if (tx * ay <= hy) return tx;
  const S ty = ay > S(1e-12) ? (hy + margin) / ay : inf;  // through a side y = +-(hy + margin)
  if (ty * ax <= hx) return ty;
  // through the rounded corner: |t u - c| = margin, c the corner in u's quadrant
  const S uc = ax * hx + ay * hy, cc = hx * hx + hy * hy;
  return uc + std::sqrt(std::max(S(0), uc * uc - cc + margin * margin));
}

/// One LiDAR on the robot: its pose in the body frame and its field of view, centred on its x axis.
template <typename S = double>
struct LidarMount {
  S x = S(0), y = S(0);     ///< Position on the robot, body frame [m].
  S yaw = S(0);             ///< Heading of the scanner's x axis in the body frame [rad].
  S fov = S(2) * pi<S>();   ///< Field of view, beams over [-fov/2, fov/2) [rad], in (0, 2 pi].
  std::size_t beams = 360;  ///< Beams per scan, > 0.
  S range_max = S(5);       ///< [m], > 0.
  /// Mounted above the chassis (on the top plate): the chassis hides none of its beams. Else (at
  /// bumper height) the beams that would cross the chassis are dropped; a mount inside the
  /// footprint stands on the chassis and counts as above it.
  bool over_chassis = false;
};

template <typename S = double>
struct ScanMergeParams {
  std::size_t beams = 360;  ///< Beams of the merged full-circle scan, > 0.
  S half_length = S(0.25);  ///< The robot's footprint half extents [m], > 0 (the URDF's).
  S half_width = S(0.20);
  S probe = S(0.3);      ///< Distance beyond the footprint at which coverage is judged [m], > 0.
  int max_fill = 3;      ///< Longest run of empty covered beams filled between two returns, >= 0.
  S fill_jump = S(0.3);  ///< Largest range difference across a filled run [m], >= 0.
};

template <typename S = double>
class ScanMerger {
 public:
  ScanMerger() = default;
  ScanMerger(const std::vector<LidarMount<S>>& mounts, const ScanMergeParams<S>& p) { configure(mounts, p); }

  /// Sets the geometry; throws imavm::Error for an empty mount list or a bad field.
  void configure(const std::vector<LidarMount<S>>& mounts, const ScanMergeParams<S>& p) {
    if (mounts.empty()) throw Error("ScanMerger: at least one LiDAR mount is needed");
    if (p.beams == 0 || !(p.half_length > 0) || !(p.half_width > 0) || !(p.probe > 0) || p.max_fill < 0 ||
        !(p.fill_jump >= 0))
      throw Error(
          "ScanMergeParams is out of range: allowed beams > 0, half extents > 0, probe > 0, "
          "max_fill >= 0, fill_jump >= 0");
    for (std::size_t k = 0; k < mounts.size(); ++k) {
      const LidarMount<S>& m = mounts[k];
      if (!(m.fov > 0 && m.fov <= S(2) * pi<S>() + S(1e-9)) || m.beams == 0 || !(m.range_max > 0) ||
          !std::isfinite(m.x) || !std::isfinite(m.y) || !std::isfinite(m.yaw))
        throw Error("LiDAR mount " + std::to_string(k) +
                    " is out of range: allowed fov in (0, 2 pi], beams > 0, range_max > 0, finite pose");
    }
    p_ = p;
    mounts_ = mounts;
    range_max_ = S(0);
    for (const auto& m : mounts_) range_max_ = std::max(range_max_, m.range_max + std::hypot(m.x, m.y));
    inc_ = S(2) * pi<S>() / S(p.beams);
    ranges_.assign(p.beams, std::numeric_limits<S>::infinity());
    covered_.assign(p.beams, 0);
    // each mount's beams, body frame, and whether the chassis hides them
    dirs_.assign(mounts_.size(), {});
    open_.assign(mounts_.size(), {});
    for (auto& m : mounts_)
      if (std::abs(m.x) < p.half_length - S(1e-3) && std::abs(m.y) < p.half_width - S(1e-3))
        m.over_chassis = true;
    for (std::size_t k = 0; k < mounts_.size(); ++k) {
      const LidarMount<S>& m = mounts_[k];
      const S a_inc = m.fov / S(m.beams);
      dirs_[k].resize(m.beams);
      open_[k].resize(m.beams);
      for (std::size_t j = 0; j < m.beams; ++j) {
        const S a = m.yaw - S(0.5) * m.fov + S(j) * a_inc;
        dirs_[k][j] = Vec2<S>(std::cos(a), std::sin(a));
        open_[k][j] = m.over_chassis ||
                      !crosses_chassis(Vec2<S>(m.x, m.y), Vec2<S>(Vec2<S>(m.x, m.y) + S(10) * dirs_[k][j]));
      }
    }
    for (std::size_t b = 0; b < p.beams; ++b) {
      const S a = angle(b);
      const Vec2<S> u(std::cos(a), std::sin(a));
      const Vec2<S> q = (edge(u) + p.probe) * u;
      for (const auto& m : mounts_) {
        const Vec2<S> mq = q - Vec2<S>(m.x, m.y);
        const S bearing = wrap_angle(std::atan2(mq.y(), mq.x()) - m.yaw);
        if (std::abs(bearing) <= S(0.5) * m.fov &&
            (m.over_chassis || !crosses_chassis(Vec2<S>(m.x, m.y), q))) {
          covered_[b] = 1;
          break;
        }
      }
    }
  }

  std::size_t mount_count() const { return mounts_.size(); }
  const LidarMount<S>& mount(std::size_t k) const { return mounts_[k]; }
  /// Number of covered centre beams (for reports: the coverage is covered_beams() / beams).
  std::size_t covered_beams() const {
    std::size_t c = 0;
    for (unsigned char v : covered_) c += v;
    return c;
  }

  /// Merges one scan per mount (scans[k] has mount k's beams; +inf: no return) into the centre
  /// scan. Returns a view of this merger's buffers, valid until the next merge(); its `covered`
  /// marks the blind beams. A scan of the wrong size or with a NaN or negative range makes the
  /// merged scan unusable the way the controllers expect (its first beam NaN).
  ScanView<S> merge(const S* const* scans, const std::size_t* counts) {
    const S inf = std::numeric_limits<S>::infinity();
    for (auto& r : ranges_) r = inf;
    bool bad = false;
    for (std::size_t k = 0; k < mounts_.size(); ++k) {
      const LidarMount<S>& m = mounts_[k];
      if (scans[k] == nullptr || counts[k] != m.beams) {
        bad = true;
        continue;
      }
      for (std::size_t j = 0; j < m.beams; ++j) {
        const S r = scans[k][j];
        if (!(r >= S(0))) {
          bad = true;
          continue;
        }
        if (!(r < m.range_max) || !open_[k][j]) continue;
        const Vec2<S> p(m.x + r * dirs_[k][j].x(), m.y + r * dirs_[k][j].y());
        const S rc = p.norm();
        const std::size_t b = bin(std::atan2(p.y(), p.x()));
        if (rc < ranges_[b]) ranges_[b] = rc;
      }
    }
    fill_holes();
    if (bad) ranges_[0] = std::numeric_limits<S>::quiet_NaN();
    return view();
  }

  /// The merged scan of the last merge().
  ScanView<S> view() const {
    ScanView<S> v;
    v.ranges = ranges_.data();
    v.count = ranges_.size();
    v.angle_min = -pi<S>();
    v.angle_increment = inc_;
    v.range_max = range_max_;
    v.covered = covered_.data();
    return v;
  }

 private:
  S angle(std::size_t b) const { return -pi<S>() + S(b) * inc_; }
  std::size_t bin(S a) const {
    long b = long(std::floor((a + pi<S>()) / inc_ + S(0.5)));
    const long n = long(ranges_.size());
    b %= n;
    if (b < 0) b += n;
    return std::size_t(b);
  }
  S edge(const Vec2<S>& u) const { return footprint_exit(p_.half_length, p_.half_width, u); }
  /// True when the segment a -> b passes through the footprint's interior (the chassis), the
  /// footprint shrunk by a millimetre so that a mount on its edge looking out is clear.
  bool crosses_chassis(const Vec2<S>& a, const Vec2<S>& b) const {
    const S hx = p_.half_length - S(1e-3), hy = p_.half_width - S(1e-3);
    S t0 = S(0), t1 = S(1);
    const Vec2<S> d = b - a;
    const S pq[4][2] = {{-d.x(), a.x() + hx}, {d.x(), hx - a.x()}, {-d.y(), a.y() + hy}, {d.y(), hy - a.y()}};
    for (const auto& e : pq) {  // Liang-Barsky
      if (e[0] == S(0)) {
        if (e[1] < S(0)) return false;
        continue;
      }
      const S t = e[1] / e[0];
      if (e[0] < S(0))
        t0 = std::max(t0, t);
      else
        t1 = std::min(t1, t);
      if (t0 > t1) return false;
    }
    return t1 - t0 > S(1e-9);
  }
  void fill_holes() {
    const long n = long(ranges_.size());
    const S inf = std::numeric_limits<S>::infinity();
    for (long b = 0; b < n; ++b) {
      if (ranges_[std::size_t(b)] == inf || ranges_[std::size_t((b + 1) % n)] != inf) continue;
      long e = b + 1;  // the run of empty covered beams after b
      while (e - b - 1 <= p_.max_fill && e < b + n && ranges_[std::size_t(e % n)] == inf &&
             covered_[std::size_t(e % n)])
        ++e;
      const long len = e - b - 1;
      if (len < 1 || len > p_.max_fill || ranges_[std::size_t(e % n)] == inf) continue;
      const S r0 = ranges_[std::size_t(b)], r1 = ranges_[std::size_t(e % n)];
      if (std::abs(r1 - r0) > p_.fill_jump) continue;
      for (long i = 1; i <= len; ++i) ranges_[std::size_t((b + i) % n)] = r0 + (r1 - r0) * S(i) / S(len + 1);
    }
  }

  ScanMergeParams<S> p_{};
  std::vector<LidarMount<S>> mounts_;
  std::vector<std::vector<Vec2<S>>> dirs_;
  std::vector<std::vector<unsigned char>> open_;
  std::vector<S> ranges_;
  std::vector<unsigned char> covered_;
  S inc_ = S(0), range_max_ = S(5);
};

}  // namespace imavm
