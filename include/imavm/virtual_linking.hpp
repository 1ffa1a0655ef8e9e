#pragma once
/// @file virtual_linking.hpp
/// Virtual linking, Eq. (14): neighbouring obstacle points closer than W_safe are joined by
/// virtual points every delta_res, so that gaps the robot cannot pass are closed
/// (P_aug = P_obs U P_virt).
///
/// "Adjacent" means consecutive in scan order (consecutive returns, whatever number of
/// no-return beams lies between them), and the last point neighbours the first when the scan is a
/// full circle.

#include <cmath>
#include <cstddef>

#include "imavm/scan.hpp"

namespace imavm {

template <typename S = double>
struct VirtualLinkingParams {
  S w_safe = S(0.8);      ///< W_safe [m]: gaps narrower than this are closed. > 0. Choose it above
                          ///< the chassis diameter plus a margin.
  S delta_res = S(0.05);  ///< delta_res [m]: spacing of the virtual points, in (0, w_safe].

  void validate() const {
    const char* o = "VirtualLinkingParams";
    check_positive(o, "w_safe", w_safe, "m");
    check_range(o, "delta_res", delta_res, S(0), w_safe, true, false, "m");
  }
};

/// Eq. (14). Writes P_aug (the original points, each followed by the virtual points towards its
/// successor) to `out` and returns Status::truncated if `out` filled up. N_step = ceil(d /
/// delta_res) sub-intervals; the k = N_step point is p_{j+1} itself and is not duplicated.
template <typename S>
Status link_points(const PointBuffer<S>& in, bool wrap, const VirtualLinkingParams<S>& p,
                   PointBuffer<S>& out) {
  out.clear();
  const std::size_t n = in.size();
  for (std::size_t j = 0; j < n; ++j) {
    const Vec2<S>& a = in[j];
    if (!out.push(a)) return Status::truncated;
    const bool has_next = (j + 1 < n) || (wrap && n > 2);
    if (!has_next) continue;
    const Vec2<S>& b = in[(j + 1) % n];
    const Vec2<S> d = b - a;
    const S len2 = d.squaredNorm();
    if (!(len2 < p.w_safe * p.w_safe) || !(len2 > p.delta_res * p.delta_res)) continue;
    const S len = std::sqrt(len2);
    const int n_step = static_cast<int>(std::ceil(len / p.delta_res));
    for (int k = 1; k < n_step; ++k) {
      if (!out.push(a + (S(k) / S(n_step)) * d)) return Status::truncated;
    }
  }
  return Status::ok;
}

}  // namespace imavm
