#pragma once
/// @file obstacle_memory.hpp
/// What a robot has seen of the obstacles and cannot see now (docs/equations.md, “A follower remembers what a
/// teammate hides”). A follower's scan has its teammates' returns dropped (“The robots are not obstacles of
/// each other's scans”, team_filter.hpp), so an obstacle behind a teammate is not in its point set: a slot or
/// a trail point beyond it looks in sight, and the follower pulls towards it through the obstacle (in the
/// 16-follower U-trap, five followers held against the trap's inside for the rest of the run, each with its
/// way out hidden by the next). The memory keeps one point per grid cell of every obstacle return seen, and
/// gives back those not seen in the present scan, for the sight tests of the trail (“The followers' slots lie
/// along the leader's trail”, “Following the trail out of sight”); the field, the modulation and the safety
/// filter keep using the present scan alone.
///
/// A remembered point is forgotten when a beam of the present scan (teammates' returns included,
/// so a teammate in front of it hides it rather than clearing it) passes beyond it, together with
/// its two neighbours (a wall seen at a grazing angle has one of them short of the point), or when
/// it has not been seen for `time` seconds. Fixed capacity (a dense array of the points and an
/// open-addressing index on their cells, allocated once); update() costs the points held and the
/// returns seen, and never allocates or throws.

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "imavm/common.hpp"
#include "imavm/param_schema.hpp"
#include "imavm/perception/scan.hpp"

namespace imavm {

template <typename S = double>
struct ObstacleMemoryParams {
  S time = S(30.0);  ///< A point not seen again for this long is forgotten [s], >= 0; 0: no memory.
  S cell = S(0.1);   ///< One point is kept per square cell of this side [m], > 0.
  std::size_t capacity = 4096;  ///< Points held at most, >= 1 (further ones are not kept).

  template <class Self, class V>
  static void fields(Self& s, V& v) {
    using namespace bounds;
    v.number("time", s.time, "s", at_least(0),
             "a point not seen again for this long is forgotten (0: no memory)", Stage::obstacle_memory);
    v.number("cell", s.cell, "m", above(0), "one point is kept per square cell of this side",
             Stage::obstacle_memory);
    v.number("capacity", s.capacity, "", closed(1, double(std::size_t(1) << 30)),
             "points held at most (further ones are not kept)", Stage::obstacle_memory);
  }
  void validate() const { validate_fields(*this, "ObstacleMemoryParams"); }
};

template <typename S = double>
class ObstacleMemory {
 public:
  explicit ObstacleMemory(const ObstacleMemoryParams<S>& p = {})
      : p_((p.validate(), p)), entries_(p.capacity), index_(table_size(p.capacity)), recalled_(p.capacity) {
    while ((std::size_t(1) << (64 - shift_)) < index_.size()) --shift_;
  }

  void reset() {
    std::fill(index_.begin(), index_.end(), Slot{});
    n_ = 0;
    now_ = S(0);
    recalled_.clear();
  }

  /// One step, dt after the last: forgets what the scan (as taken, teammates' returns included, at
  /// `pose`) sees through or what has not been seen for `time`, keeps `seen` (this step's obstacle
  /// returns, world frame), and gathers the remembered points that are not among them.
  void update(const ScanView<S>& scan, const Pose2<S>& pose, const PointBuffer<S>& seen, S dt) {
    recalled_.clear();
    if (!(p_.time > S(0))) return;
    now_ += dt;
    const S inv = S(1) / p_.cell;
    // neighbouring returns mostly fall in one cell: the entry of the last one is updated in place
    std::uint64_t last_key = 0;
    long last = -1;
    for (std::size_t i = 0; i < seen.size(); ++i) {
      const std::uint64_t key = key_of(seen[i], inv);
      if (last >= 0 && key == last_key) {
        entries_[std::size_t(last)].p = seen[i];
        continue;
      }
      last = insert(key, seen[i]);
      last_key = key;
    }
    const bool circle = scan.is_full_circle();
    const long n = static_cast<long>(scan.count);
    const bool can_see = n > 0 && scan.angle_increment > S(0);
    const S r2_max = scan.range_max * scan.range_max, to_beam = S(1) / scan.angle_increment;
    // from the last entry down, so that the one moved into a forgotten entry's place was judged
    for (std::size_t e = n_; e-- > 0;) {
      const Entry& m = entries_[e];
      if (m.t == now_) continue;  // seen this step
      bool forget = now_ - m.t > p_.time;
      const Vec2<S> d = m.p - pose.p_W;
      const S d2 = d.squaredNorm();
      if (!forget && can_see && d2 < r2_max) {
        const S dist = std::sqrt(d2);
        const long i = beam_index(scan, pose, d, to_beam);
        forget = true;  // the beam and both neighbours pass beyond the point
        for (long j = i - 1; j <= i + 1 && forget; ++j) {
          const long b = circle ? ((j % n) + n) % n : j;
          if (b < 0 || b >= n) {
            forget = false;  // outside the scan's field of view
          } else {
            const S r = scan.ranges[std::size_t(b)];
            forget = !(r < scan.range_max) || r > dist + p_.cell;
          }
        }
      }
      if (forget) erase(e);
    }
    for (std::size_t e = 0; e < n_; ++e)
      if (entries_[e].t != now_) recalled_.push(entries_[e].p);
  }

