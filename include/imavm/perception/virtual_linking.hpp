#pragma once
/// @file virtual_linking.hpp
/// Virtual linking, Eq. (14): neighbouring obstacle points closer than W_safe are joined by
/// virtual points every delta_res, so that gaps the robot cannot pass are closed
/// (P_aug = P_obs U P_virt).
///
/// "Adjacent" means consecutive in scan order (consecutive returns, whatever number of
/// no-return beams lies between them), and the last point neighbours the first when the scan is a
/// full circle. A gap narrower than W_safe through which the sensor sees something farther away
/// (two wall ends with a wall behind) has no consecutive returns across it; where a chain of
/// returns ends, the nearest later return within W_safe is therefore linked too
/// (docs/equations.md, “Which points Eq. (14) links”).
///
/// Pocket closing (an extension, off by default; the controllers turn it on): a concave pocket
/// whose mouth is narrower than pocket_width (a U-shaped trap the formation cannot pass) and whose
/// walls form one closed chain of returns (no see-through gap, so not a corridor) is closed across
/// its mouth. Candidates are the points where a chain of returns starts or the range has a local
/// minimum (the pocket's lips, seen from the sensor); from each, the last return k within
/// max_lookahead points that lies within pocket_width of p_j, with some return in between deeper
/// than both by pocket_depth, is joined to p_j like an Eq. (14) gap. Lips are searched in both scan
/// directions, so a mirrored pocket is closed the same way. This is what lets the leader's
/// "perceptual envelope encompass the formation-level physical footprint" (Section 2.3.1): a mouth
/// wider than one robot but narrower than the formation is not a passage.
#include <algorithm>
#include <cmath>
#include <cstddef>
#include <type_traits>
#include <utility>
#include <vector>

#include "imavm/param_schema.hpp"
#include "imavm/perception/scan.hpp"

namespace imavm {

template <typename S = double>
struct VirtualLinkingParams {
  S w_safe = S(0.8);                ///< W_safe [m]: gaps narrower than this are closed. > 0. Choose it above
                                    ///< the chassis diameter plus a margin.
  S delta_res = S(0.05);            ///< delta_res [m]: spacing of the virtual points, in (0, w_safe].
  S min_spacing = S(0);             ///< Returns closer than this to the previous output point are merged
                                    ///< into it [m], in [0, delta_res]: the field weighs points by the
                                    ///< boundary length they stand for, so a dense scan need not cost more.
  S pocket_width = S(0);            ///< Close pockets with a mouth narrower than this [m]; 0 = off. >= 0.
  S pocket_depth = S(0.3);          ///< Range jump that opens a pocket [m], > 0.
  std::size_t max_lookahead = 200;  ///< Points scanned for a pocket's far side.

