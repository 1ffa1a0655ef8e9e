#pragma once
/// @file virtual_linking.hpp
/// Virtual linking, Eq. (14): neighbouring obstacle points closer than W_safe are joined by
/// virtual points every delta_res, so that gaps the robot cannot pass are closed
/// (P_aug = P_obs U P_virt).
///
/// "Adjacent" means consecutive in scan order (consecutive returns, whatever number of
/// no-return beams lies between them), and the last point neighbours the first when the scan is a
/// full circle.
///
/// Pocket closing (an extension, off by default; the controllers turn it on): a concave pocket
/// whose mouth is narrower than pocket_width (a U-shaped trap the formation cannot pass) and whose
/// walls form one closed chain of returns (no see-through gap, so not a corridor) is closed across
/// its mouth. Candidates are the points where a chain of returns starts or the range has a local
/// minimum (the pocket's lips, seen from the sensor); from each, the last return k within
/// max_lookahead points that lies within pocket_width of p_j, with some return in between deeper
/// than both by pocket_depth, is joined to p_j like an Eq. (14) gap. This is what lets the leader's
/// "perceptual envelope encompass the formation-level physical footprint" (Section 2.3.1): a mouth
/// wider than one robot but narrower than the formation is not a passage.
#include <cmath>
#include <cstddef>

#include "imavm/scan.hpp"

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

  void validate() const {
    const char* o = "VirtualLinkingParams";
    check_positive(o, "w_safe", w_safe, "m");
    check_range(o, "delta_res", delta_res, S(0), w_safe, true, false, "m");
    check_range(o, "min_spacing", min_spacing, S(0), delta_res, false, false, "m");
    check_non_negative(o, "pocket_width", pocket_width, "m");
    check_positive(o, "pocket_depth", pocket_depth, "m");
  }
};

/// Eq. (14). Writes P_aug (the original points, each followed by the virtual points towards its
/// successor) to `out` and returns Status::truncated if `out` filled up. N_step = ceil(d /
/// delta_res) sub-intervals; the k = N_step point is p_{j+1} itself and is not duplicated.
template <typename S>
Status link_points(const PointBuffer<S>& in, bool wrap, const VirtualLinkingParams<S>& p, PointBuffer<S>& out,
                   const Vec2<S>& sensor = Vec2<S>::Zero()) {
  const std::size_t n = in.size();
  const Vec2<S>* const P = in.data();  // raw views: the writes to `out` cannot alias them
  const S* const R = in.ranges();
  typename PointBuffer<S>::Appender sink(out);
  const S dr = p.delta_res, dr2 = dr * dr;
  // the virtual points from a towards a + d (|d|^2 = len2 > delta_res^2), a and a + d excluded
  auto bridge = [&](const Vec2<S>& a, const Vec2<S>& d, S len2) -> bool {
    const int n_step = static_cast<int>(std::ceil(std::sqrt(len2) / dr));
    for (int k = 1; k < n_step; ++k)
      if (!sink.push(a + (S(k) / S(n_step)) * d)) return false;
    return true;
  };
  const S pw2 = p.pocket_width * p.pocket_width, w2 = p.w_safe * p.w_safe;
  auto range_of = [&](std::size_t i) {  // from the scan when known, else measured
    const S r = R[i];
    return std::isnan(r) ? (P[i] - sensor).norm() : r;
  };
  std::size_t bridged_to = 0;  // a candidate inside an already closed pocket is skipped
  const S ms2 = p.min_spacing * p.min_spacing;
  const bool merging = ms2 > S(0), pockets = p.pocket_width > S(0);
  // rolling state: ranges of j-1, j, j+1 and the squared gap from j-1 to j
  S r_prev = S(0), r_cur = pockets && n > 0 ? range_of(0) : S(0),
    r_next = pockets && n > 1 ? range_of(1) : S(0);
  S gap2_prev = w2;
  for (std::size_t j = 0; j < n; ++j) {
    const Vec2<S> a = P[j];
    // merge a return into the previous output point when they are closer than min_spacing (the
    // last return of the scan is always kept so that the wrap-around link starts from it)
    const bool merge = merging && !sink.empty() && j + 1 < n && (a - sink.back()).squaredNorm() < ms2;
    if (!merge && !sink.push(a)) return Status::truncated;
    const bool is_last = j + 1 == n;
    if (is_last && !(wrap && n > 2)) continue;
    const Vec2<S> d = (is_last ? P[0] : P[j + 1]) - a;
    const S len2 = d.squaredNorm();
    if (len2 < w2 && len2 > dr2 && !bridge(a, d, len2)) return Status::truncated;
    if (!pockets) continue;
    // pocket closing from the lips of a pocket (chain start or local range minimum)
    if (j + 2 < n) {
      const S ra = r_cur;
      const bool chain_start = j == 0 || gap2_prev >= w2;
      const bool local_min = j > 0 && r_prev >= ra && r_next > ra;
      if ((chain_start || local_min) && j >= bridged_to) {
        const std::size_t last = std::min(n - 1, j + p.max_lookahead);
        S deepest = S(0);
        std::size_t best = 0;
        for (std::size_t k = j + 1; k <= last; ++k) {
          const Vec2<S> c = P[k];
          // a pocket is a closed chain of returns: a see-through gap (a corridor, an opening)
          // ends the search
          if ((c - P[k - 1]).squaredNorm() >= w2) break;
          const S rc = range_of(k);
          if (k > j + 1 && deepest > std::max(ra, rc) + p.pocket_depth && (c - a).squaredNorm() < pw2)
            best = k;
          if (rc > deepest) deepest = rc;
        }
        if (best > 0) {
          const Vec2<S> e = P[best] - a;
          const S e2 = e.squaredNorm();
          if (e2 > dr2 && !bridge(a, e, e2)) return Status::truncated;
          bridged_to = best;
        }
      }
    }
    r_prev = r_cur;
    r_cur = r_next;
    r_next = j + 2 < n ? range_of(j + 2) : S(0);
    gap2_prev = len2;
  }
  return Status::ok;
}

}  // namespace imavm
