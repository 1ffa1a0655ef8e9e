#pragma once
/// @file formation.hpp
/// Leader-follower formation geometry with lateral compression: desired positions (Eq. (16)),
/// feedforward (Eq. (17)), nominal reference (Eq. (18)), passage-width scaling sigma
/// (Eqs. (48)-(50)) and the compliant gain (Eqs. (51)-(52)).

#include <algorithm>
#include <array>
#include <cmath>
#include <cstddef>
#include <limits>
#include <string>
#include <vector>

#include "imavm/param_schema.hpp"
#include "imavm/perception/scan.hpp"

namespace imavm {

template <typename S = double>
struct FormationParams {
  S k_p = S(1.5);         ///< k_p of Eq. (18) (Table 2) [1/s], > 0.
  S lambda_c = S(2.0);    ///< lambda_c of Eq. (51) [1/N], >= 0.
  S d_off = S(0.8);       ///< d_off of Eq. (49) [m], >= 0: twice r_safe, so a compressed slot stays
                          ///< outside the safety boundary (the paper's 0.2 m is for its chassis).
  S w_nom = S(1.6);       ///< w_nom of Eq. (49) (Table 2) [m], > 0.
  S sigma_min = S(0.35);  ///< sigma_min of Eq. (49), in (0, 1].
  S beta = S(0.3);        ///< beta of Eq. (50) per formation step, in (0, 1].
  S sector_center = S(1.5707963267948966);  ///< Centre of the left sector of Eq. (48) [rad]; the
                                            ///< right sector is its mirror. In (0, pi).
  S sector_half_width = S(0.5236);          ///< Half width of each lateral sector [rad], in (0, pi/2].
  S max_speed = S(1.2);                     ///< Every robot's speed limit: |v_L| and v_raw [m/s], > 0.
  // The trail and trail_sight stages (leader_trail.hpp):
  int trail_max_followers = 8;  ///< Formations of more followers keep Eq. (16) (a file of many
                                ///< lengths must back out whole from a dead end), >= 0.
  S trail_spacing = S(0.2);     ///< A trail point is kept every this much of the leader's travel [m], > 0.
  S trail_erase = S(0.3);       ///< The leader back within this of its trail cuts the loop [m], > 0.
  S trail_chord = S(0.5);       ///< Half chord of the trail's tangent [m], > 0: smooths the leader's chatter.
  S trail_lookahead = S(1.0);   ///< A follower compresses / closes up for what the trail meets this far
                                ///< ahead of its slot [m], >= 0.
  S column_spacing = S(1.0);    ///< Arc length between robots in single file [m], > 0.
  S trail_clearance = S(0.3);   ///< A slot is laid off the trail only as far as this clears the
                                ///< obstacle points; a follower that cannot see its slot with this
                                ///< clearance steers for the trail [m], > 0.
  S ahead_distance = S(2.0);    ///< The passage ahead of the leader is measured this far along its
                                ///< nominal motion (0: not at all) [m], >= 0.
  S give_way_range = S(2.0);    ///< A follower this far or nearer ahead of the leader's nominal motion ...
  S give_way_width = S(0.8);    ///< ... and this near its line gives way (moves on ahead) [m], > 0 both.
  S accel_max = S(4.0);         ///< The slew_limit stage: a follower's command changes by at most
                                ///< this [m/s^2] before its safety filter, > 0.
  S give_way_ramp = S(0.2);     ///< Beyond the give-way zone's edges the rule fades out linearly
                                ///< over this (“A follower's reference changes continuously”) [m], > 0.
  S team_margin = S(0.1);       ///< Returns this near a teammate's footprint are its own, not an
                                ///< obstacle's (“The robots are not obstacles of each other's scans”,
                                ///< team_filter.hpp) [m], >= 0.

