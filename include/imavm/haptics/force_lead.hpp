#pragma once
/// @file force_lead.hpp
/// The master's model of the slave's output filter (docs/equations.md, “The master leads the received
/// force”): the received force led along Eq. (43) by the age of the sample, before the Smith predictor of Eq.
/// (45).
///
/// The force that arrives is F_final of Eqs. (43)-(44) at a control step some time h ago; with it the
/// slave sends the target u that step's low-pass was converging to (Eq. (43)'s input, F_avoid +
/// F_guide). The slave's filter is the one piece of the remote dynamics the master knows exactly:
/// n = floor(h / Delta) control steps later, with the target held, the slave renders
///   F_lead = F_recv + (1 - (1 - lambda)^n) s (u_bar - F_recv),   saturated at F_max (Eq. (44)),
/// where
///   - h = share (T_RTT / 2 + the time since the sample arrived): the backward leg of a symmetric
///     channel plus the hold (the master cannot measure one leg alone);
///   - u_bar = (1 - beta) u_bar + beta u at each arrival: the targets smoothed (a target that jumps
///     from one control step to the next is as likely to jump back);
///   - s = d^2 / (d^2 + c sigma^2) per axis, d = u_bar - F_recv, sigma^2 = the smoothed half squared
///     step of u between arrivals: a Wiener-type shrink, so that a gap no larger than the target's
///     own noise is not led (a target that trends is).
/// F_lead stays on the segment from F_recv to u_bar (before saturation): the lead cannot overshoot
/// the force the slave is heading for. share = 0 or an unknown target: F_lead = F_recv.
///
/// No allocation; step() never throws.

#include <cmath>

#include "imavm/common.hpp"
#include "imavm/param_schema.hpp"

namespace imavm {

template <typename S = double>
struct ForceLeadParams {
  /// Share of the sample's estimated age h the force is led by, in [0, 1]; 0: no lead.
  S share = S(1.0);
  /// beta: weight of a new target in u_bar, in (0, 1]; 1: the last target. 0.6, chosen on the
  /// tuning streams of imavm_bench_haptic (“The master leads the received force”).
  S target_smoothing = S(0.6);
  /// c: weight of the target's noise against the gap, >= 0; 0: no shrink. 1 (“The master leads the received
  /// force”).
  S noise_weight = S(1.0);
  /// mu: weight of a new step in sigma^2, in (0, 1] (about 1 / mu arrivals of memory).
  S noise_smoothing = S(0.1);
  S lambda = S(0.3);   ///< The slave's lambda of Eq. (43) per control step, in [0, 1].
  S period = S(0.05);  ///< The slave's control period Delta [s], > 0.
  S F_max = S(2.0);    ///< The slave's F_max of Eq. (44) [N], > 0.

  template <class Self, class V>
  static void fields(Self& s, V& v) {
    using namespace bounds;
    v.number("share", s.share, "", closed(0, 1),
             "share of the sample's estimated age the force is led by (0: no lead)", Stage::force_lead);
    v.number("target_smoothing", s.target_smoothing, "", left_open(0, 1),
             "beta: weight of a new target in u_bar", Stage::force_lead);
    v.number("noise_weight", s.noise_weight, "", at_least(0),
             "c: weight of the target's noise against the gap (0: no shrink)", Stage::force_lead);
    v.number("noise_smoothing", s.noise_smoothing, "", left_open(0, 1), "mu: weight of a new step in sigma^2",
             Stage::force_lead);
    v.internal("lambda", s.lambda, "", closed(0, 1), "the slave's lambda of Eq. (43), from haptic.lambda");
    v.internal("period", s.period, "s", above(0), "the slave's control period, from rates.control");
    v.internal("F_max", s.F_max, "N", above(0), "the slave's F_max of Eq. (44), from haptic.F_max");
  }
  void validate() const { validate_fields(*this, "ForceLeadParams"); }
};

template <typename S = double>
class ForceLead {
 public:
  explicit ForceLead(const ForceLeadParams<S>& p = {})
      : p_((p.validate(), p)), log_keep_(p.lambda < S(1) ? std::log1p(-p.lambda) : S(0)) {}

  void reset() { have_ = false; }

  /// Takes in the target u sent with a feedback sample that arrived this tick (not finite: the
  /// slave sent none; the lead is off until one comes).
  void arrive(const Vec2<S>& u) {
    if (!u.allFinite()) {
      have_ = false;
      return;
    }
    if (!have_) {
      u_bar_ = u;
      var_.setZero();
    } else {
      var_ = (S(1) - p_.noise_smoothing) * var_ +
             p_.noise_smoothing * S(0.5) * (u - u_prev_).cwiseProduct(u - u_prev_);
      u_bar_ = (S(1) - p_.target_smoothing) * u_bar_ + p_.target_smoothing * u;
    }
    u_prev_ = u;
    have_ = true;
  }

  /// F_lead for the received force F_recv [N], the round trip rtt [s] and the time since the
  /// sample arrived [s].
  Vec2<S> step(const Vec2<S>& F_recv, S rtt, S since) const {
    if (!have_ || !F_recv.allFinite()) return F_recv;
    const S T = std::isfinite(rtt) && rtt > S(0) ? rtt : S(0);
    const S h = p_.share * (S(0.5) * T + (std::isfinite(since) && since > S(0) ? since : S(0)));
    // the slave's force is held between its control steps: n whole steps have passed
    const S n = std::floor(h / p_.period + S(1e-6));
    if (!(n > S(0)) || !(p_.lambda > S(0))) return F_recv;
    const S moved = p_.lambda < S(1) ? -std::expm1(n * log_keep_) : S(1);
    const Vec2<S> d = u_bar_ - F_recv;
    Vec2<S> s;
    for (int i = 0; i < 2; ++i) {
      const S d2 = d(i) * d(i), noise = p_.noise_weight * var_(i);
      s(i) = d2 + noise > S(0) ? d2 / (d2 + noise) : S(0);
    }
    return saturate_norm(Vec2<S>(F_recv + moved * s.cwiseProduct(d)), p_.F_max);
  }

  /// u_bar, the smoothed target (valid after an arrival with a finite target).
  const Vec2<S>& target() const { return u_bar_; }
  const ForceLeadParams<S>& params() const { return p_; }

 private:
  ForceLeadParams<S> p_;
  S log_keep_;  // ln(1 - lambda), once (lambda < 1)
  Vec2<S> u_bar_ = Vec2<S>::Zero(), u_prev_ = Vec2<S>::Zero(), var_ = Vec2<S>::Zero();
  bool have_ = false;
};

}  // namespace imavm
