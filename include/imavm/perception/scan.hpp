#pragma once
/// @file scan.hpp
/// A planar range scan (the LiDAR input of Eqs. (14), (23), (33), (48)) and the conversion of its
/// returns to obstacle points in the world frame.
///
/// Range conventions: +inf or any value >= range_max means "no return" (free up to range_max);
/// NaN or a negative value is an invalid measurement and makes the scan unusable (the controllers
/// then output their safe stop).

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <limits>
#include <vector>

#include "imavm/common.hpp"

namespace imavm {

/// Non-owning view of one scan. Beam i points at angle angle_min + i * angle_increment in the
/// body frame B (counter-clockwise from the robot's x axis).
template <typename S = double>
struct ScanView {
  const S* ranges = nullptr;
  std::size_t count = 0;
  S angle_min = S(0);        ///< [rad]
  S angle_increment = S(0);  ///< [rad], > 0
  S range_max = S(5);        ///< [m], > 0
  /// Which beams the robot's sensors cover this scan (1) and which lie in a blind sector (0), one
  /// byte per beam; nullptr: every beam is covered (one LiDAR at the centre). A beam that is not
  /// covered reads +inf unless a return fell in it; the unseen_space stage fills it from memory
  /// (visibility_memory.hpp). Set by merge_scans() (scan_merge.hpp).
  const unsigned char* covered = nullptr;