  template <class Self, class V>
  static void fields(Self& s, V& v) {
    using namespace bounds;
    v.number("k_p", s.k_p, "1/s", above(0), "k_p of Eq. (18) (Table 2)");
    v.number("lambda_c", s.lambda_c, "1/N", at_least(0), "lambda_c of Eq. (51)");
    v.number("d_off", s.d_off, "m", at_least(0),
             "d_off of Eq. (49): twice r_safe, so a compressed slot stays outside the safety boundary");
    v.number("w_nom", s.w_nom, "m", above(0), "w_nom of Eq. (49) (Table 2)");
    v.number("sigma_min", s.sigma_min, "", left_open(0, 1), "sigma_min of Eq. (49)");
    v.number("beta", s.beta, "", left_open(0, 1), "beta of Eq. (50) per formation step");
    v.number("sector_center", s.sector_center, "rad", open(0, pi<double>()),
             "centre of the left sector of Eq. (48); the right one is its mirror");
    v.number("sector_half_width", s.sector_half_width, "rad", left_open(0, pi<double>() / 2),
             "half width of each lateral sector of Eq. (48)");
    v.number("max_speed", s.max_speed, "m/s", above(0), "every robot's speed limit: |v_L| and v_raw");
    v.number("trail_max_followers", s.trail_max_followers, "", closed(0, 1024),
             "formations of more followers keep Eq. (16)'s slots", Stage::trail);
    v.number("trail_spacing", s.trail_spacing, "m", above(0),
             "a trail point is kept every this much of the leader's travel", Stage::trail);
    v.number("trail_erase", s.trail_erase, "m", above(0),
             "the leader back within this of its trail cuts the loop", Stage::trail);
    v.number("trail_chord", s.trail_chord, "m", above(0),
             "half chord of the trail's tangent: smooths the leader's chatter", Stage::trail);
    v.number("trail_lookahead", s.trail_lookahead, "m", at_least(0),
             "a follower compresses for what the trail meets this far ahead of its slot", Stage::trail);
    v.number("column_spacing", s.column_spacing, "m", above(0), "arc length between robots in single file",
             Stage::trail);
    v.number("trail_clearance", s.trail_clearance, "m", above(0),
             "a slot is laid off the trail only as far as this clears the obstacle points", Stage::trail);
    v.number("ahead_distance", s.ahead_distance, "m", at_least(0),
             "the passage ahead of the leader is measured this far along its nominal motion (0: not at all)");
    v.number("give_way_range", s.give_way_range, "m", above(0),
             "a follower this far or nearer ahead of the leader's nominal motion ...", Stage::give_way);
    v.number("give_way_width", s.give_way_width, "m", above(0), "... and this near its line gives way",
             Stage::give_way);
    v.number("give_way_ramp", s.give_way_ramp, "m", above(0),
             "beyond the give-way zone's edges the rule fades out over this", Stage::give_way);
    v.number("accel_max", s.accel_max, "m/s^2", above(0),
             "a follower's command changes by at most this before its safety filter", Stage::slew_limit);
    v.number("team_margin", s.team_margin, "m", at_least(0),
             "returns this near a teammate's footprint are its own, not an obstacle's", Stage::team_filter);
  }
  void validate() const { validate_fields(*this, "FormationParams"); }
};

/// What the follower knows of the leader (over the formation network).
template <typename S = double>
struct LeaderState {
  Pose2<S> pose{};
  Vec2<S> v_W = Vec2<S>::Zero();  ///< v_L of Eq. (17), world frame.
  S omega = S(0);                 ///< omega_L [rad/s].
  S sigma = S(1);                 ///< Current formation scaling.
  int k_chi = 0;                  ///< The side the leader last took (Eq. (19)), 0: not known: the
                  ///< followers turn the same way (docs/equations.md, “A follower takes the leader's side”,
                  ///< “The followers keep the side the leader last took”).
  /// The leader's velocity before its safety filter (Eq. (39)); NaN when not known. Where it
  /// backs up towards the followers they give way along the trail (“The followers' slots lie along the
  /// leader's trail”).
  Vec2<S> v_nominal_W = Vec2<S>::Constant(std::numeric_limits<S>::quiet_NaN());
  /// The passage width w_obs of Eq. (48) at the leader [m]; +inf when not known (never narrow).
  S w_obs = std::numeric_limits<S>::infinity();
  /// The passage width ahead of the leader (passage_width_ahead()) [m]; +inf when not known.
  S w_ahead = std::numeric_limits<S>::infinity();
};

/// Eq. (16): p_id = p_L + R(theta_L) Lambda l_i0, Lambda = diag(1, sigma) (lateral only).
template <typename S>
Vec2<S> desired_position(const Vec2<S>& p_L, S theta_L, S sigma, const Vec2<S>& l_i0) {
  return p_L + rotation(theta_L) * Vec2<S>(l_i0.x(), sigma * l_i0.y());
}

/// “The followers' slots lie along the leader's trail”: where each follower stands in single file, as arc
/// length behind the leader along its trail: the followers ranked by how far behind the leader their slots
/// are (then by the lateral offset, left first, then by index), the k-th (from 1) at k column_spacing.
/// Configuration time only (allocates).
template <typename S>
std::vector<S> column_arcs(const std::vector<Vec2<S>>& offsets, S column_spacing) {
  std::vector<std::size_t> order(offsets.size());
  for (std::size_t i = 0; i < order.size(); ++i) order[i] = i;
  std::sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) {
    if (offsets[a].x() != offsets[b].x()) return offsets[a].x() > offsets[b].x();
    if (offsets[a].y() != offsets[b].y()) return offsets[a].y() > offsets[b].y();
    return a < b;
  });
  std::vector<S> arc(offsets.size(), S(0));
  for (std::size_t r = 0; r < order.size(); ++r) arc[order[r]] = S(r + 1) * column_spacing;
  return arc;
}

