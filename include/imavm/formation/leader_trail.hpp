#pragma once
/// @file leader_trail.hpp
/// The leader's trail as a follower records it from the leader states it receives: a loop-free
/// polyline of the leader's positions with the formation scaling sigma and the passage flag of
/// each, read back by arc length behind the leader. It is what lets the formation pass where the
/// leader passed (docs/equations.md, “The followers' slots lie along the leader's trail”, an addition to Eqs.
/// (16)-(18)):
///  - a follower's slot is laid along the trail, s = -l_x behind the leader and sigma l_y across
///    the trail's tangent, so the formation bends round the leader's way instead of cutting its
///    corners (on a straight trail this is Eq. (16) exactly);
///  - where the leader met a passage narrower than the formation at sigma_min (Eq. (49) at its
///    floor) the followers close up into single file along the trail;
///  - the trail is loop-erased: when the leader comes back to a point of its trail (it backs out of
///    a dead end, or crosses its own way) the part beyond is cut, so the followers back out with it.
/// Fixed capacity, no allocation, no exceptions.

#include <algorithm>
#include <array>
#include <cmath>
#include <cstddef>
#include <limits>

#include "imavm/common.hpp"

namespace imavm {

/// True when no point of pts[0..n) lies within `clearance` of the segment [a, b].
template <typename S>
bool segment_clear(const Vec2<S>& a, const Vec2<S>& b, const Vec2<S>* pts, std::size_t n, S clearance) {
  const Vec2<S> e = b - a;
  const S e2 = e.squaredNorm(), c2 = clearance * clearance;
  for (std::size_t i = 0; i < n; ++i) {
    const Vec2<S> q = pts[i] - a;
    const S t = e2 > S(0) ? clamp(q.dot(e) / e2, S(0), S(1)) : S(0);
    if ((q - t * e).squaredNorm() < c2) return false;
  }
  return true;
}

/// Where a point at arc length s behind the leader lies on the trail.
template <typename S = double>
struct TrailSample {
  Vec2<S> p_W = Vec2<S>::Zero();      ///< The point [m].
  Vec2<S> t_W = Vec2<S>(S(1), S(0));  ///< Unit tangent, pointing towards the leader.
};

template <typename S = double>
class LeaderTrail {
 public:
  static constexpr std::size_t kCapacity = 1024;  ///< Points; 1024 x spacing of trail kept.

  /// Forgets the trail; the next update() seeds it.
  void reset() { size_ = 0; }
  bool empty() const { return size_ == 0; }
  std::size_t size() const { return size_; }

  /// One formation step with the leader's position p_L, the sigma of Eq. (50) and whether its
  /// passage is below the formation's width at sigma_min (`narrow`). The first call seeds the trail
  /// with a straight tail of length `tail` behind the leader along heading theta_L (the formation's
  /// rear at the start). Then: if p_L lies within `erase` of an older point than the newest, and
  /// nearer to it than to the newest, everything newer than that point is cut (loop erasure); a new
  /// point is kept once p_L is `spacing` from the newest. Non-finite input is ignored.
  void update(const Vec2<S>& p_L, S theta_L, S sigma, bool narrow, S spacing, S erase, S tail) {
    if (!p_L.allFinite() || !std::isfinite(theta_L) || !std::isfinite(sigma)) return;
    live_ = {p_L, sigma, narrow};
    if (size_ == 0) {
      const Vec2<S> back(-std::cos(theta_L), -std::sin(theta_L));
      push({Vec2<S>(p_L + tail * back), sigma, false});
      push(live_);
      return;
    }
    const S d_newest = (p_L - at(0).p).norm();
    std::size_t best = 0;
    S best_d = erase;
    for (std::size_t k = 1; k + 1 < size_; ++k) {  // the seed tail is never cut
      const S d = (p_L - at(k).p).norm();
      if (d < best_d && d < d_newest) {
        best_d = d;
        best = k;
      }
    }
    if (best > 0) {  // drop the `best` newest points: the one re-met becomes the newest
      head_ = (head_ + kCapacity - best) % kCapacity;
      size_ -= best;
    }
    if ((p_L - at(0).p).norm() >= spacing) {
      push(live_);
    } else if (narrow) {
      at(0).narrow = true;  // a passage met between two kept points still counts
    }
  }

