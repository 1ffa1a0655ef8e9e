#pragma once
/// @file deadlock.hpp
/// Deadlock indices: geometric entrapment Omega (Eq. (23)), kinematic stagnation (Eqs. (24)-(25)),
/// interaction conflict (Eqs. (27)-(30)), the composite D_lock (Eq. (31)), and the escape
/// supervisor (Eq. (32) with an explicit exit rule).

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <vector>

#include "imavm/param_schema.hpp"
#include "imavm/perception/scan.hpp"

namespace imavm {

template <typename S = double>
struct DeadlockParams {
  S r_max = S(2.5);                      ///< R_max of Eq. (23) [m], > 0: obstacles beyond it do not count.
  S omega_window = S(3.14159265358979);  ///< Perception window of Eq. (23): beams within half of
                                         ///< it of the intended direction count [rad], (0, 2 pi].
  S omega_saturation = S(0.5);           ///< sigma(.) reaches 1 at (R_max - d) / R_max = this, (0, 1].
  S t_w = S(1.0);                        ///< T_w of Eq. (24) [s], > 0.
  S epsilon = S(0.01);                   ///< epsilon of Eq. (24) [m], > 0.
  S k_s = S(5.0);                        ///< k_s of Eq. (25), > 0: lambda_stag = exp(-k_s eta_motion).
  S min_intent = S(0.05);                ///< Commanded speed [m/s] below which the operator is "not asking":
                                         ///< no conflict, and stagnation is gated off.
  S d_th = S(0.5);                       ///< D_th (Table 1), in (0, 1).
  S t_trig = S(1.5);                     ///< T_trig (Table 1) [s], >= 0.
  S d_exit = S(0.25);                    ///< Leave ESCAPE only once D_lock < d_exit ... [0, d_th].
  S t_exit_hold = S(0.5);                ///< ... held for this long [s] ...
  S exit_distance = S(0.5);              ///< ... and after travelling this far from the entry point [m]
                                         ///< (Fig. 6 shows a 0.5 m retreat).
  S t_escape_max = S(8.0);               ///< ESCAPE ends after this long in any case [s], > 0.
  S t_progress = S(5.0);                 ///< Window of the net-progress index [s], > 0.
  S min_progress_path = S(1.0);          ///< Commanded path over the window below which the progress
                                         ///< index is 0 [m], > 0.
  S open_way_length = S(1.0);            ///< The progress index counts only while a return lies within
                                         ///< this far ahead of the robot's centre along the intent, ...
                                         ///< [m], >= 0 (0: always counts; way_ahead_open()) ...
  S open_way_margin = S(0.05);           ///< ... and within the footprint's half width + the safety
                                         ///< filter's d_safe + this of its line [m], >= 0, ...
  S open_way_max_stagnation = S(0.7);    ///< ... while the robot moves: lambda_stag of Eq. (25) at
                                         ///< or below this, (0, 1] (1: whether or not it moves).

