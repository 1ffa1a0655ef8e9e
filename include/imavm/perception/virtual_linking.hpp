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
/// The pocket_closing stage (pocket_closing.hpp) closes, in the same pass, pockets whose mouth is
/// narrower than pocket_width (off with pocket_width = 0, as printed).

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <type_traits>
#include <utility>
#include <vector>

#include "imavm/param_schema.hpp"
#include "imavm/perception/pocket_closing.hpp"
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

/// One call of link_points: its inputs, working arrays and output, and what the Eq. (14) links,
/// the links across see-through gaps and the pocket_closing stage's bridges share: bridging two
/// returns with virtual points, index arithmetic over the scan, and the table of spans (links and
/// mouths, each kept once and bridged in an order that does not depend on the scan's).
template <typename S>
class LinkPass {
 public:
  /// A link or a mouth as the forward span [s, s + len] of scan indices (0 < len < N).
  struct Span {
    long s, len;
  };

  LinkPass(const PointBuffer<S>& in, bool wrap, const VirtualLinkingParams<S>& params, PointBuffer<S>& out,
           const Vec2<S>& sensor_W, LinkScratch<S>& work)
      : n(in.size()),
        N(static_cast<long>(n)),
        P(in.data()),
        R(in.ranges()),
        B(in.beams()),
        cyclic(wrap && n > 2),
        p(params),
        sensor(sensor_W),
        scratch(work),
        buffer(out),
        sink(out),
        dr2(params.delta_res * params.delta_res),
        lo2(S(1.01) * dr2),
        hi2(S(3.99) * dr2),
        w2(params.w_safe * params.w_safe),
        self2(S(0.25) * w2),
        look(std::min<long>(static_cast<long>(params.max_lookahead), cyclic ? N - 1 : N)) {}
  LinkPass(const LinkPass&) = delete;
  LinkPass& operator=(const LinkPass&) = delete;

  static constexpr unsigned char kStart = 1;  ///< flags: a chain of returns starts there