  /// True when the beams cover the full circle, so that beam count-1 neighbours beam 0.
  bool is_full_circle() const {
    return count > 1 && std::abs(S(count) * angle_increment - S(2) * pi<S>()) <= S(0.5) * angle_increment;
  }
  /// True when the beams cover the full circle and one more: the last beam repeats the first (the
  /// convention of drivers that report both -pi and +pi).
  bool repeats_first_beam() const {
    return count > 2 && std::abs(S(count - 1) * angle_increment - S(2) * pi<S>()) <= S(0.5) * angle_increment;
  }
  /// The same scan without a repeated last beam, so that it is a full circle whose beam count-1
  /// neighbours beam 0; any other scan is returned unchanged. The controllers, the perception and
  /// the flux search take every scan through it.
  ScanView canonical() const {
    ScanView v = *this;
    if (repeats_first_beam()) --v.count;
    return v;
  }
  S angle(std::size_t i) const { return angle_min + S(i) * angle_increment; }
  /// Range clipped to [0, range_max] with "no return" mapped to range_max.
  S clipped(std::size_t i) const {
    const S r = ranges[i];
    return r >= range_max ? range_max : r;
  }
};

/// Calls g(first, end) for the runs of consecutive beams [first, end) with |wrap_angle(angle(i) -
/// heading)| <= half, in ascending order, each run as long as it can be, until g returns false.
/// Only the beams near the window are tested (the window, repeated every turn, maps to index
/// intervals; a beam either side of each covers their round-off, and the two at each end are
/// tested, those between lie a whole beam or more inside the window), so a narrow window costs what
/// it holds, not the whole scan, and the beams between the ends are passed as one run.
template <typename S, typename G>
void for_each_beam_run_within(const ScanView<S>& scan, S heading, S half, G&& g) {
  const long n = static_cast<long>(scan.count);
  auto inside = [&](long i) { return !(std::abs(wrap_angle(scan.angle(std::size_t(i)) - heading)) > half); };
  const S inc = scan.angle_increment, two_pi = S(2) * pi<S>();
  if (n == 0) return;
  long rb = 0, re = 0;  // the run not yet passed to g: [rb, re)
  // [b, e) within the window, after every beam already taken: joins the pending run when it
  // continues it, else passes the pending run on
  auto take = [&](long b, long e) {
    if (e <= b) return true;
    if (re == b && re > rb) {
      re = e;
      return true;
    }
    if (re > rb && !g(std::size_t(rb), std::size_t(re))) return false;
    rb = b;
    re = e;
    return true;
  };
  auto finish = [&] {
    if (re > rb) g(std::size_t(rb), std::size_t(re));
  };
  // (beyond a few hundred turns, or for a vanishing increment, every beam is tested)
  if (!(inc > S(1e-6)) || !(half < pi<S>()) || !(std::abs(heading) < S(1e3)) ||
      !(std::abs(scan.angle_min) < S(1e3))) {
    for (long i = 0; i < n; ++i)
      if (inside(i) && !take(i, i + 1)) return;
    return finish();
  }
  const S a0 = scan.angle_min, a1 = scan.angle(std::size_t(n - 1));
  const long m_lo = long(std::floor((a0 - half - heading) / two_pi)) - 1;
  const long m_hi = long(std::ceil((a1 + half - heading) / two_pi)) + 1;
  long next = 0;  // the intervals ascend with m; none is visited twice
  for (long m = m_lo; m <= m_hi && next < n; ++m) {
    // [lo, hi] holds the window's beams and one more either side
    const S c = heading + S(m) * two_pi;
    const long lo = long(std::ceil((c - half - a0) / inc)) - 1,
               hi = long(std::floor((c + half - a0) / inc)) + 1;
    const long first = std::max(next, lo), last = std::min(n - 1, hi);
    if (last < first) continue;
    // the beams before lo + 2 and after hi - 2 are tested, those between are inside
    const long inner_b = std::max(first, lo + 2), inner_e = std::max(inner_b, std::min(last, hi - 2) + 1);
    for (long i = first; i < std::min(inner_b, last + 1); ++i)
      if (inside(i) && !take(i, i + 1)) return;
    if (!take(inner_b, inner_e)) return;
    for (long i = inner_e; i <= last; ++i)
      if (inside(i) && !take(i, i + 1)) return;
    next = last + 1;
  }
  finish();
}

/// Calls f(i) for every beam i with |wrap_angle(angle(i) - heading)| <= half, in ascending order,
/// until f returns false (for_each_beam_run_within()'s runs, beam by beam).
template <typename S, typename F>
void for_each_beam_within(const ScanView<S>& scan, S heading, S half, F&& f) {
  for_each_beam_run_within(scan, heading, half, [&](std::size_t b, std::size_t e) {
    for (std::size_t i = b; i < e; ++i)
      if (!f(i)) return false;
    return true;
  });
}

/// The smallest clipped range over the beams within `half` of `heading`, range_max when there is
/// none (the minimum taken a run at a time, two beams abreast).
template <typename S>
S nearest_within(const ScanView<S>& scan, S heading, S half) {
  S m0 = scan.range_max, m1 = scan.range_max;
  for_each_beam_run_within(scan, heading, half, [&](std::size_t b, std::size_t e) {
    std::size_t i = b;
    for (; i + 1 < e; i += 2) {
      m0 = std::min(m0, scan.clipped(i));
      m1 = std::min(m1, scan.clipped(i + 1));
    }
    if (i < e) m0 = std::min(m0, scan.clipped(i));
    return true;
  });
  return std::min(m0, m1);
}

/// True when the scan's description (not its ranges) is usable: data, beams, a positive
/// increment and range_max, a finite angle_min.
template <typename S>
bool scan_header_ok(const ScanView<S>& scan) {
  return scan.ranges != nullptr && scan.count > 0 && scan.angle_increment > S(0) && scan.range_max > S(0) &&
         std::isfinite(scan.angle_min) && std::isfinite(scan.range_max);
}

/// Status of one range: a NaN is non_finite_input, a negative value invalid_input.
template <typename S>
Status range_status(S r) {
  if (std::isnan(r)) return Status::non_finite_input;
  return r < S(0) ? Status::invalid_input : Status::ok;
}

/// Checks a scan: Status::ok, Status::non_finite_input (a NaN beam), Status::invalid_input (null
/// data, zero beams, non-positive increment or range_max, a negative range).
template <typename S>
Status check_scan(const ScanView<S>& scan) {
  if (!scan_header_ok(scan)) return Status::invalid_input;
  for (std::size_t i = 0; i < scan.count; ++i) {
    const Status st = range_status(scan.ranges[i]);
    if (!is_ok(st)) return st;
  }
  return Status::ok;
}

/// A fixed-capacity, ordered set of 2-D points. Memory is reserved once; push() never
/// allocates and reports false when full. Each point may carry its distance from the sensor and
/// the scan beam it was returned on (scan returns), so that later stages need not recompute them.
template <typename S = double>
class PointBuffer {
 public:
  explicit PointBuffer(std::size_t capacity = 0)
      : pts_(capacity, Vec2<S>::Zero()), ranges_(capacity, S(0)), beams_(capacity, -1) {}
  void clear() { size_ = 0; }
  /// Appends p; `range` is its distance from the sensor when known (scan returns), else NaN;
  /// `beam` the index of the beam that returned it, else -1.
  bool push(const Vec2<S>& p, S range = std::numeric_limits<S>::quiet_NaN(), int beam = -1) {
    const std::size_t k = size_;
    if (k == pts_.size()) return false;
    pts_.data()[k] = p;
    ranges_.data()[k] = range;
    beams_.data()[k] = beam;
    size_ = k + 1;
    return true;
  }
  std::size_t size() const { return size_; }
  std::size_t capacity() const { return pts_.size(); }
  bool empty() const { return size_ == 0; }
  const Vec2<S>& operator[](std::size_t i) const { return pts_[i]; }
  const Vec2<S>* data() const { return pts_.data(); }
  /// Distance of point i from the sensor as pushed (NaN when unknown).
  S range(std::size_t i) const { return ranges_[i]; }
  const S* ranges() const { return ranges_.data(); }
  /// Beam of point i as pushed (-1 when not a scan return).
  int beam(std::size_t i) const { return beams_[i]; }
  const int* beams() const { return beams_.data(); }

