#pragma once
/// @file pocket_closing.hpp
/// The pocket_closing stage (perception; the paper is silent, off with linking.pocket_width = 0):
/// a concave pocket whose mouth is narrower than pocket_width (a U-shaped trap the formation
/// cannot pass) and whose walls form one closed chain of returns (no see-through gap, so not a
/// corridor) is closed across its mouth, like an Eq. (14) gap, in the same pass as Eq. (14)
/// (virtual_linking.hpp's link_points).
///
/// Why: this is what lets the leader's "perceptual envelope encompass the formation-level physical
/// footprint" (Section 2.3.1): a mouth wider than one robot but narrower than the formation is not
/// a passage, and a leader that enters it only meets the deadlock machinery at its bottom.
///
/// How: candidates are the points where a chain of returns starts or the range has a local
/// minimum (the pocket's lips, seen from the sensor); from each, the last return k within
/// max_lookahead points that lies within pocket_width of p_j, with some return in between deeper
/// than both by pocket_depth, is joined to p_j. Lips are searched in both scan directions, so a
/// mirrored pocket is closed the same way; the same mouth found from either lip is bridged once,
/// and a bridge inside another one's pocket is dropped.
///
/// What it buys, measured by leaving it out: docs/stages.md (time to goal). No allocation, no
/// exceptions.

#include <algorithm>

#include "imavm/common.hpp"

namespace imavm {

/// The pocket_closing stage on a linking pass `L` (virtual_linking.hpp's LinkPass, after the
/// Eq. (14) links and their spans are bridged): finds the pockets' mouths and bridges them.
/// `lips_fwd`, `lips_bwd`: working arrays of the pass's point count. False: the output is full.
template <class Pass, typename S>
bool close_pockets(Pass& L, S pocket_width, S pocket_depth, long* lips_fwd, long* lips_bwd) {
  using Span = typename Pass::Span;
  const long N = L.N;
  const S* const rng = L.rng;
  const unsigned char* const flags = L.flags;
  constexpr unsigned char kStart = Pass::kStart;
  const S pw2 = pocket_width * pocket_width;
  auto inside = [&](const Span& a, const Span& b) {  // a within b, a != b
    long off = a.s - b.s;
    if (off < 0) off += N;
    return off + a.len <= b.len && a.len < b.len;
  };
  // lips, seen in direction dir: where a chain of returns starts, or a local range minimum, with
  // at least two more points that way; listed in ascending order, so that the search below visits
  // only them
  long n_fwd = 0, n_bwd = 0;
  for (long j = 0; j < N; ++j) {
    const S ra = rng[j];
    if (j >= 2 && j + 2 < N) {  // away from the ends: the same tests, with no wrapping
      const S r_prev = rng[j - 1], r_next = rng[j + 1];
      // written unconditionally, kept by the count (no branch on the ranges)
      lips_fwd[n_fwd] = j;
      n_fwd += (flags[j] & kStart) | ((r_prev >= ra) & (r_next > ra));
      lips_bwd[n_bwd] = j;
      n_bwd += (flags[j + 1] & kStart) | ((r_next >= ra) & (r_prev > ra));
      continue;
    }
    for (int dir : {1, -1}) {
      const long prev = L.at(j - dir), next = L.at(j + dir);
      if (next < 0 || L.at(j + 2 * dir) < 0) continue;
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
      const long avail = L.steps_to_end(j, dir);
      if (avail >= 0) {
        // the chain's end is known, so the walk stays in [0, N) but for the cyclic seam. Until a
        // return deeper than the lip by pocket_depth is passed no k qualifies (deepest > ra +
        // depth is implied by the test below), so that stretch only looks for that return: the
        // deepest range so far first exceeds ra + depth there.
        // The ranges are stored twice over (rng[i + N] = rng[i]), so that the walk needs no
        // wrapping: step s is virtual index v0 + dir s, the return v mod N.
        const long last = std::min(L.look, avail);
        const S open = ra + pocket_depth;
        const long v0 = dir > 0 ? j : j + N;
        long step = 1;
        const S* const r0 = rng + v0;
        for (; step + 3 <= last; step += 4)  // four returns a test: the search is most of the walk
          if ((r0[dir * step] > open) | (r0[dir * (step + 1)] > open) | (r0[dir * (step + 2)] > open) |
              (r0[dir * (step + 3)] > open))
            break;
        for (; step <= last; ++step) {
          const S rc = r0[dir * step];
          if (rc > open) {
            deepest = rc;
            ++step;
            break;
          }
        }
        for (; step <= last; ++step) {
          const long v = v0 + dir * step;
          const S rc = rng[v];
          if (deepest > rc + pocket_depth) {
            const long k = v >= N ? v - N : v;
            if (L.gap2(j, k) < pw2) {
              best = k;
              best_step = step;
            }
          }
          if (rc > deepest) deepest = rc;
        }
      } else {
        for (long step = 1; step <= L.look; ++step) {
          const long k = L.at(j + dir * step);
          if (k < 0 || k == j) break;
          if (flags[dir > 0 ? k : L.at(j + dir * (step - 1))] & kStart) break;
          const S rc = rng[k];
          if (step > 1 && deepest > std::max(ra, rc) + pocket_depth && L.gap2(j, k) < pw2) {
            best = k;
            best_step = step;
          }
          if (rc > deepest) deepest = rc;
        }
      }
      if (best < 0) continue;
      if (!L.keep(Span{dir > 0 ? j : best, best_step}) && !L.around_self(j, best)) {  // beyond the table
        const Vec2<S> e = L.P[best] - L.P[j];
        const S e2 = e.squaredNorm();
        if (e2 > L.dr2 && !L.bridge(j, best, e, e2)) return false;
      }
    }
  }
  return L.emit(inside);
}

}  // namespace imavm