  /// The virtual points from P[i] towards P[i] + d (d = P[k] - P[i], |d|^2 = len2 > delta_res^2),
  /// both ends excluded, N_step = ceil(|d| / delta_res); the link is recorded in the scratch.
  /// False: the output is full.
  bool bridge(long i, long k, const Vec2<S>& d, S len2) { return bridge(sink, i, k, d, len2); }
  /// The same into `out` (an appender on the output).
  template <class Out>
  bool bridge(Out& out, long i, long k, const Vec2<S>& d, S len2) {
    const Vec2<S> a = P[i];
    if (scratch.links < scratch.link_from.size()) {
      scratch.link_from[scratch.links] = a;
      scratch.link_from_beam[scratch.links] = B[i];
      scratch.link_to_beam[scratch.links] = B[k];
      scratch.link_to[scratch.links++] = a + d;
    }
    // most links of a dense scan need one virtual point (N_step = 2), known without the square
    // root where |d|^2 is clear of the rounding at either end: |d| / delta_res in (1.005, 1.9975)
    if (len2 > lo2 && len2 < hi2) return out.push(a + S(0.5) * d);
    const int n_step = static_cast<int>(std::ceil(std::sqrt(len2) / p.delta_res));
    for (int m = 1; m < n_step; ++m)
      if (!out.push(a + (S(m) / S(n_step)) * d)) return false;
    return true;
  }
  /// The index i, wrapped on a full circle, or -1 outside a partial scan.
  long at(long i) const {
    if (cyclic) return i < 0 ? i + N : (i >= N ? i - N : i);
    return i < 0 || i >= N ? -1 : i;
  }
  S gap2(long i, long k) const { return (P[k] - P[i]).squaredNorm(); }
  /// Keeps a span once (the same one is found from both of its ends); false: the table is full.
  bool keep(const Span& sp) {
    for (int i = 0; i < n_spans; ++i)
      if (spans[i].s == sp.s && spans[i].len == sp.len) return true;
    if (n_spans == kSpans) return false;
    spans[n_spans++] = sp;
    return true;
  }
  /// A link that would pass within W_safe / 2 of the sensor is not made: the robot is in that gap
  /// already, and closing it would fence the robot in (docs/equations.md, “Which points Eq. (14)
  /// links”).
  bool around_self(long i, long k) const {
    const Vec2<S> e = P[k] - P[i], q = sensor - P[i];
    const S t = clamp(q.dot(e) / e.squaredNorm(), S(0), S(1));
    return (q - t * e).squaredNorm() < self2;
  }
  /// Bridges the kept spans (except those `skip(a, b)` says to: a dropped for b; nullptr: none) in
  /// an order that does not depend on the scan's (by the ranges of their ends), each from the end
  /// farther from the last point written, so that a block of virtual points does not continue the
  /// one before it in the buffer: the field weighs a point by its neighbours in the buffer, and
  /// these weights then come out the same for a mirrored scan. Empties the table. False: the
  /// output is full.
  template <class Skip>
  bool emit(const Skip& skip) {
    auto key = [&](const Span& x) {
      const S ra = rng[x.s], rb = rng[at(x.s + x.len)];
      return std::pair<S, S>(std::min(ra, rb), std::max(ra, rb));
    };
    Span* const sp = spans;
    const int count = n_spans;
    n_spans = 0;
    for (int i = 1; i < count; ++i)  // insertion sort: a few spans
      for (int k = i; k > 0 && key(sp[k]) < key(sp[k - 1]); --k) std::swap(sp[k], sp[k - 1]);
    for (int i = 0; i < count; ++i) {
      bool skipped = false;
      if constexpr (!std::is_same_v<Skip, std::nullptr_t>)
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
  }
  /// Steps from j to the end of its chain of returns in direction dir (-1: unknown, check each
  /// gap).
  long steps_to_end(long j, int dir) const {
    if (walk) return -1;
    if (n_breaks == 0) return N - 1;  // one closed ring
    const long* ub = std::upper_bound(breaks, breaks + n_breaks, j);
    const long start = ub == breaks ? breaks[n_breaks - 1] : ub[-1];
    long end = (ub == breaks + n_breaks ? breaks[0] : *ub) - 1;
    if (!cyclic && ub == breaks + n_breaks) end = N - 1;
    long s = dir > 0 ? end - j : j - start;
    return s < 0 ? s + N : s;
  }

  const std::size_t n;  ///< the input's points
  const long N;
  const Vec2<S>* const P;  ///< raw views of the input: the writes to the output cannot alias them
  const S* const R;
  const int* const B;
  const bool cyclic;  ///< a full circle of more than two points
  const VirtualLinkingParams<S>& p;
  const Vec2<S> sensor;
  LinkScratch<S>& scratch;
  PointBuffer<S>& buffer;  ///< the output
  typename PointBuffer<S>::Appender sink;
  const S dr2, lo2, hi2, w2, self2;
  const long look;   ///< points scanned for a link's or a pocket's far side
  S* rng = nullptr;  ///< each point's distance from the sensor, twice over (rng[i + n] = rng[i])
  unsigned char* flags = nullptr;
  static constexpr int kSpans = 64;
  Span spans[kSpans];
  int n_spans = 0;
  /// chain starts (a return W_safe or more from its predecessor, or the first of a partial scan),
  /// ascending, so that the far end of a chain is found without walking it
  static constexpr int kBreaks = 256;
  long breaks[kBreaks];
  int n_breaks = 0;
  bool walk = false;  ///< more chains than the table holds: walk each chain instead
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
  if (scratch.capacity() < in.size()) scratch = LinkScratch<S>(in.size());  // allocates: size it once instead
  scratch.links = 0;
  LinkPass<S> L(in, wrap, p, out, sensor, scratch);
  const std::size_t n = L.n;
  const Vec2<S>* const P = L.P;
  constexpr unsigned char kStart = LinkPass<S>::kStart;
  const S ms2 = p.min_spacing * p.min_spacing;
  const bool merging = ms2 > S(0);
  // Once per point: its distance from the sensor (from the scan when known, else measured) and
  // whether a chain of returns starts there (a return W_safe or more from its predecessor, or the
  // first of a partial scan).
  S* const rng = L.rng = scratch.range.data();
  unsigned char* const flags = L.flags = scratch.flags.data();
  for (std::size_t i = 0; i < n; ++i) {
    const S r = L.R[i];
    rng[i] = rng[i + n] = std::isnan(r) ? (P[i] - sensor).norm() : r;
    flags[i] = i == 0 ? (!L.cyclic || (P[0] - P[n - 1]).squaredNorm() >= L.w2)
                      : (P[i] - P[i - 1]).squaredNorm() >= L.w2;
  }
  // On a full circle the output starts at a chain start, so that the seam of the buffer falls
  // where the field's point weights do not reach across, and the weights are those of the cycle
  // whichever beam the scan starts with.
  std::size_t first = 0;
  if (L.cyclic)
    for (std::size_t j = 0; j < n; ++j)
      if (flags[j] & kStart) {
        first = j;
        break;
      }
  {
    // through a local appender (L.sink lives in memory, its address taken by the passes below), so
    // that the write position stays in a register; L.sink continues after it, truncated or not
    struct ResumeAfter {  // on every way out of the block
      typename PointBuffer<S>::Appender& pass;
      ~ResumeAfter() { pass.resume(); }
    } resume_after{L.sink};
    typename PointBuffer<S>::Appender sink(L.buffer, typename PointBuffer<S>::Appender::Resume{});
    for (std::size_t t = 0; t < n; ++t) {
      const std::size_t j = first + t < n ? first + t : first + t - n;
      const Vec2<S> a = P[j];
      // merge a return into the previous output point when they are closer than min_spacing (the
      // last return is always kept so that the wrap-around link starts from it)
      const bool is_last = t + 1 == n;
      const bool merge = merging && !sink.empty() && !is_last && (a - sink.back()).squaredNorm() < ms2;
      if (!merge && !sink.push(a)) return Status::truncated;
      if (is_last && !L.cyclic) continue;
      const std::size_t k = j + 1 < n ? j + 1 : 0;
      const Vec2<S> d = P[k] - a;
      const S len2 = d.squaredNorm();
      if (len2 < L.w2 && len2 > L.dr2 && !L.bridge(sink, long(j), long(k), d, len2)) return Status::truncated;
    }
  }
  if (n < 3) return Status::ok;
  const long N = L.N;
  using Span = typename LinkPass<S>::Span;

  // Eq. (14) across see-through gaps: where a chain of returns ends (its next return lies W_safe or
  // more away, the beams in between seeing what lies behind), the first later return closer than
  // W_safe is linked to it, whatever the returns in between are: a gap narrower than W_safe is
  // closed even with a wall behind it. The search stops where it would come back round to the
  // chain's own far end.
  for (long i = 0; i < N && !L.walk; ++i) {
    if (!(flags[i] & kStart)) continue;
    if (L.n_breaks == L.kBreaks)
      L.walk = true;
    else
      L.breaks[L.n_breaks++] = i;
  }
  auto own_end_of = [&](long j, int dir) -> long {  // the far end of j's chain, behind it
    if (L.walk) {
      long e = j;
      for (long t = 1; t < N; ++t) {
        const long q = L.at(j - dir * t);
        if (q < 0 || (flags[dir > 0 ? L.at(j - dir * (t - 1)) : q] & kStart)) break;
        e = q;
      }
      return e;
    }
    // the chain holding j starts at the last break <= j (cyclically: the last one overall)
    const long* const br = L.breaks;
    const int nb = L.n_breaks;
    const long* ub = std::upper_bound(br, br + nb, j);
    const long start = ub == br ? br[nb - 1] : ub[-1];
    if (dir > 0) return start;
    const long next_start = ub == br + nb ? br[0] : *ub;  // the chain after j's
    return L.at(next_start - 1) < 0 ? N - 1 : L.at(next_start - 1);
  };
  // from j, which ends its chain in direction dir (its neighbour that way starts another one)
  auto link_from_end = [&](long j, int dir) -> bool {
    const long next = L.at(j + dir);
    if (next < 0) return true;
    const long own_end = own_end_of(j, dir);
    if (next == own_end) return true;  // beyond the gap lies only j's own chain
    for (long step = 2; step <= L.look; ++step) {
      const long k = L.at(j + dir * step);
      if (k < 0 || k == j || k == own_end) break;
      const S g = L.gap2(j, k);
      if (!(g < L.w2)) continue;
      if (!L.keep(Span{dir > 0 ? j : k, step}) && !L.around_self(j, k)) {  // beyond the table: at once
        if (g > L.dr2 && !L.bridge(j, k, Vec2<S>(P[k] - P[j]), g)) return false;
      }
      break;
    }
    return true;
  };
  if (L.walk) {
    for (int dir : {1, -1})
      for (long j = 0; j < N; ++j) {
        const long next = L.at(j + dir);
        if (next >= 0 && (flags[dir > 0 ? next : j] & kStart) && !link_from_end(j, dir))
          return Status::truncated;
      }
  } else {
    // the chain ends are the points before the chain starts (forwards) and the starts themselves
    // (backwards), taken in ascending order
    const int b0 = L.n_breaks > 0 && L.breaks[0] == 0 ? 1 : 0;
    for (int b = b0; b < L.n_breaks; ++b)
      if (!link_from_end(L.breaks[b] - 1, 1)) return Status::truncated;
    if (b0 == 1 && L.cyclic && !link_from_end(N - 1, 1)) return Status::truncated;
    for (int b = 0; b < L.n_breaks; ++b)
      if (!link_from_end(L.breaks[b], -1)) return Status::truncated;
  }
  if (!L.emit(nullptr)) return Status::truncated;
  if (!(p.pocket_width > S(0))) return Status::ok;  // [pocket_closing]
  return close_pockets(L, p.pocket_width, p.pocket_depth, scratch.lips_forward.data(),
                       scratch.lips_backward.data())
             ? Status::ok
             : Status::truncated;
}

/// Eq. (14) as above, with working arrays allocated for the call (not for the real-time path).
template <typename S>
Status link_points(const PointBuffer<S>& in, bool wrap, const VirtualLinkingParams<S>& p, PointBuffer<S>& out,
                   const Vec2<S>& sensor = Vec2<S>::Zero()) {
  LinkScratch<S> scratch(in.size());
  return link_points(in, wrap, p, out, sensor, scratch);
}

}  // namespace imavm