  template <class Self, class V>
  static void fields(Self& s, V& v) {
    using namespace bounds;
    v.number("r_max", s.r_max, "m", above(0), "R_max of Eq. (23): obstacles beyond it do not count");
    v.number("omega_window", s.omega_window, "rad", left_open(0, 2 * pi<double>() + 1e-9),
             "perception window of Eq. (23) about the intended direction");
    v.number("omega_saturation", s.omega_saturation, "", left_open(0, 1),
             "sigma(.) of Eq. (23) reaches 1 at (R_max - d) / R_max = this");
    v.number("t_w", s.t_w, "s", above(0), "T_w of Eq. (24)");
    v.number("epsilon", s.epsilon, "m", above(0), "epsilon of Eq. (24)");
    v.number("k_s", s.k_s, "", above(0), "k_s of Eq. (25): lambda_stag = exp(-k_s eta_motion)");
    v.number("min_intent", s.min_intent, "m/s", at_least(0),
             "commanded speed below which the operator is not asking: no conflict, no stagnation");
    v.number("d_th", s.d_th, "", open(0, 1), "D_th of Eq. (32) (Table 1)");
    v.number("t_trig", s.t_trig, "s", at_least(0), "T_trig of Eq. (32) (Table 1)");
    v.number("d_exit", s.d_exit, "", closed(0, 1), "leave ESCAPE only once D_lock < d_exit ...");
    v.number("t_exit_hold", s.t_exit_hold, "s", at_least(0), "... held for this long ...");
    v.number("exit_distance", s.exit_distance, "m", at_least(0),
             "... and this far from the entry point (Fig. 6's retreat)");
    v.number("t_escape_max", s.t_escape_max, "s", above(0), "ESCAPE ends after this long in any case");
    v.number("t_progress", s.t_progress, "s", above(0), "window of the net-progress index", Stage::progress);
    v.number("min_progress_path", s.min_progress_path, "m", above(0),
             "commanded path over the window below which the progress index is 0", Stage::progress);
    v.number("open_way_length", s.open_way_length, "m", at_least(0),
             "the progress index counts only while a return lies this far ahead along the intent (0: always)",
             Stage::progress);
    v.number("open_way_margin", s.open_way_margin, "m", at_least(0),
             "... within half the width + safety.d_safe + this of its line", Stage::progress);
    v.number("open_way_max_stagnation", s.open_way_max_stagnation, "", left_open(0, 1),
             "... while lambda_stag of Eq. (25) is at or below this (1: moving or not)", Stage::progress);
    v.require(s.d_exit <= s.d_th, "d_exit", "d_exit <= d_th");
  }
  void validate() const { validate_fields(*this, "DeadlockParams"); }
};

/// sigma(.) of Eq. (23): the smoothstep 3u^2 - 2u^3 of u = clamp(x / x_sat, 0, 1): 0 at R_max, 1
/// from x_sat on (an obstacle within (1 - x_sat) R_max encloses fully), zero slope at both ends so
/// that noise near R_max and near contact is flattened.
template <typename S>
S entrapment_weight(S x, S x_sat = S(1)) {
  const S u = clamp(x / x_sat, S(0), S(1));
  return u * u * (S(3) - S(2) * u);
}

/// Eq. (23): Omega = 1/N sum_i sigma((R_max - d_i) / R_max) over the N beams of the perception
/// window: the beams within omega_window / 2 of the intended direction `heading_B` (body frame; the
/// commanded velocity's direction). The paper's "local perception window": a robot is trapped when
/// the way it is asked to go is enclosed; with all 360 degrees a U-shaped trap, whose mouth is always
/// open behind, could never score above about 0.5 and D_lock could never pass D_th = 0.5.
/// Omega -> 1 for a closed ring close around the robot, 0 for an empty scan.
template <typename S>
S entrapment_index(const ScanView<S>& scan, const DeadlockParams<S>& p, S heading_B = S(0)) {
  S sum = S(0);
  std::size_t n = 0;
  const S inv = S(1) / p.r_max;
  for_each_beam_within(scan, heading_B, S(0.5) * p.omega_window + S(1e-12), [&](std::size_t i) {
    const S d = std::min(scan.clipped(i), p.r_max);
    sum += entrapment_weight((p.r_max - d) * inv, p.omega_saturation);
    ++n;
    return true;
  });
  return n > 0 ? sum / S(n) : S(0);
}

/// Eqs. (28)-(30) of the share x of the command achieved: x_in = clamp(x, 0, 1), gamma = 1 +
/// sin(pi/2 x_in), lambda = (1 + cos(pi x_in^gamma)) / 2; 1 at x <= 0, 0 at x >= 1, monotone in
/// between. conflict_index() and the net-progress index (progress.hpp) both map through it.
template <typename S>
S conflict_of_share(S x) {
  const S x_in = clamp(x, S(0), S(1));
  const S gamma = S(1) + std::sin(pi<S>() / S(2) * x_in);
  return (S(1) + std::cos(pi<S>() * std::pow(x_in, gamma))) / S(2);
}

/// Eqs. (27)-(30): lambda_conflict from the commanded and the actual velocity (same frame).
/// x = v_cmd . v_out / |v_cmd|^2, x_in = clamp(x, 0, 1), gamma = 1 + sin(pi/2 x_in),
/// lambda = (1 + cos(pi x_in^gamma)) / 2: 1 when stuck (x_in = 0), 0 when compliant (x_in = 1),
/// monotone in between. Without intent (|v_cmd| < min_intent) there is no conflict: 0.
template <typename S>
S conflict_index(const Vec2<S>& v_cmd, const Vec2<S>& v_out, S min_intent) {
  if (!v_cmd.allFinite() || !v_out.allFinite()) return S(0);  // unusable: no conflict claimed
  const S c2 = v_cmd.squaredNorm();
  if (!(c2 > min_intent * min_intent)) return S(0);
  return conflict_of_share(v_cmd.dot(v_out) / c2);
}

/// Eq. (31).
template <typename S>
S deadlock_index(S omega, S lambda_stagnation, S lambda_conflict) {
  return omega * lambda_stagnation * lambda_conflict;
}

/// Calls f(k) for the ring indices oldest + 1, ..., oldest + count - 1 (mod size), in that order
/// (the samples after the oldest of a window), without a division per sample.
template <typename F>
void for_window(std::size_t oldest, std::size_t count, std::size_t size, F&& f) {
  if (count < 2) return;
  std::size_t k = oldest + 1 == size ? 0 : oldest + 1;
  const std::size_t n = count - 1, first = std::min(n, size - k);
  for (std::size_t i = 0; i < first; ++i) f(k + i);
  for (std::size_t i = 0; i < n - first; ++i) f(i);
}

/// Eqs. (24)-(25) over a sliding window of T_w, sampled at a fixed control period dt.
/// eta_motion = |P(t) - P(t - T_w)| / (int |v_cmd| dt + epsilon), lambda = exp(-k_s eta_motion),
/// multiplied by the intent gate g = L / (L + epsilon) with L = int |v_cmd| dt, so that a robot
/// standing still because nobody asks it to move is not "stagnating" (the paper's reading: "when
/// the operator provides continuous input but the robot displacement is minimal").
template <typename S = double>
class StagnationMonitor {
 public:
  StagnationMonitor(const DeadlockParams<S>& p, S dt)
      : k_s_(p.k_s), eps_(p.epsilon), n_(window_samples(p.t_w, dt)), pos_(n_ + 1), len_(n_ + 1) {}