/// Eq. (17) (with the paper's typo i_i0 read as l_i0): v_ff = v_L + omega_L S R(theta_L) Lambda l_i0,
/// S = [0 -1; 1 0]. v_L is the leader's world-frame velocity.
template <typename S>
Vec2<S> feedforward_velocity(const Vec2<S>& v_L_W, S omega_L, S theta_L, S sigma, const Vec2<S>& l_i0) {
  const Vec2<S> r = rotation(theta_L) * Vec2<S>(l_i0.x(), sigma * l_i0.y());
  return v_L_W + omega_L * Vec2<S>(-r.y(), r.x());
}

/// Eq. (51): k_p* = k_p / (1 + lambda_c |R_i|).
template <typename S>
S compliant_gain(const FormationParams<S>& p, const nd<Vec2<S>>& R_i) {
  return p.k_p / (S(1) + p.lambda_c * R_i.norm());
}

/// Eqs. (18)/(52): v_raw = v_ff + k (p_id - p_i), with k = k_p (18) or k_p* (52); saturated at
/// max_speed keeping the direction.
template <typename S>
Vec2<S> raw_reference(const FormationParams<S>& p, const Vec2<S>& v_ff, const Vec2<S>& p_id,
                      const Vec2<S>& p_i, S k) {
  return saturate_norm(Vec2<S>(v_ff + k * (p_id - p_i)), p.max_speed);
}

/// Eq. (48): w_obs = min(R_left) + min(R_right) over the lateral sectors (beams within
/// sector_half_width of +-sector_center, the angle taken round the circle). A sector with no beam
/// counts as range_max.
template <typename S>
S passage_width(const ScanView<S>& scan, const FormationParams<S>& p) {
  return nearest_within(scan, p.sector_center, p.sector_half_width) +
         nearest_within(scan, -p.sector_center, p.sector_half_width);
}

/// “The followers' slots lie along the leader's trail”: the width of the passage ahead, so that the formation
/// closes up before the leader is in it rather than after. At stations x_k = p + k (d / 4) u, k = 1..4, along
/// the unit direction of motion u, the points within 0.25 m of the station's cross line are split by the side
/// of the line p + t u they lie on; the width at a station is the nearest lateral distance on the left plus
/// that on the right (a side with no point counts `range_max`), and the result is the smallest over the
/// stations: Eq. (48) measured across the way ahead. A station narrower than w_block is an obstacle across
/// the way, not a passage, and is left out (the leader will turn). Points world frame.
template <typename S>
S passage_width_ahead(const Vec2<S>* pts, std::size_t n, const Vec2<S>& p, const Vec2<S>& u, S d, S range_max,
                      S w_block) {
  const Vec2<S> left(-u.y(), u.x());
  std::array<S, 4> l, r;
  l.fill(range_max);
  r.fill(range_max);
  const S step = d / S(4);
  if (!(step > S(0))) return S(2) * range_max;
  const S band = S(0.25), inv_step = S(1) / step;
  for (std::size_t i = 0; i < n; ++i) {
    // one pass; a point's lateral offset is the same at every station, and it lies in the bands
    // of stations floor((a + band) / step) down to ceil((a - band) / step) (a > 0 there)
    const Vec2<S> r_i = pts[i] - p;
    const S a = r_i.dot(u);
    if (a < step - band || a > d + band) continue;
    const S lat = r_i.dot(left);
    S* const side = lat >= S(0) ? l.data() : r.data();
    const S off = std::abs(lat);
    for (int k = std::min(4, int((a + band) * inv_step)); k >= 1 && a - S(k) * step <= band; --k)
      side[k - 1] = std::min(side[k - 1], off);
  }
  S w = S(2) * range_max;
  for (std::size_t k = 0; k < 4; ++k)
    if (l[k] + r[k] >= w_block) w = std::min(w, l[k] + r[k]);
  return w;
}

/// Eq. (49): sigma_raw = sat((w_obs - d_off) / w_nom) to [sigma_min, 1].
template <typename S>
S sigma_raw(const FormationParams<S>& p, S w_obs) {
  return clamp((w_obs - p.d_off) / p.w_nom, p.sigma_min, S(1));
}

/// Eqs. (49)-(50) as a stateful filter at the formation rate (sigma starts at 1).
template <typename S = double>
class FormationScaler {
 public:
  explicit FormationScaler(const FormationParams<S>& p = {}) : p_(p) { p_.validate(); }
  void reset() { sigma_ = S(1); }
  S update(S w_obs) {
    if (std::isfinite(w_obs)) sigma_ = (S(1) - p_.beta) * sigma_ + p_.beta * sigma_raw(p_, w_obs);
    return sigma_;
  }
  S sigma() const { return sigma_; }

 private:
  FormationParams<S> p_;
  S sigma_ = S(1);
};

}  // namespace imavm
