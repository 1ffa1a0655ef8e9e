#pragma once
/// @file anftsmc.hpp
/// Adaptive nonsingular fast terminal sliding mode controller, Eqs. (54)-(59), on the generalized
/// velocity qdot = [xdot, ydot, thetadot] in world coordinates (see mecanum.hpp for the model).
///
///   e = qdot - v_ref                                                     (54)
///   s = e + int (c1 e + c2 sig(e)^rho) dt,  sig(e)^rho = |e|^rho e/|e|     (56)
///   tau_eq = C qdot + D qdot + M (vdot_ref - c1 e - c2 sig(e)^rho)        (57), re-derived
///   tau_rob = -(delta^ + eta) sat(s, Phi)                                  (58)
///   d delta^/dt = mu |s| outside the boundary layer, delta^ in [0, delta_max]
///   tau = tau_eq + tau_rob                                                 (59)
///
/// Re-derivation (the paper's (57) has +c1 e and D vdot): from Eq. (6), M edot = tau - C qdot -
/// D qdot - tau_d - M vdot_ref. With the tau above, M sdot = M (edot + c1 e + c2 sig(e)^rho) =
/// tau_rob - tau_d, which is Eq. (76) of the proof; with +c1 e the error would grow.
///
/// Exponent: Table 2's (p, q) = (6, 5) gives rho = 1.2, but the finite-time argument of Eq. (84)
/// needs rho = p/q < 1 (then dV_e/dt <= -c2 2^((1+rho)/2) V_e^((1+rho)/2) with (1+rho)/2 in (0.5, 1)
/// and Lemma 1 applies). We keep Table 2's numbers in the order the proof needs: p = 5, q = 6,
/// rho = 5/6. The integral-type surface has no singularity for any rho > 0 (no fractional power is
/// differentiated). The vector form |e|^rho e/|e| makes e^T sig(e)^rho = |e|^(1+rho) exact, as
/// (84) uses.
///
/// Adaptation is frozen inside the boundary layer |s| <= Phi (there sat() is linear and the
/// estimate would otherwise drift upwards with noise); Eq. (37): reset_integral() on entering
/// ESCAPE.
///
/// The bounded_integral stage (bounded_integral.hpp) holds each component of the integral of (56)
/// within +-integral_max; without it (integral_max = the largest value) the integral is (56)'s.

#include <cmath>

#include "imavm/param_schema.hpp"
#include "imavm/tracking/bounded_integral.hpp"
#include "imavm/tracking/mecanum.hpp"

namespace imavm {

template <typename S = double>
struct AnftsmcParams {
  S c1 = S(2.0);            ///< c1 (= alpha of Eq. (56)) (Table 2) [1/s], > 0.
  S c2 = S(1.0);            ///< c2 (= beta of Eq. (56)) (Table 2), > 0.
  int p = 5;                ///< Exponent numerator; 0 < p < q (see file comment).
  int q = 6;                ///< Exponent denominator.
  S mu = S(1.5);            ///< Adaptation rate mu (Table 2), >= 0.
  S Phi = S(0.05);          ///< Boundary layer Phi (Table 2), > 0.
  S eta = S(0.5);           ///< Switching gain eta of Eq. (58) [N], >= 0.
  S delta_max = S(50.0);    ///< Upper bound of delta^ [N], >= 0.
  S integral_max = S(0.1);  ///< Bound of each component of the integral of (56) [m/s, rad/s], > 0.