  void reset() {
    count_ = 0;
    head_ = 0;
    eta_ = S(0);
    lambda_ = S(0);
  }

  /// Adds one control-period sample: position P(t) [m] and commanded path length |v_cmd| dt [m].
  S update(const Vec2<S>& P, S commanded_length) {
    if (!P.allFinite() || !std::isfinite(commanded_length)) return lambda_;
    pos_[head_] = P;
    len_[head_] = commanded_length;
    head_ = (head_ + 1) % pos_.size();
    if (count_ < pos_.size()) ++count_;
    // Oldest sample in the window: P(t - T_w); the path commanded since then: the newest count-1.
    const std::size_t oldest = (head_ + pos_.size() - count_) % pos_.size();
    S L = S(0);
    for_window(oldest, count_, pos_.size(), [&](std::size_t k) { L += len_[k]; });
    const std::size_t newest = (head_ + pos_.size() - 1) % pos_.size();
    const S disp = (pos_[newest] - pos_[oldest]).norm();
    eta_ = disp / (L + eps_);
    lambda_ = std::exp(-k_s_ * eta_) * (L / (L + eps_));
    return lambda_;
  }
  S eta_motion() const { return eta_; }
  S lambda() const { return lambda_; }

  static std::size_t window_samples(S t_w, S dt) {
    if (!(dt > S(0))) throw Error("StagnationMonitor: control period dt must be > 0");
    const auto n = static_cast<std::size_t>(std::lround(t_w / dt));
    return n < 1 ? 1 : n;
  }

 private:
  S k_s_, eps_;
  std::size_t n_;
  std::vector<Vec2<S>> pos_;
  std::vector<S> len_;
  std::size_t head_ = 0, count_ = 0;
  S eta_ = S(0), lambda_ = S(0);
};

/// Control mode of the leader (Section 3.4).
enum class Mode : int { assist = 0, escape = 1 };

/// Eq. (32) read as "D_lock > D_th continuously for T_trig" (an integral of an indicator over a
/// window of length T_trig cannot exceed T_trig, so the literal form never fires). Exit rule (the
/// paper says only "until D_lock returns to a normal level"): after at least exit_distance of travel
/// from the entry point, once D_lock < d_exit has held for t_exit_hold; or after t_escape_max.
/// Re-entry again needs a full T_trig above D_th, so the mode cannot chatter.
template <typename S = double>
class EscapeSupervisor {
 public:
  explicit EscapeSupervisor(const DeadlockParams<S>& p = {}) : p_(p) { p_.validate(); }

  void reset() {
    mode_ = Mode::assist;
    above_ = below_ = in_escape_ = S(0);
    activations_ = 0;
  }

  /// Advances by dt with the current index and position. Returns true on the step that enters
  /// ESCAPE (the moment of Eq. (37)'s integral reset).
  bool update(S d_lock, S dt, const Vec2<S>& P) {
    if (!std::isfinite(d_lock)) d_lock = S(0);
    if (mode_ == Mode::assist) {
      above_ = d_lock > p_.d_th ? above_ + dt : S(0);
      if (above_ >= p_.t_trig - S(1e-9) && d_lock > p_.d_th) {
        mode_ = Mode::escape;
        entry_ = P;
        in_escape_ = below_ = above_ = S(0);
        ++activations_;
        return true;
      }
      return false;
    }
    in_escape_ += dt;
    below_ = d_lock < p_.d_exit ? below_ + dt : S(0);
    const bool travelled = (P - entry_).norm() >= p_.exit_distance;
    if ((travelled && below_ >= p_.t_exit_hold) || in_escape_ >= p_.t_escape_max) {
      mode_ = Mode::assist;
      above_ = below_ = S(0);
    }
    return false;
  }

  /// Stays in ESCAPE although the exit rule fired (the leader's boundary following is not done).
  void resume_escape() {
    mode_ = Mode::escape;
    below_ = S(0);
  }
  /// Leaves ESCAPE now (the leader's boundary following decided it); re-entry needs T_trig again.
  void end_escape() {
    mode_ = Mode::assist;
    above_ = below_ = in_escape_ = S(0);
  }
  Mode mode() const { return mode_; }
  int activations() const { return activations_; }
  S time_above() const { return above_; }
  const Vec2<S>& entry_point() const { return entry_; }

 private:
  DeadlockParams<S> p_;
  Mode mode_ = Mode::assist;
  S above_ = S(0), below_ = S(0), in_escape_ = S(0);
  Vec2<S> entry_ = Vec2<S>::Zero();
  int activations_ = 0;
};

}  // namespace imavm
