#pragma once
/// @file disc_grid.hpp
/// A uniform grid over the bounding discs of the static obstacles: the broad phase of the LiDAR's
/// rays, the clearance metric and the split metric, so that what they cost depends on what is
/// near, not on how many obstacles the world holds. Built once (compressed rows: a cell's items are
/// one slice of one array); a query visits each disc whose cells overlap a box, once.

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <vector>

#include "imavm/common.hpp"

namespace imavm::sim {

class DiscGrid {
 public:
  using V2 = Vec2<double>;

  DiscGrid() = default;
  /// Discs (centre, radius); the cell is `cell` [m] or larger, so that the grid has at most
  /// `max_cells` cells.
  DiscGrid(const std::vector<V2>& centres, const std::vector<double>& radii, double cell = 2.0,
           std::size_t max_cells = std::size_t(1) << 22) {
    const std::size_t n = centres.size();
    stamp_.assign(n, 0);
    if (n == 0) return;
    V2 lo = centres[0], hi = centres[0];
    for (std::size_t k = 0; k < n; ++k) {
      lo = lo.cwiseMin(centres[k] - V2::Constant(radii[k]));
      hi = hi.cwiseMax(centres[k] + V2::Constant(radii[k]));
    }
    const V2 ext = (hi - lo).cwiseMax(V2::Constant(1e-6));
    cell_ = std::max(cell, std::sqrt(ext.x() * ext.y() / double(max_cells)));
    origin_ = lo;
    nx_ = std::max(1L, long(std::ceil(ext.x() / cell_)));
    ny_ = std::max(1L, long(std::ceil(ext.y() / cell_)));
    // two passes: count per cell, then fill
    std::vector<std::uint32_t> count(std::size_t(nx_ * ny_) + 1, 0);
    auto each_cell = [&](std::size_t k, auto f) {
      long x0, y0, x1, y1;
      range(centres[k] - V2::Constant(radii[k]), centres[k] + V2::Constant(radii[k]), x0, y0, x1, y1);
      for (long y = y0; y <= y1; ++y)
        for (long x = x0; x <= x1; ++x) f(std::size_t(y * nx_ + x));
    };
    for (std::size_t k = 0; k < n; ++k) each_cell(k, [&](std::size_t c) { ++count[c + 1]; });
    for (std::size_t c = 1; c < count.size(); ++c) count[c] += count[c - 1];
    start_ = count;
    items_.resize(count.back());
    for (std::size_t k = 0; k < n; ++k)
      each_cell(k, [&](std::size_t c) { items_[count[c]++] = std::uint32_t(k); });
  }

  std::size_t size() const { return stamp_.size(); }

  /// Calls f(k) once for every disc k whose cells overlap the box [lo, hi] (every disc that meets
  /// the box, and perhaps some near it).
  template <class F>
  void visit(const V2& lo, const V2& hi, F f) const {
    if (items_.empty()) return;
    if (++epoch_ == 0) {  // wrapped: clear the marks
      std::fill(stamp_.begin(), stamp_.end(), 0);
      epoch_ = 1;
    }
    long x0, y0, x1, y1;
    range(lo, hi, x0, y0, x1, y1);
    for (long y = y0; y <= y1; ++y)
      for (long x = x0; x <= x1; ++x) {
        const std::size_t c = std::size_t(y * nx_ + x);
        for (std::uint32_t i = start_[c]; i < start_[c + 1]; ++i) {
          const std::uint32_t k = items_[i];
          if (stamp_[k] == epoch_) continue;
          stamp_[k] = epoch_;
          f(std::size_t(k));
        }
      }
  }

 private:
  void range(const V2& lo, const V2& hi, long& x0, long& y0, long& x1, long& y1) const {
    auto cx = [&](double v) { return std::clamp(long(std::floor((v - origin_.x()) / cell_)), 0L, nx_ - 1); };
    auto cy = [&](double v) { return std::clamp(long(std::floor((v - origin_.y()) / cell_)), 0L, ny_ - 1); };
    x0 = cx(lo.x());
    x1 = cx(hi.x());
    y0 = cy(lo.y());
    y1 = cy(hi.y());
  }

  V2 origin_ = V2::Zero();
  double cell_ = 1.0;
  long nx_ = 0, ny_ = 0;
  std::vector<std::uint32_t> start_, items_;
  mutable std::vector<std::uint32_t> stamp_;
  mutable std::uint32_t epoch_ = 0;
};

}  // namespace imavm::sim