  /// The beam of `scan` (taken at `pose`) nearest the direction d (world frame) from the sensor,
  /// in [0, count] (count: the first beam again), or beyond the scan's field of view;
  /// `to_beam` = 1 / angle_increment.
  static long beam_index(const ScanView<S>& scan, const Pose2<S>& pose, const Vec2<S>& d, S to_beam) {
    const S a = wrap_angle(fast_atan2(d.y(), d.x()) - pose.theta - scan.angle_min);
    return std::lround((a < S(0) ? a + S(2) * pi<S>() : a) * to_beam);
  }
  /// atan2(y, x) to within 2e-6 rad (a beam is about 1e-2 apart), without the library call's cost.
  static S fast_atan2(S y, S x) {
    const S ax = std::abs(x), ay = std::abs(y);
    const S mx = std::max(ax, ay);
    if (!(mx > S(0))) return S(0);
    const S t = std::min(ax, ay) / mx, t2 = t * t;
    // a minimax polynomial for atan on [0, 1]
    S r = ((((S(-0.0117212) * t2 + S(0.05265332)) * t2 - S(0.11643287)) * t2 + S(0.19354346)) * t2 -
           S(0.33262347)) *
              t2 +
          S(0.99997726);
    r *= t;
    if (ay > ax) r = S(0.5) * pi<S>() - r;
    if (x < S(0)) r = pi<S>() - r;
    return y < S(0) ? -r : r;
  }

  /// The points remembered and not in the last update()'s `seen` (world frame).
  const PointBuffer<S>& recalled() const { return recalled_; }
  /// Points held.
  std::size_t size() const { return n_; }
  const ObstacleMemoryParams<S>& params() const { return p_; }

 private:
  struct Entry {
    std::uint64_t key = 0;
    Vec2<S> p = Vec2<S>::Zero();
    S t = S(0);
  };
  /// A slot of the index: the cell's key with the entry that holds it (-1: empty), so that a probe
  /// compares keys without reading the entries.
  struct Slot {
    std::uint64_t key = 0;
    std::int32_t entry = -1;
  };

  static std::size_t table_size(std::size_t capacity) {
    std::size_t n = 8;
    while (n < 2 * capacity) n *= 2;
    return n;
  }
  /// The cell of p (coordinates clamped to +-2^40 cells, so the conversion is defined anywhere).
  static std::uint64_t key_of(const Vec2<S>& p, S inv) {
    const auto ix = static_cast<std::uint64_t>(cell_floor(p.x() * inv));
    const auto iy = static_cast<std::uint64_t>(cell_floor(p.y() * inv));
    return (ix << 32) ^ (iy & 0xffffffffULL);
  }
  /// floor(x) clamped to +-2^40 (an integer, so clamping first is the same), without the library
  /// call: truncation, one down for a negative fraction.
  static std::int64_t cell_floor(S x) {
    const S lim = S(1099511627776.0);
    const S c = clamp(x, -lim, lim);
    const auto i = static_cast<std::int64_t>(c);
    return S(i) > c ? i - 1 : i;
  }
  /// Fibonacci hashing: the top bits of key times 2^64 / golden ratio, which both halves of the
  /// key (the cell's x in the high 32 bits, its y in the low) reach.
  std::size_t home(std::uint64_t key) const {
    const std::uint64_t h = key * 0x9E3779B97F4A7C15ULL;
    return static_cast<std::size_t>(h >> shift_);
  }
  /// The table slot that holds entry e.
  std::size_t slot_of(std::size_t e) const {
    const std::size_t mask = index_.size() - 1;
    std::size_t k = home(entries_[e].key);
    while (index_[k].entry != static_cast<std::int32_t>(e)) k = (k + 1) & mask;
    return k;
  }
  /// Keeps p as its cell's point, seen now; returns the cell's entry (-1: full, not kept).
  long insert(std::uint64_t key, const Vec2<S>& p) {
    const std::size_t mask = index_.size() - 1;
    for (std::size_t k = home(key);; k = (k + 1) & mask) {
      Slot& sl = index_[k];
      if (sl.entry < 0) {
        if (n_ >= entries_.size()) return -1;  // full: not kept
        entries_[n_] = Entry{key, p, now_};
        sl = Slot{key, static_cast<std::int32_t>(n_)};
        return long(n_++);
      }
      if (sl.key == key) {
        Entry& m = entries_[std::size_t(sl.entry)];
        m.p = p;
        m.t = now_;
        return sl.entry;
      }
    }
  }
  /// Removes entry e: its table slot by linear probing's backward shift, then the last entry moves
  /// into its place.
  void erase(std::size_t e) {
    const std::size_t mask = index_.size() - 1;
    std::size_t k = slot_of(e);
    index_[k] = Slot{};
    for (std::size_t j = (k + 1) & mask; index_[j].entry >= 0; j = (j + 1) & mask) {
      const std::size_t h = home(index_[j].key);
      // j stays when its home lies cyclically in (k, j]
      const bool stays = k <= j ? (k < h && h <= j) : (k < h || h <= j);
      if (stays) continue;
      index_[k] = index_[j];
      index_[j] = Slot{};
      k = j;
    }
    const std::size_t last = --n_;
    if (e != last) {
      index_[slot_of(last)].entry = static_cast<std::int32_t>(e);
      entries_[e] = entries_[last];
    }
  }

  ObstacleMemoryParams<S> p_;
  std::vector<Entry> entries_;  ///< the points held, [0, n_)
  std::vector<Slot> index_;     ///< open addressing on the cell
  unsigned shift_ = 64;         ///< 64 - log2(index_.size()): home()'s shift
  PointBuffer<S> recalled_;
  std::size_t n_ = 0;
  S now_ = S(0);
};

}  // namespace imavm
