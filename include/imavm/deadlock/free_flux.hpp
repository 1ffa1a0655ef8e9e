#pragma once
/// @file free_flux.hpp
/// Maximum free-flux escape heading, Eqs. (33)-(35), and the escape velocity, Eq. (36).

#include <cmath>
#include <cstddef>
#include <limits>
#include <vector>

#include "imavm/param_schema.hpp"
#include "imavm/perception/scan.hpp"

namespace imavm {

template <typename S = double>
struct EscapeParams {
  S window = S(0.7);     ///< Angular width of the window 1_W of Eq. (33) [rad], (0, 2 pi].
  S r_view = S(3.0);     ///< R_view of Eq. (33) [m], > 0.
  S v_base = S(0.5);     ///< v_base of Eq. (36) [m/s], > 0.
  S eta_boost = S(1.5);  ///< eta_boost of Eq. (36), >= 1.
  // the boundary_follow stage: after the retreat of Eqs. (33)-(36), along the boundary ...
  S follow_distance = S(0.6);  ///< ... keeping D_min at this distance [m], > 0 ...
  S clear_range = S(3.0);      ///< ... until every beam within clear_window of the operator's
                               ///< direction reaches this far [m], > 0 ...
  S clear_window = S(0.6);     ///< ... [rad], (0, pi] ...
  S pass_distance = S(1.0);    ///< ... and the robot is past the obstacle: this far beyond its entry
                               ///< point along the operator's direction at entry [m], >= 0, or with
                               ///< the nearest boundary behind it (a U-trap's mouth looks clear from
                               ///< in front of it) ...
  S t_follow_max = S(30.0);    ///< ... or this long [s], > 0.
  S side_hold = S(4.0);        ///< After it, the detour side is held this long [s], >= 0.

