#pragma once
/// @file common.hpp
/// Small numeric helpers shared by the modules: fixed-size Eigen aliases, saturations, finite checks,
/// angle wrapping and the range checks the Params::validate() functions use.

#include <Eigen/Core>
#include <cmath>
#include <limits>
#include <sstream>
#include <string>

#include "imavm/error.hpp"

namespace imavm {

template <typename S>
using Vec2 = Eigen::Matrix<S, 2, 1>;
template <typename S>
using Vec3 = Eigen::Matrix<S, 3, 1>;
template <typename S>
using Vec4 = Eigen::Matrix<S, 4, 1>;
template <typename S>
using Mat2 = Eigen::Matrix<S, 2, 2>;
template <typename S>
using Mat3 = Eigen::Matrix<S, 3, 3>;

/// Planar pose in the world frame W: position [m] and yaw [rad].
template <typename S>
struct Pose2 {
  Vec2<S> p_W = Vec2<S>::Zero();
  S theta = S(0);
};

/// An obstacle point that moves (world frame): where it is and its velocity, as the obstacle
/// tracker estimates them (perception/obstacle_tracker.hpp).
template <typename S>
struct MovingPoint {
  Vec2<S> p = Vec2<S>::Zero();      ///< [m]
  Vec2<S> v = Vec2<S>::Zero();      ///< [m/s]
  Mat2<S> v_cov = Mat2<S>::Zero();  ///< The velocity's covariance [m^2/s^2] (zero: known exactly).
};

/// Blocks template argument deduction (so that Vec2<S> parameters accept Eigen expressions such
/// as Vec2d::Zero() when S is deduced from another argument).
template <typename T>
struct non_deduced {
  using type = T;
};
template <typename T>
using nd = typename non_deduced<T>::type;

template <typename S>
constexpr S pi() {
  return S(3.14159265358979323846264338327950288);
}

/// Wraps an angle to [-pi, pi). An angle already in range is returned as it is; within a few
/// turns it is wrapped by adding whole turns (no fmod: this runs per beam in the control loops).
template <typename S>
S wrap_angle(S a) {
  const S two_pi = S(2) * pi<S>();
  if (a >= -pi<S>() && a < pi<S>()) return a;
  if (std::abs(a) < S(8) * two_pi) {
    while (a >= pi<S>()) a -= two_pi;
    while (a < -pi<S>()) a += two_pi;
    return a;
  }
  if (!std::isfinite(a)) return a - a;  // NaN for NaN and +-inf
  a = std::fmod(a + pi<S>(), two_pi);
  if (a < S(0)) a += two_pi;
  a -= pi<S>();
  return a < pi<S>() ? a : -pi<S>();
}

template <typename S>
constexpr S clamp(S x, S lo, S hi) {
  return x < lo ? lo : (x > hi ? hi : x);
}

/// sqrt(x2) <= g, bit for bit as written so, with the square root taken only where x2 lies within
/// round-off of g^2 (elsewhere the comparison of the squares decides it).
template <typename S>
bool norm_at_most(S x2, S g) {
  const S g2 = g * g, tol = S(8) * std::numeric_limits<S>::epsilon() * g2;
  if (x2 < g2 - tol) return true;
  if (x2 > g2 + tol) return false;
  return std::sqrt(x2) <= g;
}

template <typename S>
constexpr S sgn(S x) {
  return S((S(0) < x) - (x < S(0)));
}

/// True when every coefficient of an Eigen expression is finite.
template <typename Derived>
bool all_finite(const Eigen::MatrixBase<Derived>& m) {
  return m.allFinite();
}
template <typename S>
bool all_finite(S x) {
  return std::isfinite(x);
}

/// Saturation that keeps the direction: v if |v| <= limit, else limit v/|v| (Eq. (44)).
template <typename Derived>
typename Derived::PlainObject saturate_norm(const Eigen::MatrixBase<Derived>& v,
                                            typename Derived::Scalar limit) {
  using S = typename Derived::Scalar;
  const S n = v.norm();
  if (n <= limit || n <= S(0)) return v;
  return v * (limit / n);
}

/// Rotation R(theta) of Eq. (2), planar part: body frame B to world frame W.
template <typename S>
Mat2<S> rotation(S theta) {
  const S c = std::cos(theta), s = std::sin(theta);
  Mat2<S> R;
  R << c, -s, s, c;
  return R;
}

/// The 2-D cross product (a x b) . e_z.
template <typename S>
S cross2(const Vec2<S>& a, const Vec2<S>& b) {
  return a.x() * b.y() - a.y() * b.x();
}

namespace detail {
template <typename T>
std::string to_str(const T& v) {
  std::ostringstream os;
  os << v;
  return os.str();
}
}  // namespace detail

/// Validation helpers: throw imavm::Error naming the field, its value and the allowed range.
/// `lo_open`/`hi_open` choose open or closed ends; use +-infinity for an unbounded side.
template <typename S>
void check_range(const char* owner, const char* field, S value, S lo, S hi, bool lo_open, bool hi_open,
                 const char* unit = "") {
  const bool ok = std::isfinite(static_cast<double>(value)) && (lo_open ? value > lo : value >= lo) &&
                  (hi_open ? value < hi : value <= hi);
  if (!ok) {
    std::ostringstream os;
    os << owner << '.' << field << " = " << value << " is out of range: allowed " << (lo_open ? '(' : '[')
       << lo << ", " << hi << (hi_open ? ')' : ']');
    if (unit[0] != '\0') os << ' ' << unit;
    throw Error(os.str());
  }
}
template <typename S>
void check_positive(const char* owner, const char* field, S value, const char* unit = "") {
  check_range<S>(owner, field, value, S(0), std::numeric_limits<S>::infinity(), true, true, unit);
}
template <typename S>
void check_non_negative(const char* owner, const char* field, S value, const char* unit = "") {
  check_range<S>(owner, field, value, S(0), std::numeric_limits<S>::infinity(), false, true, unit);
}
template <typename S>
void check_unit_interval(const char* owner, const char* field, S value) {
  check_range<S>(owner, field, value, S(0), S(1), false, false);
}

}  // namespace imavm
