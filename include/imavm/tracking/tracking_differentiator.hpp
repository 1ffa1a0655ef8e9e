#pragma once
/// @file tracking_differentiator.hpp
/// Han's second-order fastest tracking differentiator (TD), used to obtain a smooth v_safe and its
/// derivative for Eq. (57) without differentiating the 20 Hz reference numerically:
///   x1[k+1] = x1 + h x2,  x2[k+1] = x2 + h fhan(x1 - v, x2, r, h0).
/// x1 tracks v as fast as the acceleration bound r allows, x2 estimates dv/dt. Applied per axis.

#include <cmath>

#include "imavm/common.hpp"
#include "imavm/param_schema.hpp"

namespace imavm {

template <typename S = double>
struct TrackingDifferentiatorParams {
  S r = S(40.0);   ///< Speed factor: the largest |d x2/dt| [units/s^2], > 0. Fast enough that the
                   ///< velocity loop follows a 20 Hz reference within about a period (the safety
                   ///< filter assumes it; at 4 a reversal of 1.4 m/s took 1.2 s and 0.6 m).
  S h0 = S(0.01);  ///< Filter factor [s], >= the step h; larger smooths more. > 0.

  template <class Self, class V>
  static void fields(Self& s, V& v) {
    using namespace bounds;
    v.number("r", s.r, "m/s^2", above(0),
             "speed factor: the largest |d x2/dt| of the tracking differentiator");
    v.number("h0", s.h0, "s", above(0), "filter factor, >= the step; larger smooths more");
  }
  void validate() const { validate_fields(*this, "TrackingDifferentiatorParams"); }
};

/// Han's time-optimal synthesis function fhan(x1, x2, r, h).
template <typename S>
S fhan(S x1, S x2, S r, S h) {
  const S d = r * h;
  const S d0 = h * d;
  const S y = x1 + h * x2;
  const S a0 = std::sqrt(d * d + S(8) * r * std::abs(y));
  const S a = std::abs(y) > d0 ? x2 + (a0 - d) / S(2) * sgn(y) : x2 + y / h;
  return std::abs(a) > d ? -r * sgn(a) : -r * a / d;
}

template <int N, typename S = double>
class TrackingDifferentiator {
 public:
  using Vec = Eigen::Matrix<S, N, 1>;
  TrackingDifferentiator(const TrackingDifferentiatorParams<S>& p, S h) : p_(p), h_(h) {
    p_.validate();
    check_positive("TrackingDifferentiator", "h", h, "s");
    if (p_.h0 < h_) p_.h0 = h_;
  }
  void reset(const Vec& x1 = Vec::Zero()) {
    x1_ = x1;
    x2_.setZero();
  }
  /// One step towards the reference v. Non-finite references are ignored (state held).
  void update(const Vec& v) {
    if (!v.allFinite()) return;
    for (int i = 0; i < N; ++i) {
      const S x1 = x1_(i), x2 = x2_(i);
      x1_(i) = x1 + h_ * x2;
      x2_(i) = x2 + h_ * fhan(x1 - v(i), x2, p_.r, p_.h0);
    }
  }
  const Vec& value() const { return x1_; }
  const Vec& derivative() const { return x2_; }

 private:
  TrackingDifferentiatorParams<S> p_;
  S h_;
  Vec x1_ = Vec::Zero();
  Vec x2_ = Vec::Zero();
};

}  // namespace imavm