  template <class Self, class V>
  static void fields(Self& s, V& v) {
    using namespace bounds;
    v.number("window", s.window, "rad", left_open(0, 2 * pi<double>()),
             "angular width of the window 1_W of Eq. (33)");
    v.number("r_view", s.r_view, "m", above(0), "R_view of Eq. (33)");
    v.number("v_base", s.v_base, "m/s", above(0), "v_base of Eq. (36)");
    v.number("eta_boost", s.eta_boost, "", closed(1, 10), "eta_boost of Eq. (36)");
    v.number("follow_distance", s.follow_distance, "m", above(0),
             "after the retreat, the boundary is followed at this D_min ...", Stage::boundary_follow);
    v.number("clear_range", s.clear_range, "m", above(0),
             "... until every beam within clear_window of the operator's direction reaches this far ...",
             Stage::boundary_follow);
    v.number("clear_window", s.clear_window, "rad", left_open(0, pi<double>()), "... (that window) ...",
             Stage::boundary_follow);
    v.number("pass_distance", s.pass_distance, "m", at_least(0),
             "... and the robot is this far past its entry point along the operator's direction ...",
             Stage::boundary_follow);
    v.number("t_follow_max", s.t_follow_max, "s", above(0), "... or this long", Stage::boundary_follow);
    v.number("side_hold", s.side_hold, "s", at_least(0), "after it the detour side is held this long",
             Stage::boundary_follow);
  }
  void validate() const { validate_fields(*this, "EscapeParams"); }
};

template <typename S = double>
struct FluxHeading {
  S theta_esc_W = S(0);                ///< Eq. (34), world frame [rad], wrapped to [-pi, pi).
  std::size_t k_max = 0;               ///< Beam index of the heading.
  S flux = S(0);                       ///< F_{k_max} [m].
  Vec2<S> u_esc_W = Vec2<S>::UnitX();  ///< Eq. (35).
};

/// Eqs. (33)-(35). F_k = sum over the W+1 beams centred on k of clip(r, 0, R_view). A full-circle
/// scan (also one whose last beam repeats its first, ScanView::canonical) wraps around (the window centred on
/// the last beam continues with the first, so an opening spanning +-pi scores whole); otherwise beams outside
/// the field of view count as 0 (unknown = blocked). Among equal maxima (a plateau of openings wider than the
/// window) the centre of the longest run is taken, so the heading points at the middle of the widest deep
/// opening.
///
/// `work` must hold scan.count values (the flux of every beam); it lets the function run without
/// allocating. The overload without it allocates and is meant for tools and tests.
template <typename S>
FluxHeading<S> max_flux_heading(const ScanView<S>& raw, const EscapeParams<S>& p, S robot_yaw, S* work) {
  FluxHeading<S> out;
  const ScanView<S> scan = raw.canonical();  // a repeated last beam would count twice
  const std::size_t n = scan.count;
  if (n == 0 || work == nullptr) return out;
  const bool wrap = scan.is_full_circle();
  const long N = static_cast<long>(n);
  long half = static_cast<long>(std::lround(p.window / scan.angle_increment / S(2)));
  if (2 * half + 1 > N) half = (N - 1) / 2;
  // r^ of Eq. (33) at any index; no modulo on the hot path (|i| < 2N)
  auto r_hat = [&](long i) -> S {
    if (i < 0) {
      if (!wrap) return S(0);
      i += N;
    } else if (i >= N) {
      if (!wrap) return S(0);
      i -= N;
    }
    const S r = scan.ranges[static_cast<std::size_t>(i)];
    return r < p.r_view ? r : p.r_view;  // clip(r, 0, R_view); "no return" counts as R_view
  };
  S F = S(0);
  for (long j = -half; j <= half; ++j) F += r_hat(j);
  S best = F;
  work[0] = F;
  // the sliding sum; in the middle stretch both ends of the window lie inside the scan
  auto slide = [&](long k, S r_in, S r_out) {
    F += r_in - r_out;
    work[k] = F;
    if (F > best) best = F;
  };
  const long mid_lo = std::min(half + 1, N), mid_hi = std::max(mid_lo, N - half);  // [mid_lo, mid_hi)
  for (long k = 1; k < mid_lo; ++k) slide(k, r_hat(k + half), r_hat(k - 1 - half));
  const S* const r = scan.ranges;
  const S r_view = p.r_view;
  for (long k = mid_lo; k < mid_hi; ++k) {
    const S a = r[k + half], b = r[k - 1 - half];
    slide(k, a < r_view ? a : r_view, b < r_view ? b : r_view);
  }
  for (long k = mid_hi; k < N; ++k) slide(k, r_hat(k + half), r_hat(k - 1 - half));
  // longest run of near-maximal k (wrapping around a full circle), take its centre
  const S tol = S(1e-9) * (S(2 * half + 1) * p.r_view);
  // (equally long runs: the one centred nearest the robot's front, so that the choice does not
  // depend on the scan's direction)
  long best_start = 0, best_len = 0, run_start = 0, run_len = 0;
  S best_off = std::numeric_limits<S>::infinity();
  auto off_front = [&](long start, long len) {
    return std::abs(wrap_angle(scan.angle_min + (S(start) + S(0.5) * S(len - 1)) * scan.angle_increment));
  };
  // (a full circle is passed twice so that the run through the seam is seen whole; once that run
  // has ended, every later run repeats one of the first pass, and the second pass stops)
  const long passes = wrap ? 2 * N : N;
  for (long k = 0; k < passes; ++k) {
    const S Fk = work[k < N ? k : k - N];
    const bool in = Fk >= best - tol;
    if (in) {
      if (run_len == 0) run_start = k;
      ++run_len;
    }
    // a run is scored where it ends (or where the passes end)
    const bool ends = run_len > 0 && (!in || k + 1 == passes);
    if (ends && run_len <= N && run_len >= best_len) {
      const S off = off_front(run_start, run_len);
      if (run_len > best_len || off < best_off - S(1e-12)) {
        best_len = run_len;
        best_start = run_start;
        best_off = off;
      }
    }
    if (!in) run_len = 0;
    if (k >= N && !in) break;  // the run through the seam (if any) is scored
  }
  // the heading is the run's exact centre (between two beams for an even run), so that a mirrored
  // scan gives the mirrored heading; every beam maximal (open all round, no run ends): the front
  S centre = S(best_start) + S(0.5) * S(best_len - 1);
  if (best_len == 0) {
    centre = -scan.angle_min / scan.angle_increment;
    if (centre < S(0) || centre > S(N - 1)) centre = S(0);
  }
  long k_mid = std::lround(std::floor(centre));
  if (k_mid >= N) k_mid -= N;
  out.k_max = static_cast<std::size_t>(k_mid);
  out.flux = best;
  out.theta_esc_W = wrap_angle(scan.angle_min + centre * scan.angle_increment + robot_yaw);
  out.u_esc_W = Vec2<S>(std::cos(out.theta_esc_W), std::sin(out.theta_esc_W));
  return out;
}

template <typename S>
FluxHeading<S> max_flux_heading(const ScanView<S>& scan, const EscapeParams<S>& p, S robot_yaw) {
  std::vector<S> work(scan.count);
  return max_flux_heading(scan, p, robot_yaw, work.data());
}

namespace detail {
/// atan2(y, x) to within kFastAtan2Error rad (an odd polynomial for atan on [0, 1], folded into
/// the other octants); 0 at the origin. For finding beams near a bearing, where a window a beam
/// wide either side absorbs the error and an exact test decides.
template <typename S>
S fast_atan2(S y, S x) {
  const S ax = std::abs(x), ay = std::abs(y);
  const S hi = ax > ay ? ax : ay, lo = ax > ay ? ay : ax;
  if (!(hi > S(0))) return S(0);
  const S a = lo / hi, s = a * a;
  S r = a * (S(0.99997726) +
             s * (S(-0.33262347) +
                  s * (S(0.19354346) + s * (S(-0.11643287) + s * (S(0.05265332) + s * S(-0.01172120))))));
  if (ay > ax) r = pi<S>() / S(2) - r;
  if (x < S(0)) r = pi<S>() - r;
  return y < S(0) ? -r : r;
}
/// The largest error of fast_atan2 [rad], with room (the polynomial's is about 1e-5; a test checks
/// the bound over a million seeded points).
template <typename S>
constexpr S kFastAtan2Error = S(2e-5);
}  // namespace detail

/// The scan's ranges, each beam that crosses one of the segments [from_i, to_i] (world frame; the
/// virtual links of Eq. (14)) cut where it crosses: the free space of P_aug rather than of the raw
/// returns, so that a gap closed by virtual linking is not free flux in Eq. (33)
/// (docs/equations.md, “The free flux is that of P_aug”). The sensor is at the robot's position; `dirs` holds
/// the scan's beam directions (body frame, BeamDirections::update(scan) done); `out` must hold scan.count
/// values.
///
/// Each link tests only the beams between its ends' bearings. When `from_beam` and `to_beam` give
/// the beams its ends were returned on (LinkScratch's, -1 for an end that is not a return; an end
/// given a beam is that beam's return, at its range), the beams strictly between those two are the
/// run tested: an end's own beam meets the link at the end itself, at the range it already has.
/// Otherwise the bearings are measured: on a full circle the beams between them are one run of
/// indices (modulo the count), found without the general window search. Testing more beams than
/// needed cannot change the result (each beam keeps the nearest crossing), so the result is that
/// of testing every beam.
template <typename S>
void cut_at_links(const ScanView<S>& scan, const BeamDirections<S>& dirs, const Pose2<S>& pose,
                  const Vec2<S>* from, const Vec2<S>* to, std::size_t n_links, S* out,
                  const int* from_beam = nullptr, const int* to_beam = nullptr) {
  for (std::size_t i = 0; i < scan.count; ++i) out[i] = scan.ranges[i];
  const Mat2<S> Rt = rotation(pose.theta).transpose();
  const long N = static_cast<long>(scan.count);
  const bool circle =
      scan.is_full_circle() && scan.angle_increment > S(1e-6) && std::abs(scan.angle_min) < S(1e3);
  const S inc = scan.angle_increment, inv_inc = S(1) / inc;
  for (std::size_t l = 0; l < n_links; ++l) {
    // the ends are returns of known beams: the beams strictly between them, the shorter way round
    // (a segment spans less than a half turn seen from a point off it), are the run tested. An
    // end's own beam meets the link at that end, at the beam's range, so it is not cut; a link
    // between neighbouring beams (most of those of Eq. (14)) cuts nothing and is passed over
    // before its ends are transformed.
    long first = -1, run = 0;  // beams first + 1 .. first + run - 1 (mod N); first < 0: by the bearings
    if (from_beam != nullptr && to_beam != nullptr) {
      long lo = std::min(from_beam[l], to_beam[l]), hi = std::max(from_beam[l], to_beam[l]);
      if (lo >= 0 && hi < N) {
        long d = hi - lo;
        if (circle && d > N - d) {  // the shorter way crosses the seam: from hi on to lo
          std::swap(lo, hi);
          d = N - d;
        }
        if (S(d) * inc < S(0.9) * pi<S>()) {
          if (d <= 1) continue;
          first = lo;
          run = d;
        }
      }
    }
    const Vec2<S> a = Rt * Vec2<S>(from[l] - pose.p_W), b = Rt * Vec2<S>(to[l] - pose.p_W);  // body frame
    const Vec2<S> e = b - a;
    // the ray r u meets a + lambda e for lambda in [0, 1], r >= 0
    auto cut = [&](std::size_t k) {
      const Vec2<S>& u = dirs[k];
      const S den = u.x() * e.y() - u.y() * e.x();
      if (std::abs(den) < S(1e-12)) return true;  // parallel
      const S r = (a.x() * e.y() - a.y() * e.x()) / den;
      const S lambda = (a.x() * u.y() - a.y() * u.x()) / den;
      if (r >= S(0) && lambda >= S(0) && lambda <= S(1) && !(out[k] <= r)) out[k] = r;
      return true;
    };
    if (first >= 0) {
      long k = first + 1 == N ? 0 : first + 1;
      for (long t = 1; t < run; ++t) {
        cut(std::size_t(k));
        if (++k == N) k = 0;
      }
      continue;
    }
    // the beams between the ends' bearings (the shorter way round): the exact test above decides
    const S ta = detail::fast_atan2(a.y(), a.x());
    const S span = wrap_angle(detail::fast_atan2(b.y(), b.x()) - ta);
    const S err = S(2) * detail::kFastAtan2Error<S> + S(1e-9);
    if (circle && std::abs(span) < S(0.9) * pi<S>()) {
      // the indices between the ends' bearings (their error and round-off covered), taken modulo
      // the count
      const S half = S(0.5) * std::abs(span) + err;
      const S c = ta + S(0.5) * span - scan.angle_min;
      const S x_lo = (c - half) * inv_inc, x_hi = (c + half) * inv_inc;
      long lo = static_cast<long>(x_lo), hi = static_cast<long>(x_hi);  // truncated, then floor and ceil
      if (S(lo) > x_lo) --lo;
      if (S(hi) < x_hi) ++hi;
      long k = lo;
      while (k < 0) k += N;
      while (k >= N) k -= N;
      for (long t = lo; t <= hi; ++t) {
        cut(std::size_t(k));
        if (++k == N) k = 0;
      }
    } else {  // a beam and a half either side
      for_each_beam_within(scan, ta + S(0.5) * span, S(0.5) * std::abs(span) + S(1.5) * inc + err, cut);
    }
  }
}

/// True when every beam within window / 2 of `heading_B` (body frame) reaches `range` (or returns
/// nothing): the way the operator asks to go is open.
template <typename S>
bool direction_clear(const ScanView<S>& scan, S heading_B, S window, S range) {
  std::size_t n = 0;
  bool clear = true;
  for_each_beam_within(scan, heading_B, S(0.5) * window, [&](std::size_t i) {
    ++n;
    const S r = scan.ranges[i];
    clear = !(std::isfinite(r) && r < range);
    return clear;
  });
  return clear && n > 0;
}

/// Whether the way ahead is open (docs/equations.md, “Slow is not stuck”): no return of `scan` (body frame,
/// `dirs` its beam directions, matched to it) lies in the strip of `length` ahead of the robot's
/// centre along the body-frame heading `heading_B` and `half_width` either side of its line.
/// A leader that crawls through a passage its footprint fits is slow, not stuck, so the
/// net-progress index does not count while the way ahead is open; a wall, a post or a gap too
/// narrow for the footprint (or closed by virtual linking, in the scan cut at the links) across
/// the strip keeps it counting. `length` = 0: never open.
template <typename S>
bool way_ahead_open(const ScanView<S>& scan, const BeamDirections<S>& dirs, S heading_B, S length,
                    S half_width) {
  if (!(length > S(0)) || !std::isfinite(heading_B)) return false;
  const Vec2<S> u(std::cos(heading_B), std::sin(heading_B));
  bool open = true;
  for_each_beam_within(scan, heading_B, pi<S>() / S(2), [&](std::size_t i) {
    const S r = scan.ranges[i];
    if (!(r < scan.range_max) || !(r >= S(0))) return true;  // no return (or unusable): nothing there
    const Vec2<S> p = r * dirs[i];
    const S along = p.dot(u);
    if (along > S(0) && along <= length && std::abs(u.x() * p.y() - u.y() * p.x()) < half_width) open = false;
    return open;
  });
  return open;
}

/// Eq. (36): v_esc = eta_boost v_base u_esc.
template <typename S>
Vec2<S> escape_velocity(const EscapeParams<S>& p, const Vec2<S>& u_esc) {
  return p.eta_boost * p.v_base * u_esc;
}

}  // namespace imavm