  /// The point at arc length s >= 0 behind the leader's live position, with the tangent of the
  /// chord from s + h to s - h (clamped to the trail; h > 0 smooths the leader's chatter). Past
  /// the oldest point the trail is extended along its last segment.
  TrailSample<S> sample(S s, S h) const {
    TrailSample<S> o;
    if (size_ == 0) return o;
    const Vec2<S> a = point(std::max(s - h, S(0))), b = point(s + h);
    o.p_W = point(s);
    const Vec2<S> d = a - b;
    const S n = d.norm();
    if (n > S(1e-9)) o.t_W = d / n;
    return o;
  }

  /// The arc length behind the leader of the trail's point nearest to p, looking no further back
  /// than s_max.
  S nearest_arc(const Vec2<S>& p, S s_max) const {
    S s = S(0), best = S(0), best_d = (p - live_.p).squaredNorm();
    Vec2<S> prev = live_.p;
    for (std::size_t k = 0; k < size_ && s <= s_max; ++k) {
      s += (at(k).p - prev).norm();
      prev = at(k).p;
      const S d = (p - prev).squaredNorm();
      if (d < best_d) {
        best_d = d;
        best = s;
      }
    }
    return std::min(best, s_max);
  }

  /// The smallest sigma recorded over arc lengths [s0, s1] behind the leader (the live sigma
  /// included when s0 = 0), and whether any of those points met a narrow passage.
  void scan(S s0, S s1, S& sigma_min, bool& narrow) const {
    sigma_min = std::numeric_limits<S>::infinity();
    narrow = false;
    S s = S(0);
    Vec2<S> prev = live_.p;
    if (s0 <= S(0)) {
      sigma_min = live_.sigma;
      narrow = live_.narrow;
    }
    for (std::size_t k = 0; k < size_ && s <= s1; ++k) {
      s += (at(k).p - prev).norm();
      prev = at(k).p;
      if (s >= s0 && s <= s1) {
        sigma_min = std::min(sigma_min, at(k).sigma);
        narrow = narrow || at(k).narrow;
      }
    }
    if (!std::isfinite(sigma_min)) sigma_min = live_.sigma;
  }

 private:
  struct Point {
    Vec2<S> p = Vec2<S>::Zero();
    S sigma = S(1);
    bool narrow = false;
  };

  /// k-th newest kept point, k < size_.
  Point& at(std::size_t k) { return pts_[(head_ + kCapacity - k) % kCapacity]; }
  const Point& at(std::size_t k) const { return pts_[(head_ + kCapacity - k) % kCapacity]; }

  void push(const Point& q) {
    head_ = (head_ + 1) % kCapacity;
    pts_[head_] = q;
    if (size_ < kCapacity) ++size_;
  }

  /// The point at arc length s behind the live position.
  Vec2<S> point(S s) const {
    Vec2<S> prev = live_.p;
    S left = s;
    for (std::size_t k = 0; k < size_; ++k) {
      const Vec2<S> q = at(k).p;
      const S len = (q - prev).norm();
      if (left <= len && len > S(0)) return prev + (left / len) * (q - prev);
      left -= len;
      prev = q;
    }
    // past the oldest point: along the oldest segment
    const Vec2<S> newer = size_ >= 2 ? at(size_ - 2).p : live_.p;
    Vec2<S> dir = prev - newer;
    const S n = dir.norm();
    dir = n > S(1e-9) ? Vec2<S>(dir / n) : Vec2<S>(-S(1), S(0));
    return prev + left * dir;
  }

  std::array<Point, kCapacity> pts_{};
  std::size_t size_ = 0, head_ = 0;
  Point live_{};
};

}  // namespace imavm
