#pragma once
/// @file anisotropic_field.hpp
/// Anisotropic generalized distance field, Eq. (13a)-(13b), and the repulsion F_env of Eq. (15).
///
/// D_i(x) = sqrt((x - p_i)^T A (x - p_i)), A = R(theta_h) diag(1/lambda_long^2, 1/lambda_lat^2)
/// R(theta_h)^T. lambda_long, lambda_lat are dimensionless scalings of the Euclidean metric: with
/// lambda_long = 1.5 a point straight ahead at 1.8 m is "as close" as a point abeam at 1.2 m.
///
/// Heading theta_h: for an omnidirectional robot that translates without turning, the field is
/// elongated along the direction of travel (the commanded velocity), not the body yaw; see
/// HeadingTracker and docs/equations.md.
///
/// Repulsion: U_rep = sum_i w_i eta/2 (1/D_i - 1/rho_0)^2 over the points with D_i < rho_0 (the
/// cut-off), and F_env = -grad U_rep = sum_i w_i eta (1/D_i - 1/rho_0) / D_i^2 grad D_i. For an
/// isotropic metric |grad D_i| = 1 and this is Eq. (15) with n_i = grad D_i; for an anisotropic one
/// we keep the paper's first equality F_env = -grad U_rep exact (checked by finite differences).
///
/// Point weights w_i (an addition to Eq. (15)): a literal sum over points grows with the scan's
/// resolution (a 1080-beam LiDAR would feel three times the force of a 360-beam one, and every
/// gain downstream - K_h, lambda_c - would change meaning). Each point therefore stands for the
/// length of boundary it samples: w_i = ds_i / reference_length, ds_i = half the distance to each
/// neighbour in scan order, each half capped at spacing_cap / 2 (a neighbour further away is
/// another surface). With reference_length = 1 m, F_env is a repulsion per metre of boundary.

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <limits>

#include "imavm/param_schema.hpp"
#include "imavm/perception/scan.hpp"

namespace imavm {

template <typename S = double>
struct AnisotropicFieldParams {
  S eta = S(2.0);               ///< eta, repulsion gain (Table 1) [N m^2 per point], > 0.
  S rho_0 = S(1.2);             ///< rho_0, influence radius (Table 1) [m], > 0.
  S lambda_long = S(1.5);       ///< Longitudinal sensitivity scaling (Eq. (13a)), >= lambda_lat.
  S lambda_lat = S(1.0);        ///< Lateral sensitivity scaling (Eq. (13a)), > 0.
  S d_floor = S(0.05);          ///< Smallest D_i used in Eq. (15) [m], in (0, rho_0): bounds the force.
  S reference_length = S(1.0);  ///< Boundary length that weighs as one point of Eq. (15) [m], > 0.
  S spacing_cap = S(0.1);       ///< Largest neighbour spacing counted as one surface [m], > 0.