  /// Appends to a cleared buffer from a tight loop: the write position lives in the appender (a
  /// register), not in the buffer, and is committed when the appender goes out of scope.
  class Appender {
   public:
    explicit Appender(PointBuffer& b)
        : b_(b),
          p_(b.pts_.data()),
          r_(b.ranges_.data()),
          i_(b.beams_.data()),
          begin_(p_),
          end_(p_ + b.pts_.size()) {
      b.size_ = 0;
    }
    struct Resume {};
    /// An appender that continues after the buffer's points.
    Appender(PointBuffer& b, Resume)
        : b_(b),
          p_(b.pts_.data() + b.size_),
          r_(b.ranges_.data() + b.size_),
          i_(b.beams_.data() + b.size_),
          begin_(b.pts_.data()),
          end_(begin_ + b.pts_.size()) {}
    Appender(const Appender&) = delete;
    Appender& operator=(const Appender&) = delete;
    ~Appender() { b_.size_ = std::size_t(p_ - begin_); }
    bool push(const Vec2<S>& p, S range = std::numeric_limits<S>::quiet_NaN(), int beam = -1) {
      if (p_ == end_) return false;
      *p_++ = p;
      *r_++ = range;
      *i_++ = beam;
      return true;
    }
    bool empty() const { return p_ == begin_; }
    const Vec2<S>& back() const { return p_[-1]; }
    /// Continues after the buffer's points as committed (by another appender since gone out of
    /// scope): one that lives in memory hands a tight loop to a local one, kept in registers.
    void resume() {
      const std::size_t n = b_.size_;
      p_ = begin_ + n;
      r_ = b_.ranges_.data() + n;
      i_ = b_.beams_.data() + n;
    }
    void clear() {
      p_ = begin_;
      r_ = b_.ranges_.data();
      i_ = b_.beams_.data();
    }

   private:
    PointBuffer& b_;
    Vec2<S>* p_;
    S* r_;
    int* i_;
    Vec2<S>* begin_;
    Vec2<S>* end_;
  };

