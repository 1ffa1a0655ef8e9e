#pragma once
/// @file smith_predictor.hpp
/// Master-side Smith predictor, Eq. (45): G^(s) = F*_env(s) / f_h(s) = K / (M_m s + B_m + K),
/// discretised exactly (zero-order hold) at the haptic rate, per axis:
///   y[k+1] = a y[k] + (1 - a) K / (B_m + K) f_h[k],   a = exp(-(B_m + K) dt / M_m).
///
/// Smith structure: the force that comes back over the channel is T_RTT old. The internal model
/// predicts how the operator's own recent input changes it: the environment resists a push, so
///   F*_env[k] = F_recv[k] - (y[k] - y[k - N_rtt]),   N_rtt = round(T_RTT / dt),
/// which is F_recv when the operator holds still and leads it by the round trip when they push.
/// The model gain K follows the mode (Section 3.5.3): k_assist in ASSIST (the F_avoid channel),
/// k_escape in ESCAPE (the F_guide channel). The paper's reading sets them to K_h and k_guide of
/// Table 1 in N s/m (the only unit that makes G^ dimensionless); the defaults are 0, measured
/// (see SmithPredictorParams).
///
/// Memory: a ring of y samples covering max_rtt, allocated at construction; step() never
/// allocates.

#include <cmath>
#include <cstddef>
#include <vector>

#include "imavm/deadlock/deadlock.hpp"
#include "imavm/haptics/master_device.hpp"
#include "imavm/param_schema.hpp"

namespace imavm {

template <typename S = double>
struct SmithPredictorParams {
  /// K in ASSIST [N s/m], >= 0. Default 0 (F* = the received force), picked by
  /// imavm_bench_haptic: the model of Eq. (45) does not predict imavm's force. On force streams
  /// recorded from the simulator F* with K = K_h = 1 is 1.9 and 9.4 times farther from the slave's
  /// present force than the delayed force itself, and in the benchmark's loops it raises the mean
  /// transparency error from 0.49 N to 0.61 N (docs/equations.md, “The predictor (45)”).
  S k_assist = S(0.0);
  S k_escape = S(0.0);  ///< K in ESCAPE [N s/m], >= 0 (the paper's reading: k_guide = 0.25).
  S max_rtt = S(1.0);   ///< Longest round trip the ring covers [s], > 0.

  /// The paper's reading: K = K_h in ASSIST and k_guide in ESCAPE (Table 1, read in N s/m).
  static SmithPredictorParams paper() {
    SmithPredictorParams p;
    p.k_assist = S(1.0);
    p.k_escape = S(0.25);
    return p;
  }

  template <class Self, class V>
  static void fields(Self& s, V& v) {
    using namespace bounds;
    v.number("k_assist", s.k_assist, "N s/m", at_least(0),
             "K of Eq. (45) in ASSIST; 0 with the force_lead stage");
    v.number("k_escape", s.k_escape, "N s/m", at_least(0),
             "K of Eq. (45) in ESCAPE; 0 with the force_lead stage");
    v.number("max_rtt", s.max_rtt, "s", above(0), "longest round trip the predictor's ring covers");
  }
  void validate() const { validate_fields(*this, "SmithPredictorParams"); }
};

template <typename S = double>
class SmithPredictor {
 public:
  SmithPredictor(const SmithPredictorParams<S>& p, const MasterDeviceParams<S>& m, S dt)
      : p_(p), m_(m), dt_(dt) {
    p_.validate();
    m_.validate();
    check_positive("SmithPredictor", "dt", dt, "s");
    ring_.assign(static_cast<std::size_t>(std::ceil(p_.max_rtt / dt_)) + 2, Vec2<S>::Zero());
  }

  void reset() {
    y_.setZero();
    std::fill(ring_.begin(), ring_.end(), Vec2<S>::Zero());
    head_ = 0;
  }

  /// One haptic step. f_h: operator force [N]; F_recv: force received over the channel [N];
  /// rtt: measured round trip [s] (clamped to [0, max_rtt]). Returns F*_env.
  Vec2<S> step(const Vec2<S>& f_h, const Vec2<S>& F_recv, Mode mode, S rtt) {
    const Vec2<S> fh = f_h.allFinite() ? f_h : Vec2<S>::Zero();
    const S K = mode == Mode::escape ? p_.k_escape : p_.k_assist;
    const Vec2<S> Mv(m_.m_x, m_.m_y), Bv(m_.b_x, m_.b_y);
    for (int i = 0; i < 2; ++i) {
      const S a = std::exp(-(Bv(i) + K) * dt_ / Mv(i));
      const S g = (Bv(i) + K) > S(0) ? K / (Bv(i) + K) : S(0);
      y_(i) = a * y_(i) + (S(1) - a) * g * fh(i);
    }
    ring_[head_] = y_;
    const S r = std::isfinite(rtt) ? clamp(rtt, S(0), p_.max_rtt) : p_.max_rtt;
    const std::size_t lag =
        std::min<std::size_t>(static_cast<std::size_t>(std::lround(r / dt_)), ring_.size() - 1);
    const Vec2<S>& y_then = ring_[(head_ + ring_.size() - lag) % ring_.size()];
    head_ = (head_ + 1) % ring_.size();
    const Vec2<S> Fr = F_recv.allFinite() ? F_recv : Vec2<S>::Zero();
    return Fr - (y_ - y_then);
  }

  /// Model output y = G^ f_h (before the Smith correction).
  const Vec2<S>& model_output() const { return y_; }

 private:
  SmithPredictorParams<S> p_;
  MasterDeviceParams<S> m_;
  S dt_;
  Vec2<S> y_ = Vec2<S>::Zero();
  std::vector<Vec2<S>> ring_;
  std::size_t head_ = 0;
};

}  // namespace imavm
