#pragma once
/// @file progress.hpp
/// The progress stage (docs/stages.md): the leader's net-progress index, which joins D_lock of
/// Eq. (31) when it is larger, unless the way ahead is open (way_ahead_open, free_flux.hpp). It
/// catches a leader that chatters in place against an obstacle, which the stagnation index of
/// Eqs. (24)-(25) reads as motion. What it buys, measured by leaving it out on held-out worlds:
/// docs/stages.md (without it the standard campaign loses about a fifth of its goals).
/// Its parameters are DeadlockParams' t_progress and min_progress_path (`deadlock.*`).

#include <cstddef>
#include <vector>

#include "imavm/deadlock/deadlock.hpp"

namespace imavm {

/// Net-progress index (an addition to Eqs. (24)-(30), see docs/equations.md, “Deadlocks the one-second
/// indices miss”): over a window of t_progress, the share of the commanded motion the leader achieved on net,
///   x = (P(t) - P(t - T_p)) . c / |c|^2,  c = sum of v_cmd dt over the window,
/// mapped through the conflict function of Eqs. (28)-(30) (conflict_of_share): lambda_progress = 1 when no
/// net progress was made along the mean commanded direction (x <= 0), 0 when all of it was (x >= 1). Below
/// min_progress_path of commanded path it is 0 (nobody asked for much). Eqs. (24)-(30) see one
/// second; a leader that chatters against a wall moves on each step, so they spike and fall, while
/// its net progress over seconds stays near zero.
template <typename S = double>
class ProgressMonitor {
 public:
  ProgressMonitor(const DeadlockParams<S>& p, S dt)
      : min_path_(p.min_progress_path),
        pos_(StagnationMonitor<S>::window_samples(p.t_progress, dt) + 1),
        cmd_(pos_.size()),
        len_(pos_.size()) {}

  void reset() {
    count_ = head_ = 0;
    lambda_ = S(0);
  }

  /// Adds one control period: position P(t) and the commanded displacement v_cmd dt.
  S update(const Vec2<S>& P, const Vec2<S>& commanded) {
    if (!P.allFinite() || !commanded.allFinite()) return lambda_;
    pos_[head_] = P;
    cmd_[head_] = commanded;
    len_[head_] = commanded.norm();
    head_ = (head_ + 1) % pos_.size();
    if (count_ < pos_.size()) ++count_;
    const std::size_t oldest = (head_ + pos_.size() - count_) % pos_.size();
    const std::size_t newest = (head_ + pos_.size() - 1) % pos_.size();
    Vec2<S> c = Vec2<S>::Zero();
    S L = S(0);
    for_window(oldest, count_, pos_.size(), [&](std::size_t k) {
      c += cmd_[k];
      L += len_[k];
    });
    if (!(L >= min_path_) || !(c.squaredNorm() > S(0))) {
      lambda_ = S(0);
      return lambda_;
    }
    lambda_ = conflict_of_share((pos_[newest] - pos_[oldest]).dot(c) / c.squaredNorm());
    return lambda_;
  }
  S lambda() const { return lambda_; }

 private:
  S min_path_;
  std::vector<Vec2<S>> pos_, cmd_;
  std::vector<S> len_;  ///< |cmd_|
  std::size_t head_ = 0, count_ = 0;
  S lambda_ = S(0);
};

}  // namespace imavm