  template <class Self, class V>
  static void fields(Self& s, V& v) {
    using namespace bounds;
    v.number("w_safe", s.w_safe, "m", above(0), "W_safe of Eq. (14): gaps narrower than this are closed");
    v.number("delta_res", s.delta_res, "m", above(0), "delta_res of Eq. (14): spacing of the virtual points");
    v.number("min_spacing", s.min_spacing, "m", at_least(0),
             "returns closer than this to the previous point are merged");
    v.number("pocket_width", s.pocket_width, "m", at_least(0),
             "pockets with a mouth narrower than this are closed", Stage::pocket_closing);
    v.number("pocket_depth", s.pocket_depth, "m", above(0), "range jump that opens a pocket",
             Stage::pocket_closing);
    v.number("max_lookahead", s.max_lookahead, "", closed(1, 1e6), "points scanned for a pocket's far side",
             Stage::pocket_closing);
    v.require(s.delta_res <= s.w_safe, "delta_res", "delta_res <= w_safe");
    v.require(s.min_spacing <= s.delta_res, "min_spacing", "min_spacing <= delta_res");
  }
  void validate() const { validate_fields(*this, "VirtualLinkingParams"); }
};

/// Per-point working arrays of link_points (allocated once by the caller, so that the real-time
/// path does not allocate): the distance of each return from the sensor, and flags (a chain of
/// returns starts there; a pocket's lip seen forwards, backwards).
///
/// It also keeps the virtual links of the call, as segments (the first `capacity` of them), with
/// the scan beam of each end (PointBuffer::beam; -1 when the input did not say): what the
/// free-flux search needs to see a gap closed by Eq. (14) as closed, and to find the beams a
/// link crosses without measuring bearings.
template <typename S>
struct LinkScratch {
  explicit LinkScratch(std::size_t capacity = 0)
      : range(2 * capacity),
        flags(capacity),
        lips_forward(capacity),
        lips_backward(capacity),
        link_from(capacity),
        link_to(capacity),
        link_from_beam(capacity),
        link_to_beam(capacity) {}
  std::size_t capacity() const { return flags.size(); }
  std::vector<S> range;  ///< twice over: range[i + n] = range[i] for the n points of a call
  std::vector<unsigned char> flags;
  std::vector<long> lips_forward, lips_backward;  ///< the pockets' lips in each direction, ascending
  std::vector<Vec2<S>> link_from, link_to;        ///< the virtual links of the last call: [0, links)
  std::vector<int> link_from_beam, link_to_beam;  ///< the beams of their ends (-1: unknown)
  std::size_t links = 0;
};

/// Eq. (14). Writes P_aug (the original points, each followed by the virtual points towards its
/// successor, then the virtual points across the pockets' mouths) to `out` and returns
/// Status::truncated if `out` filled up. N_step = ceil(d / delta_res) sub-intervals; the k = N_step
/// point is p_{j+1} itself and is not duplicated.
///
/// The result does not depend on the direction or the starting beam of the scan (with min_spacing
/// = 0, merging being sequential by nature): the Eq. (14) links join neighbours, and pockets are
/// searched from their lips in both directions (cyclically on a full circle), the same mouth found
/// from either lip is bridged once, and a bridge inside another one's pocket is dropped. A
/// mirrored world therefore gives the mirrored P_aug.
///
/// `scratch` should hold in.size() points; a smaller one is enlarged (an allocation).
template <typename S>
Status link_points(const PointBuffer<S>& in, bool wrap, const VirtualLinkingParams<S>& p, PointBuffer<S>& out,
                   const Vec2<S>& sensor, LinkScratch<S>& scratch) {
  const std::size_t n = in.size();
  if (scratch.capacity() < n) scratch = LinkScratch<S>(n);  // allocates: size it once instead
  scratch.links = 0;
  const Vec2<S>* const P = in.data();  // raw views: the writes to `out` cannot alias them
  const S* const R = in.ranges();
  const int* const B = in.beams();
  typename PointBuffer<S>::Appender sink(out);
  const S dr = p.delta_res, dr2 = dr * dr;
  const S lo2 = S(1.01) * dr2, hi2 = S(3.99) * dr2;  // |d| / delta_res in (1.005, 1.9975): N_step = 2
  // the virtual points from a = P[i] towards a + d (d = P[k] - P[i], |d|^2 = len2 > delta_res^2),
  // a and a + d excluded
  auto bridge = [&](long i, long k, const Vec2<S>& d, S len2) -> bool {
    const Vec2<S> a = P[i];
    if (scratch.links < scratch.link_from.size()) {
      scratch.link_from[scratch.links] = a;
      scratch.link_from_beam[scratch.links] = B[i];
      scratch.link_to_beam[scratch.links] = B[k];
      scratch.link_to[scratch.links++] = a + d;
    }
    // N_step = ceil(|d| / delta_res); most links of a dense scan need one virtual point (N_step =
    // 2), known without the square root where |d|^2 is clear of the rounding at either end
    if (len2 > lo2 && len2 < hi2) return sink.push(a + S(0.5) * d);
    const int n_step = static_cast<int>(std::ceil(std::sqrt(len2) / dr));
    for (int m = 1; m < n_step; ++m)
      if (!sink.push(a + (S(m) / S(n_step)) * d)) return false;
    return true;
  };
  const S w2 = p.w_safe * p.w_safe;
  const S ms2 = p.min_spacing * p.min_spacing;
  const bool merging = ms2 > S(0);
  const bool cyclic = wrap && n > 2;
  // Once per point: its distance from the sensor (from the scan when known, else measured) and
  // whether a chain of returns starts there (a return W_safe or more from its predecessor, or the
  // first of a partial scan).
  S* const rng = scratch.range.data();
  unsigned char* const flags = scratch.flags.data();
  constexpr unsigned char kStart = 1;
  for (std::size_t i = 0; i < n; ++i) {
    const S r = R[i];
    rng[i] = rng[i + n] = std::isnan(r) ? (P[i] - sensor).norm() : r;
    flags[i] =
        i == 0 ? (!cyclic || (P[0] - P[n - 1]).squaredNorm() >= w2) : (P[i] - P[i - 1]).squaredNorm() >= w2;
  }
  // On a full circle the output starts at a chain start, so that the seam of the buffer falls
  // where the field's point weights do not reach across, and the weights are those of the cycle
  // whichever beam the scan starts with.
  std::size_t first = 0;
  if (cyclic)
    for (std::size_t j = 0; j < n; ++j)
      if (flags[j] & kStart) {
        first = j;
        break;
      }
  for (std::size_t t = 0; t < n; ++t) {
    const std::size_t j = first + t < n ? first + t : first + t - n;
    const Vec2<S> a = P[j];
    // merge a return into the previous output point when they are closer than min_spacing (the
    // last return is always kept so that the wrap-around link starts from it)
    const bool is_last = t + 1 == n;
    const bool merge = merging && !sink.empty() && !is_last && (a - sink.back()).squaredNorm() < ms2;
    if (!merge && !sink.push(a)) return Status::truncated;
    if (is_last && !cyclic) continue;
    const std::size_t k = j + 1 < n ? j + 1 : 0;
    const Vec2<S> d = P[k] - a;
    const S len2 = d.squaredNorm();
    if (len2 < w2 && len2 > dr2 && !bridge(long(j), long(k), d, len2)) return Status::truncated;
  }
  if (n < 3) return Status::ok;
  // Index arithmetic: cyclic on a full circle, else within [0, n).
  const long N = static_cast<long>(n);
  auto at = [&](long i) -> long {  // the index i, wrapped, or -1 outside a partial scan
    if (cyclic) return i < 0 ? i + N : (i >= N ? i - N : i);
    return i < 0 || i >= N ? -1 : i;
  };
  auto gap2 = [&](long i, long k) { return (P[k] - P[i]).squaredNorm(); };
  const long look = std::min<long>(static_cast<long>(p.max_lookahead), cyclic ? N - 1 : N);
  // a link or a mouth as the forward span [s, s + len] of scan indices (0 < len < N)
  struct Span {
    long s, len;
  };
  constexpr int kSpans = 64;
  Span spans[kSpans];
  int n_spans = 0;
  // keeps a span once (the same one is found from both of its ends); false: the table is full
  auto keep = [&](const Span& sp) {
    for (int i = 0; i < n_spans; ++i)
      if (spans[i].s == sp.s && spans[i].len == sp.len) return true;
    if (n_spans == kSpans) return false;
    spans[n_spans++] = sp;
    return true;
  };

  // a link that would pass within W_safe / 2 of the sensor is not made: the robot is in that gap
  // already, and closing it would fence the robot in (docs/equations.md, “Which points Eq. (14) links”)
  const S self2 = S(0.25) * w2;
  auto around_self = [&](long i, long k) {
    const Vec2<S> e = P[k] - P[i], q = sensor - P[i];
    const S t = clamp(q.dot(e) / e.squaredNorm(), S(0), S(1));
    return (q - t * e).squaredNorm() < self2;
  };
  // Bridges the kept spans (except those `skip` says to) in an order that does not depend on the
  // scan's (by the ranges of their ends), each from the end farther from the last point written,
  // so that a block of virtual points does not continue the one before it in the buffer: the
  // field weighs a point by its neighbours in the buffer, and these weights then come out the
  // same for a mirrored scan.
  auto emit = [&](Span* sp, int count, auto skip) -> bool {
    auto key = [&](const Span& x) {
      const S ra = rng[x.s], rb = rng[at(x.s + x.len)];
      return std::pair<S, S>(std::min(ra, rb), std::max(ra, rb));
    };
    for (int i = 1; i < count; ++i)  // insertion sort: a few spans
      for (int k = i; k > 0 && key(sp[k]) < key(sp[k - 1]); --k) std::swap(sp[k], sp[k - 1]);
    for (int i = 0; i < count; ++i) {
      bool skipped = false;
      if constexpr (!std::is_same_v<decltype(skip), std::nullptr_t>)
        for (int k = 0; k < count && !skipped; ++k) skipped = k != i && skip(sp[i], sp[k]);
      long a = sp[i].s, b = at(sp[i].s + sp[i].len);
      if (skipped || around_self(a, b)) continue;
      if (rng[b] < rng[a]) std::swap(a, b);
      if (!sink.empty() && (P[b] - sink.back()).squaredNorm() > (P[a] - sink.back()).squaredNorm())
        std::swap(a, b);
      const Vec2<S> e = P[b] - P[a];
      const S e2 = e.squaredNorm();
      if (e2 > dr2 && !bridge(a, b, e, e2)) return false;
    }
    return true;
  };

  // Eq. (14) across see-through gaps: where a chain of returns ends (its next return lies W_safe or
  // more away, the beams in between seeing what lies behind), the first later return closer than
  // W_safe is linked to it, whatever the returns in between are: a gap narrower than W_safe is
  // closed even with a wall behind it. The search stops where it would come back round to the
  // chain's own far end.
  // chain starts (a return W_safe or more from its predecessor, or the first of a partial scan),
  // ascending, so that the far end of a chain is found without walking it
  constexpr int kBreaks = 256;
  long breaks[kBreaks];
  int n_breaks = 0;
  bool walk = false;  // more chains than the table holds: walk each chain instead
  for (long i = 0; i < N && !walk; ++i) {
    if (!(flags[i] & kStart)) continue;
    if (n_breaks == kBreaks)
      walk = true;
    else
      breaks[n_breaks++] = i;
  }
  auto own_end_of = [&](long j, int dir) -> long {  // the far end of j's chain, behind it
    if (walk) {
      long e = j;
      for (long t = 1; t < N; ++t) {
        const long q = at(j - dir * t);
        if (q < 0 || (flags[dir > 0 ? at(j - dir * (t - 1)) : q] & kStart)) break;
        e = q;
      }
      return e;
    }
    // the chain holding j starts at the last break <= j (cyclically: the last one overall)
    const long* ub = std::upper_bound(breaks, breaks + n_breaks, j);
    const long start = ub == breaks ? breaks[n_breaks - 1] : ub[-1];
    if (dir > 0) return start;
    const long next_start = ub == breaks + n_breaks ? breaks[0] : *ub;  // the chain after j's
    return at(next_start - 1) < 0 ? N - 1 : at(next_start - 1);
  };
  // steps from j to the end of its chain in direction dir (-1: unknown, check each gap)
  auto steps_to_end = [&](long j, int dir) -> long {
    if (walk) return -1;
    if (n_breaks == 0) return N - 1;  // one closed ring
    const long* ub = std::upper_bound(breaks, breaks + n_breaks, j);
    const long start = ub == breaks ? breaks[n_breaks - 1] : ub[-1];
    long end = (ub == breaks + n_breaks ? breaks[0] : *ub) - 1;
    if (!cyclic && ub == breaks + n_breaks) end = N - 1;
    long s = dir > 0 ? end - j : j - start;
    return s < 0 ? s + N : s;
  };
  // from j, which ends its chain in direction dir (its neighbour that way starts another one)
  auto link_from_end = [&](long j, int dir) -> bool {
    const long next = at(j + dir);
    if (next < 0) return true;
    const long own_end = own_end_of(j, dir);
    if (next == own_end) return true;  // beyond the gap lies only j's own chain
    for (long step = 2; step <= look; ++step) {
      const long k = at(j + dir * step);
      if (k < 0 || k == j || k == own_end) break;
      const S g = gap2(j, k);
      if (!(g < w2)) continue;
      if (!keep(Span{dir > 0 ? j : k, step}) && !around_self(j, k)) {  // beyond the table: at once
        if (g > dr2 && !bridge(j, k, Vec2<S>(P[k] - P[j]), g)) return false;
      }
      break;
    }
    return true;
  };
  if (walk) {
    for (int dir : {1, -1})
      for (long j = 0; j < N; ++j) {
        const long next = at(j + dir);
        if (next >= 0 && (flags[dir > 0 ? next : j] & kStart) && !link_from_end(j, dir))
          return Status::truncated;
      }
  } else {
    // the chain ends are the points before the chain starts (forwards) and the starts themselves
    // (backwards), taken in ascending order
    const int b0 = n_breaks > 0 && breaks[0] == 0 ? 1 : 0;
    for (int b = b0; b < n_breaks; ++b)
      if (!link_from_end(breaks[b] - 1, 1)) return Status::truncated;
    if (b0 == 1 && cyclic && !link_from_end(N - 1, 1)) return Status::truncated;
    for (int b = 0; b < n_breaks; ++b)
      if (!link_from_end(breaks[b], -1)) return Status::truncated;
  }
  if (!emit(spans, n_spans, nullptr)) return Status::truncated;
  if (!(p.pocket_width > S(0))) return Status::ok;

  // pocket closing
  n_spans = 0;
  const S pw2 = p.pocket_width * p.pocket_width;
  auto inside = [&](const Span& a, const Span& b) {  // a within b, a != b
    long off = a.s - b.s;
    if (off < 0) off += N;
    return off + a.len <= b.len && a.len < b.len;
  };
  // lips, seen in direction dir: where a chain of returns starts, or a local range minimum, with
  // at least two more points that way; listed in ascending order, so that the search below visits
  // only them
  long* const lips_fwd = scratch.lips_forward.data();
  long* const lips_bwd = scratch.lips_backward.data();
  long n_fwd = 0, n_bwd = 0;
  for (long j = 0; j < N; ++j) {
    const S ra = rng[j];
    if (j >= 2 && j + 2 < N) {  // away from the ends: the same tests, with no wrapping
      const S r_prev = rng[j - 1], r_next = rng[j + 1];
      if ((flags[j] & kStart) || (r_prev >= ra && r_next > ra)) lips_fwd[n_fwd++] = j;
      if ((flags[j + 1] & kStart) || (r_next >= ra && r_prev > ra)) lips_bwd[n_bwd++] = j;
      continue;
    }
    for (int dir : {1, -1}) {
      const long prev = at(j - dir), next = at(j + dir);
      if (next < 0 || at(j + 2 * dir) < 0) continue;
      const bool chain_start = prev < 0 || (flags[dir > 0 ? j : prev] & kStart);
      const bool local_min = prev >= 0 && rng[prev] >= ra && rng[next] > ra;
      if (chain_start || local_min) (dir > 0 ? lips_fwd[n_fwd++] : lips_bwd[n_bwd++]) = j;
    }
  }
  for (int dir : {1, -1}) {
    const long* const lips = dir > 0 ? lips_fwd : lips_bwd;
    const long n_lips = dir > 0 ? n_fwd : n_bwd;
    for (long l = 0; l < n_lips; ++l) {
      const long j = lips[l];
      const S ra = rng[j];
      S deepest = S(0);
      long best = -1, best_step = 0;
      // a pocket is a closed chain of returns: a see-through gap (a corridor, an opening) ends the
      // search, at the chain's end
      const long avail = steps_to_end(j, dir);
      if (avail >= 0) {
        // the chain's end is known, so the walk stays in [0, N) but for the cyclic seam. Until a
        // return deeper than the lip by pocket_depth is passed no k qualifies (deepest > ra +
        // depth is implied by the test below), so that stretch only looks for that return: the
        // deepest range so far first exceeds ra + depth there.
        // The ranges are stored twice over (rng[i + N] = rng[i]), so that the walk needs no
        // wrapping: step s is virtual index v0 + dir s, the return v mod N.
        const long last = std::min(look, avail);
        const S open = ra + p.pocket_depth;
        const long v0 = dir > 0 ? j : j + N;
        long step = 1;
        for (; step <= last; ++step) {
          const S rc = rng[v0 + dir * step];
          if (rc > open) {
            deepest = rc;
            ++step;
            break;
          }
        }
        for (; step <= last; ++step) {
          const long v = v0 + dir * step;
          const S rc = rng[v];
          if (deepest > rc + p.pocket_depth) {
            const long k = v >= N ? v - N : v;
            if (gap2(j, k) < pw2) {
              best = k;
              best_step = step;
            }
          }
          if (rc > deepest) deepest = rc;
        }
      } else {
        for (long step = 1; step <= look; ++step) {
          const long k = at(j + dir * step);
          if (k < 0 || k == j) break;
          if (flags[dir > 0 ? k : at(j + dir * (step - 1))] & kStart) break;
          const S rc = rng[k];
          if (step > 1 && deepest > std::max(ra, rc) + p.pocket_depth && gap2(j, k) < pw2) {
            best = k;
            best_step = step;
          }
          if (rc > deepest) deepest = rc;
        }
      }
      if (best < 0) continue;
      if (!keep(Span{dir > 0 ? j : best, best_step}) && !around_self(j, best)) {  // beyond the table
        const Vec2<S> e = P[best] - P[j];
        const S e2 = e.squaredNorm();
        if (e2 > dr2 && !bridge(j, best, e, e2)) return Status::truncated;
      }
    }
  }
  return emit(spans, n_spans, inside) ? Status::ok : Status::truncated;
}

/// Eq. (14) as above, with working arrays allocated for the call (not for the real-time path).
template <typename S>
Status link_points(const PointBuffer<S>& in, bool wrap, const VirtualLinkingParams<S>& p, PointBuffer<S>& out,
                   const Vec2<S>& sensor = Vec2<S>::Zero()) {
  LinkScratch<S> scratch(in.size());
  return link_points(in, wrap, p, out, sensor, scratch);
}

}  // namespace imavm