  template <class Self, class V>
  static void fields(Self& s, V& v) {
    using namespace bounds;
    v.number("c1", s.c1, "1/s", above(0), "c1 (alpha of Eq. (56)) (Table 2)");
    v.number("c2", s.c2, "", above(0), "c2 (beta of Eq. (56)) (Table 2)");
    v.number("p", s.p, "", closed(1, 99), "exponent numerator of Eq. (56)");
    v.number("q", s.q, "", closed(2, 100), "exponent denominator of Eq. (56)");
    v.number("mu", s.mu, "", at_least(0), "adaptation rate mu of Eq. (59) (Table 2)");
    v.number("Phi", s.Phi, "", above(0), "boundary layer Phi of Eq. (58) (Table 2)");
    v.number("eta", s.eta, "N", at_least(0), "switching gain eta of Eq. (58)");
    v.number("delta_max", s.delta_max, "N", at_least(0), "upper bound of delta^ of Eq. (59)");
    v.number("integral_max", s.integral_max, "m/s", above(0),
             "bound of each component of the integral of Eq. (56)", Stage::bounded_integral);
    v.require(s.p < s.q, "p", "p < q (the finite-time condition of Eq. (84))");
  }
  void validate() const { validate_fields(*this, "AnftsmcParams"); }
  S rho() const { return S(p) / S(q); }
};

/// sig(x)^rho = |x|^rho x / |x| (0 at x = 0).
template <typename Derived>
typename Derived::PlainObject sig_pow(const Eigen::MatrixBase<Derived>& x, typename Derived::Scalar rho) {
  using S = typename Derived::Scalar;
  const S n = x.norm();
  if (!(n > S(0))) return Derived::PlainObject::Zero();
  return x * (std::pow(n, rho) / n);
}

/// sat(s, Phi) of Eq. (58).
template <typename Derived>
typename Derived::PlainObject sat_layer(const Eigen::MatrixBase<Derived>& s, typename Derived::Scalar Phi) {
  using S = typename Derived::Scalar;
  const S n = s.norm();
  return n < Phi ? typename Derived::PlainObject(s / Phi) : typename Derived::PlainObject(s / n);
}

template <typename S = double>
class Anftsmc {
 public:
  Anftsmc(const AnftsmcParams<S>& p, const MecanumDynamics<S>& model) : p_(p), model_(model) {
    p_.validate();
  }

  void reset() {
    integral_.setZero();
    s_.setZero();
    delta_hat_ = S(0);
  }
  /// Eq. (37).
  void reset_integral() { integral_.setZero(); }

  /// One control step. q: pose [x, y, theta]; qdot: measured generalized velocity (W);
  /// v_ref, vdot_ref: reference and its derivative (from the TD); dt [s]. Returns tau_W.
  /// Non-finite inputs give zero torque and status non_finite_input (state untouched).
  Vec3<S> step(const Vec3<S>& q, const Vec3<S>& qdot, const Vec3<S>& v_ref, const Vec3<S>& vdot_ref, S dt,
               Status* status = nullptr) {
    if (!q.allFinite() || !qdot.allFinite() || !v_ref.allFinite() || !vdot_ref.allFinite() ||
        !std::isfinite(dt) || !(dt > S(0))) {
      if (status) *status = Status::non_finite_input;
      return Vec3<S>::Zero();
    }
    const S rho = p_.rho();
    const Vec3<S> e = qdot - v_ref;  // (54)
    const Vec3<S> nl = sig_pow(e, rho);
    const Vec3<S> w = p_.c1 * e + p_.c2 * nl;              // the integrand of (56)
    integrate_bounded(integral_, w, dt, p_.integral_max);  // [bounded_integral]
    s_ = e + integral_;                                    // (56)
    const S sn = s_.norm();
    if (sn > p_.Phi) delta_hat_ = std::min(delta_hat_ + dt * p_.mu * sn, p_.delta_max);
    const Vec3<S> tau_eq =
        model_.C(q, qdot) * qdot + model_.D(q(2)) * qdot + model_.M() * (vdot_ref - w);  // (57)
    const Vec3<S> tau_rob = -(delta_hat_ + p_.eta) * sat_layer(s_, p_.Phi);              // (58)
    if (status) *status = Status::ok;
    return tau_eq + tau_rob;  // (59)
  }

  const Vec3<S>& s() const { return s_; }
  S delta_hat() const { return delta_hat_; }
  const Vec3<S>& integral() const { return integral_; }
  const AnftsmcParams<S>& params() const { return p_; }

 private:
  AnftsmcParams<S> p_;
  MecanumDynamics<S> model_;
  Vec3<S> integral_ = Vec3<S>::Zero();
  Vec3<S> s_ = Vec3<S>::Zero();
  S delta_hat_ = S(0);
};

}  // namespace imavm