 private:
  std::vector<Vec2<S>> pts_;  // sized once; [0, size_) is in use
  std::vector<S> ranges_;
  std::vector<int> beams_;
  std::size_t size_ = 0;
};

/// Unit direction of beam i in the body frame.
template <typename S>
Vec2<S> beam_direction(const ScanView<S>& scan, std::size_t i) {
  const S a = scan.angle(i);
  return Vec2<S>(std::cos(a), std::sin(a));
}

/// The beam directions of one scan geometry (count, angle_min, angle_increment), computed once
/// and reused while the geometry stays the same: a LiDAR's geometry never changes, so the
/// controllers pay for no trigonometry per beam. Memory is reserved once.
template <typename S = double>
class BeamDirections {
 public:
  explicit BeamDirections(std::size_t capacity = 0) : u_(capacity, Vec2<S>::UnitX()) {}
  /// Matches the table to `scan` (recomputed only when its geometry changed); false when the scan
  /// has more beams than the capacity.
  bool update(const ScanView<S>& scan) {
    if (scan.count > u_.size()) return false;
    if (scan.count == count_ && scan.angle_min == angle_min_ && scan.angle_increment == increment_)
      return true;
    for (std::size_t i = 0; i < scan.count; ++i) u_[i] = beam_direction(scan, i);
    count_ = scan.count;
    angle_min_ = scan.angle_min;
    increment_ = scan.angle_increment;
    return true;
  }
  const Vec2<S>& operator[](std::size_t i) const { return u_[i]; }

 private:
  std::vector<Vec2<S>> u_;
  std::size_t count_ = 0;
  S angle_min_ = S(0), increment_ = S(0);
};

namespace detail {
template <typename S, typename Direction>
Status scan_to_points(const ScanView<S>& scan, const Pose2<S>& pose, PointBuffer<S>& out, Direction&& dir) {
  typename PointBuffer<S>::Appender sink(out);
  const S c = std::cos(pose.theta), s = std::sin(pose.theta);
  const S px = pose.p_W.x(), py = pose.p_W.y(), r_max = scan.range_max;
  Status st = Status::ok;
  for (std::size_t i = 0; i < scan.count; ++i) {
    const S r = scan.ranges[i];
    if (!(r >= S(0))) {  // NaN or negative: the whole scan is unusable
      sink.clear();
      return range_status(r);
    }
    if (!(r < r_max) || st != Status::ok) continue;
    const Vec2<S> u = dir(i);  // body frame, rotated to the world frame by R(theta) of Eq. (1)
    if (!sink.push(Vec2<S>(px + r * (c * u.x() - s * u.y()), py + r * (s * u.x() + c * u.y())), r,
                   static_cast<int>(i)))
      st = Status::truncated;
  }
  return st;
}
}  // namespace detail

/// Converts the returns of `scan`, taken at `pose`, to world-frame points in beam order, with the
/// beam directions from `dirs` (updated to the scan's geometry when needed). Returns
/// Status::invalid_input for an unusable scan or one with more beams than `dirs` holds, and
/// Status::truncated when `out` filled up.
template <typename S>
Status scan_to_points(const ScanView<S>& scan, const Pose2<S>& pose, BeamDirections<S>& dirs,
                      PointBuffer<S>& out) {
  out.clear();
  if (!scan_header_ok(scan) || !dirs.update(scan)) return Status::invalid_input;
  return detail::scan_to_points(scan, pose, out, [&](std::size_t i) -> const Vec2<S>& { return dirs[i]; });
}

/// As above, computing each beam's direction on the way (for one-off conversions; the same
/// arithmetic, so the same points).
template <typename S>
Status scan_to_points(const ScanView<S>& scan, const Pose2<S>& pose, PointBuffer<S>& out) {
  out.clear();
  if (!scan_header_ok(scan)) return Status::invalid_input;
  return detail::scan_to_points(scan, pose, out, [&](std::size_t i) { return beam_direction(scan, i); });
}

}  // namespace imavm
