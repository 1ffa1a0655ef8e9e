#pragma once
/// @file time_domain_passivity.hpp
/// The time-domain passivity approach of Ryu & Hannaford ("Time domain passivity control of haptic
/// interfaces", IEEE Trans. Robotics and Automation 18(1), 2002): a passivity observer (PO) and a
/// passivity controller (PC) on the one-port behind the master device (channel, slave, predictor),
/// per axis, at the haptic rate. imavm keeps it as the baseline its own passivity controller
/// (damping_injection.hpp) is measured against (imavm_bench_haptic).
///
/// The one-port takes the device velocity v and returns the force F it exerts on the device; the
/// energy flowing into it over a sample is -F v dt. With impedance causality the PC is a variable
/// damper in series with the force:
///   W[n]     = W[n-1] + (-F[n] v[n] + alpha[n-1] v[n-1]^2) dt        (observer, Eq. (7) of the paper)
///   alpha[n] = -W'[n] / (dt v[n]^2)  if W'[n] = W[n-1] - F[n] v[n] dt < 0, else 0   (controller)
///   F_out[n] = F[n] - alpha[n] v[n]
/// with v[n] the velocity measured at the sample (the reactive form: the PC dissipates the energy
/// the observer has already seen flow out). alpha is capped at alpha_max, what the hardware can
/// render, and does not act below v_min (where alpha would be unbounded); with either limit active,
/// or with the one-step lag between the measured velocity and the velocity over the step, the
/// observed energy can go negative: the approach is passive in the observer's books, not exactly.

#include <cmath>

#include "imavm/common.hpp"
#include "imavm/param_schema.hpp"

namespace imavm {

template <typename S = double>
struct TimeDomainPassivityParams {
  S alpha_max = S(20.0);  ///< Largest PC damping [N s/m], > 0 (what the device can render).
  S v_min = S(1e-4);      ///< Speed below which the PC does not act [m/s], > 0.

  template <class Self, class V>
  static void fields(Self& s, V& v) {
    using namespace bounds;
    v.number("alpha_max", s.alpha_max, "N s/m", above(0), "largest PC damping (what the device can render)");
    v.number("v_min", s.v_min, "m/s", above(0), "speed below which the PC does not act");
  }
  void validate() const { validate_fields(*this, "TimeDomainPassivityParams"); }
};

template <typename S = double>
class TimeDomainPassivity {
 public:
  explicit TimeDomainPassivity(const TimeDomainPassivityParams<S>& p = {}) : p_(p) { p_.validate(); }

  void reset() {
    W_.setZero();
    alpha_.setZero();
  }

  /// One sample: F the force the one-port would exert on the device [N], v the measured device
  /// velocity [m/s], dt [s]. Returns F_out = F - alpha v; alpha() gives the damping used.
  /// Non-finite inputs count as zero. Never allocates or throws.
  Vec2<S> step(const Vec2<S>& F, const Vec2<S>& v, S dt) {
    const Vec2<S> f = F.allFinite() ? F : Vec2<S>::Zero();
    const Vec2<S> u = v.allFinite() ? v : Vec2<S>::Zero();
    Vec2<S> out;
    for (int i = 0; i < 2; ++i) {
      const S W = W_(i) - f(i) * u(i) * dt;  // W'[n]: before this sample's dissipation
      S a = S(0);
      if (W < S(0) && std::abs(u(i)) > p_.v_min) a = std::min(-W / (dt * u(i) * u(i)), p_.alpha_max);
      W_(i) = W + a * u(i) * u(i) * dt;
      alpha_(i) = a;
      out(i) = f(i) - a * u(i);
    }
    return out;
  }

  /// Observed energy per axis [J] (>= 0 while the PC keeps up).
  const Vec2<S>& observed_energy() const { return W_; }
  /// The PC damping of the last sample, per axis [N s/m].
  const Vec2<S>& alpha() const { return alpha_; }

 private:
  TimeDomainPassivityParams<S> p_;
  Vec2<S> W_ = Vec2<S>::Zero();
  Vec2<S> alpha_ = Vec2<S>::Zero();
};

}  // namespace imavm