  template <class Self, class V>
  static void fields(Self& s, V& v) {
    using namespace bounds;
    v.number("eta", s.eta, "N m^2", above(0),
             "eta, repulsion gain of Eq. (15) per reference_length of boundary (Table 1)");
    v.number("rho_0", s.rho_0, "m", above(0), "rho_0, influence radius of Eqs. (15) and (21) (Table 1)");
    v.number("lambda_long", s.lambda_long, "", above(0), "longitudinal sensitivity scaling of Eq. (13a)");
    v.number("lambda_lat", s.lambda_lat, "", above(0), "lateral sensitivity scaling of Eq. (13a)");
    v.number("d_floor", s.d_floor, "m", above(0), "smallest D_i used in Eq. (15): bounds the force");
    v.number("reference_length", s.reference_length, "m", above(0),
             "boundary length that weighs as one point of Eq. (15)");
    v.number("spacing_cap", s.spacing_cap, "m", above(0), "largest neighbour spacing counted as one surface");
    v.require(s.lambda_long >= s.lambda_lat, "lambda_long", "lambda_long >= lambda_lat");
    v.require(s.d_floor < s.rho_0, "d_floor", "d_floor < rho_0");
  }
  void validate() const { validate_fields(*this, "AnisotropicFieldParams"); }
};

/// One local minimum of D_i along the boundary order: a wall's or an object's nearest point. Where
/// D_min is not smooth (two walls of a concave corner at the same distance) Theorem 2 needs every
/// one of them, not the nearest alone (see modulated_velocity()).
template <typename S = double>
struct FieldConstraint {
  S D = std::numeric_limits<S>::infinity();  ///< D_i at the local minimum [m].
  Vec2<S> n_W = Vec2<S>::UnitX();            ///< grad D_i / |grad D_i| there.
  std::size_t index = 0;                     ///< The point's index.
};

/// The field at one position.
template <typename S = double>
struct FieldSample {
  static constexpr std::size_t kMaxConstraints = 6;
  Vec2<S> F_env_W = Vec2<S>::Zero();             ///< Eq. (15), world frame.
  Vec2<S> n_W = Vec2<S>::UnitX();                ///< Direction of F_env (see field()).
  Vec2<S> n_nearest_W = Vec2<S>::UnitX();        ///< grad D_min / |grad D_min|: (13b) at the nearest point.
  S U = S(0);                                    ///< U_rep.
  S D_min = std::numeric_limits<S>::infinity();  ///< min_i D_i (anisotropic distance) [m].
  std::size_t nearest = 0;                       ///< Index of the point achieving D_min.
  std::size_t contributors = 0;                  ///< Points with D_i < rho_0.
  /// The local minima of D_i in the point order (above neither neighbour, consecutive points
  /// nearer than spacing_cap being neighbours) with D_i < rho_0, nearest first (the nearest point
  /// among them), at most kMaxConstraints of them.
  FieldConstraint<S> constraints[kMaxConstraints];
  std::size_t n_constraints = 0;
  bool has_obstacle() const { return contributors > 0; }
};

/// Metric matrix A of Eq. (13a) for heading theta_h.
template <typename S>
Mat2<S> field_metric(const AnisotropicFieldParams<S>& p, S theta_h) {
  const Mat2<S> R = rotation(theta_h);
  const Vec2<S> d(S(1) / (p.lambda_long * p.lambda_long), S(1) / (p.lambda_lat * p.lambda_lat));
  return R * d.asDiagonal() * R.transpose();
}

/// Eq. (13a): D_i(x).
template <typename S>
S anisotropic_distance(const Mat2<S>& A, const Vec2<S>& x, const Vec2<S>& p_i) {
  const Vec2<S> d = x - p_i;
  return std::sqrt(d.dot(A * d));
}

/// grad D_i = A (x - p_i) / D_i; Eq. (13b) normalises it.
template <typename S>
Vec2<S> anisotropic_distance_gradient(const Mat2<S>& A, const Vec2<S>& x, const Vec2<S>& p_i) {
  const Vec2<S> d = x - p_i;
  const Vec2<S> Ad = A * d;
  const S D = std::sqrt(d.dot(Ad));
  return D > S(0) ? Vec2<S>(Ad / D) : Vec2<S>::Zero();
}

/// w_i of the file comment for point i of the ordered set pts[0..n): the per-point form of the
/// weights field() computes a chunk at a time (its tests use this as their reference).
template <typename S>
S point_weight(const AnisotropicFieldParams<S>& p, const Vec2<S>* pts, std::size_t n, std::size_t i) {
  const S half_cap = S(0.5) * p.spacing_cap;
  const S prev = i > 0 ? std::min(S(0.5) * (pts[i] - pts[i - 1]).norm(), half_cap) : half_cap;
  const S next = i + 1 < n ? std::min(S(0.5) * (pts[i + 1] - pts[i]).norm(), half_cap) : half_cap;
  return (prev + next) / p.reference_length;
}

/// Evaluates Eq. (15) over `pts` (ordered along the boundary, as a scan gives them) at x with
/// heading theta_h.
///
/// Two normals: n_nearest_W, the normalised gradient (13b) of D_min (at the nearest point: what
/// Theorem 2 needs on the boundary), and n_W, the direction of the aggregate repulsion F_env (smooth
/// in x, equal to the wall normal for a straight wall; where the aggregate cancels, |F_env| below
/// 1e-9 of its terms' sum as on the centre line of a corridor, n_nearest_W). The modulation blends
/// them (modulation_normal()).
///
/// The points are taken in chunks: a first pass over a chunk computes the metric distances, their
/// reciprocals and the half-segments of w_i with no branch and no loop-carried value (the compiler
/// vectorises it: the square roots and divisions, the costly part, go two or more at a time), the
/// second sums the contributions in point order. A chunk with no point within rho_0 (most of a
/// dense map scan, whose walls run on metres beyond the robot's reach) is only searched for D_min:
/// its square roots and divisions are not computed. No allocation; the chunk (2 KiB) lives on the
/// stack.
///
/// `closed`: the order wraps round (a full-circle scan), so that the last point neighbours the
/// first (when nearer than spacing_cap) for the local minima of FieldSample::constraints.
template <typename S>
FieldSample<S> field(const AnisotropicFieldParams<S>& p, const nd<Vec2<S>>& x, nd<S> theta_h,
                     const nd<Vec2<S>>* pts, std::size_t n, bool closed = false) {
  FieldSample<S> out;
  const Mat2<S> A = field_metric(p, theta_h);
  const S a00 = A(0, 0), a01 = A(0, 1), a10 = A(1, 0), a11 = A(1, 1);
  const S x0 = x.x(), x1 = x.y();
  const S inv_rho = S(1) / p.rho_0;
  const S inv_floor = S(1) / p.d_floor, d_floor = p.d_floor, eta = p.eta;
  const S rho2 = p.rho_0 * p.rho_0;
  const S half_cap = S(0.5) * p.spacing_cap, inv_ref = S(1) / p.reference_length;
  S U = S(0), Fx = S(0), Fy = S(0), magnitude_sum = S(0);
  std::size_t contributors = 0, nearest = 0;
  S D2_min = std::numeric_limits<S>::infinity();

  // the local minima of D_i^2 along the order, the smallest kMaxConstraints kept sorted
  S min2[FieldSample<S>::kMaxConstraints];
  std::size_t min_index[FieldSample<S>::kMaxConstraints], n_min = 0;
  auto keep_minimum = [&](S D2, std::size_t i) {
    std::size_t k = n_min < FieldSample<S>::kMaxConstraints ? n_min++ : n_min;
    if (k == FieldSample<S>::kMaxConstraints) {  // full: replaces the largest if smaller
      if (!(D2 < min2[k - 1])) return;
      --k;
    }
    for (; k > 0 && min2[k - 1] > D2; --k) {
      min2[k] = min2[k - 1];
      min_index[k] = min_index[k - 1];
    }
    min2[k] = D2;
    min_index[k] = i;
  };
  S prev2 = std::numeric_limits<S>::infinity();
  bool left_ok = true;  // the point is not above its predecessor (or has none)
  bool linked01 = false;
  S first2 = S(0), second2 = S(0);

  constexpr std::size_t kChunk = 32;
  S adx[kChunk], ady[kChunk], d2[kChunk], dt[kChunk], inv_dt[kChunk], u[kChunk], gains[kChunk];
  S h[kChunk + 1];  // h[k]: w_i's half-segment between points i0 + k - 1 and i0 + k, capped
  for (std::size_t i0 = 0; i0 < n; i0 += kChunk) {
    const std::size_t m = std::min(kChunk, n - i0);
    const Vec2<S>* q = pts + i0;
    S chunk_min2 = std::numeric_limits<S>::infinity();
    for (std::size_t k = 0; k < m; ++k) {  // Eq. (13a): A d and D_i^2
      const S dx = x0 - q[k].x(), dy = x1 - q[k].y();
      const S ax = a00 * dx + a01 * dy, ay = a10 * dx + a11 * dy;
      adx[k] = ax;
      ady[k] = ay;
      d2[k] = dx * ax + dy * ay;
      chunk_min2 = std::min(chunk_min2, d2[k]);
    }
    if (!(chunk_min2 < rho2)) {
      // No point of the chunk is within rho_0: none contributes, and none is a local minimum with
      // D_i < rho_0; only D_min, and a local minimum at the point before the chunk (which lies
      // below the chunk's first point, so that the link between them does not matter), remain.
      for (std::size_t k = 0; k < m; ++k) {
        const S D2 = d2[k];
        if (D2 < D2_min) {
          D2_min = D2;
          nearest = i0 + k;
        }
      }
      if (i0 == 0) {
        first2 = d2[0];
        second2 = m > 1 ? d2[1] : second2;
        linked01 = n > 1 && S(0.5) * (q[1] - q[0]).norm() < half_cap;
      } else if (i0 > (closed ? 1 : 0) && left_ok && prev2 < rho2) {
        keep_minimum(prev2, i0 - 1);
      }
      // the last point's predecessor test, as below
      const bool linked = i0 + m > 1 && S(0.5) * (pts[i0 + m - 1] - pts[i0 + m - 2]).norm() < half_cap;
      left_ok = !linked || d2[m - 1] <= (m > 1 ? d2[m - 2] : prev2);
      prev2 = d2[m - 1];
      continue;
    }
    // square roots and reciprocals through Eigen's packets (std::sqrt's errno handling would
    // keep the compiler from vectorising them)
    using Arr = Eigen::Array<S, Eigen::Dynamic, 1>;
    Eigen::Map<Arr> dist(dt, Eigen::Index(m));
    dist = Eigen::Map<const Arr>(d2, Eigen::Index(m)).sqrt();
    Eigen::Map<Arr>(inv_dt, Eigen::Index(m)) = dist.inverse();  // +inf at D = 0, see below
    // half-segments to the neighbours in boundary order (half_cap beyond the ends)
    const std::size_t k_first = i0 == 0 ? 1 : 0, k_last = i0 + m == n ? m - 1 : m;
    for (std::size_t k = k_first; k <= k_last; ++k) {
      const S ex = q[k].x() - q[k - 1].x(), ey = q[k].y() - q[k - 1].y();
      h[k] = ex * ex + ey * ey;
    }
    if (k_last >= k_first) {
      Eigen::Map<Arr> hs(h + k_first, Eigen::Index(k_last - k_first + 1));
      hs = (S(0.5) * hs.sqrt()).min(half_cap);
    }
    if (i0 == 0) h[0] = half_cap;
    if (i0 + m == n) h[m] = half_cap;
    // Eq. (15) term by term, for every point of the chunk with no branch (so that it
    // vectorises; every operand is loaded unconditionally for the same reason) ...
    for (std::size_t k = 0; k < m; ++k) {
      const S D = dt[k], inv_raw = inv_dt[k], ax = adx[k], ay = ady[k];
      const S inv_Dt = D > S(0) ? inv_raw : S(0);  // a point at x itself pushes nowhere
      const S inv_D = D > d_floor ? inv_Dt : inv_floor;
      const S a = inv_D - inv_rho;
      const S wea = (h[k] + h[k + 1]) * inv_ref * eta * a;  // w_i eta (1/D - 1/rho_0)
      const S gain = wea * inv_D * inv_D;
      gains[k] = gain;
      u[k] = S(0.5) * wea * a;
      // grad D = A d / D (at the true distance; the direction is kept when floored)
      adx[k] = gain * (inv_Dt * ax);
      ady[k] = gain * (inv_Dt * ay);
    }
    // ... then summed over the contributors (D_i < rho_0), in point order
    for (std::size_t k = 0; k < m; ++k) {
      const S D2 = d2[k];
      if (D2 < D2_min) {
        D2_min = D2;
        nearest = i0 + k;
      }
      // point i0 + k - 1 is a local minimum: above neither neighbour on its surface (a point is
      // a neighbour when it is nearer than spacing_cap, as for w_i), so that the set does not
      // depend on the direction of the order or on where it starts; a plateau's points are all kept
      const bool linked = i0 + k > 0 && h[k] < half_cap;
      if (i0 + k == 0) first2 = D2;
      if (i0 + k == 1) {
        second2 = D2;
        linked01 = linked;
      }
      if (i0 + k > (closed ? 1 : 0) && left_ok && (!linked || prev2 <= D2) && prev2 < rho2)
        keep_minimum(prev2, i0 + k - 1);
      left_ok = !linked || D2 <= prev2;
      prev2 = D2;
      if (!(D2 < rho2)) continue;
      ++contributors;
      U += u[k];
      Fx += adx[k];
      Fy += ady[k];
      magnitude_sum += gains[k];  // |grad D| >= 1 / lambda_long: scale for the cancellation test
    }
  }
  if (closed && n >= 2) {  // the last point and the first are neighbours when near
    const bool wrap = (pts[0] - pts[n - 1]).norm() < p.spacing_cap;
    if (left_ok && (!wrap || prev2 <= first2) && prev2 < rho2) keep_minimum(prev2, n - 1);
    if ((!wrap || first2 <= prev2) && (!linked01 || first2 <= second2) && first2 < rho2)
      keep_minimum(first2, 0);
  } else if (n > 0 && left_ok && prev2 < rho2) {
    keep_minimum(prev2, n - 1);  // the last point
  }
  for (std::size_t k = 0; k < n_min; ++k) {
    FieldConstraint<S>& c = out.constraints[k];
    c.D = std::sqrt(min2[k]);
    c.index = min_index[k];
    const Vec2<S> g = anisotropic_distance_gradient(A, x, pts[c.index]);
    const S gn = g.norm();
    if (gn > S(0)) c.n_W = g / gn;
  }
  out.n_constraints = n_min;
  out.F_env_W = Vec2<S>(Fx, Fy);
  out.U = U;
  out.contributors = contributors;
  out.nearest = nearest;
  out.D_min = std::sqrt(D2_min);
  if (n > 0) {
    const Vec2<S> g = anisotropic_distance_gradient(A, x, pts[out.nearest]);
    const S gn = g.norm();
    if (gn > S(0)) out.n_nearest_W = g / gn;
  }
  const S fn = out.F_env_W.norm();
  out.n_W = out.contributors > 0 && fn > S(1e-9) * magnitude_sum / p.lambda_long ? Vec2<S>(out.F_env_W / fn)
                                                                                 : out.n_nearest_W;
  return out;
}

/// Tracks the heading theta_h of the field: the direction of the commanded world-frame velocity
/// while its speed exceeds `min_speed`, else the last such direction (initially the body yaw).
template <typename S = double>
class HeadingTracker {
 public:
  explicit HeadingTracker(S min_speed = S(0.05)) : min_speed_(min_speed) {}
  void reset(S body_yaw) {
    heading_ = body_yaw;
    initialised_ = true;
  }
  S update(const Vec2<S>& v_cmd_W, S body_yaw) {
    if (!initialised_) reset(body_yaw);
    if (v_cmd_W.allFinite() && v_cmd_W.norm() > min_speed_) heading_ = std::atan2(v_cmd_W.y(), v_cmd_W.x());
    return heading_;
  }
  S heading() const { return heading_; }

 private:
  S min_speed_;
  S heading_ = S(0);
  bool initialised_ = false;
};

}  // namespace imavm
