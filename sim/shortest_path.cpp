#include "imavm_sim/shortest_path.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <queue>

namespace imavm::sim {

namespace {

struct Grid {
  V2 lo;
  double cell;
  long nx, ny;
  std::vector<std::uint8_t> blocked;

  bool inside(long x, long y) const { return x >= 0 && y >= 0 && x < nx && y < ny; }
  bool free(long x, long y) const { return inside(x, y) && !blocked[std::size_t(y * nx + x)]; }
  V2 centre(long x, long y) const { return lo + cell * V2(double(x) + 0.5, double(y) + 0.5); }
  bool cell_of(const V2& p, long& x, long& y) const {
    x = long(std::floor((p.x() - lo.x()) / cell));
    y = long(std::floor((p.y() - lo.y()) / cell));
    return inside(x, y);
  }
  /// Every point of the segment a-b, sampled at a quarter cell, lies in a free cell.
  bool line_of_sight(const V2& a, const V2& b) const {
    const double len = (b - a).norm();
    const long steps = std::max(1L, long(std::ceil(len / (0.25 * cell))));
    for (long k = 0; k <= steps; ++k) {
      long x, y;
      if (!cell_of(a + (b - a) * (double(k) / double(steps)), x, y) || !free(x, y)) return false;
    }
    return true;
  }
};

/// The obstacle as the planner blocks it: walls as the boxes the physics builds of them.
template <class F>
void each_shape(const Obstacle& o, F f) {
  if (o.type != Obstacle::Type::wall) {
    f(o);
    return;
  }
  for (const Box2& w : wall_boxes(o)) {
    Obstacle b;
    b.type = Obstacle::Type::box;
    b.center = w.center;
    b.size = w.size;
    b.yaw = w.yaw;
    f(b);
  }
}

}  // namespace

ShortestPath shortest_path(const std::vector<Obstacle>& obstacles, const V2& start, const V2& goal,
                           const ShortestPathParams& p) {
  ShortestPath out;
  if (!start.allFinite() || !goal.allFinite()) return out;
  Grid g;
  g.lo = start.cwiseMin(goal) - V2::Constant(p.margin);
  const V2 ext = start.cwiseMax(goal) + V2::Constant(p.margin) - g.lo;
  g.cell = std::max(p.cell, std::sqrt(ext.x() * ext.y() / double(p.max_cells)));
  g.nx = long(std::ceil(ext.x() / g.cell));
  g.ny = long(std::ceil(ext.y() / g.cell));
  g.blocked.assign(std::size_t(g.nx * g.ny), 0);
  for (const Obstacle& o : obstacles)
    each_shape(o, [&](const Obstacle& s) {
      const double bound = (s.type == Obstacle::Type::cylinder ? s.radius : 0.5 * s.size.norm()) + p.radius;
      long x0, y0, x1, y1;
      g.cell_of(s.center - V2::Constant(bound), x0, y0);
      g.cell_of(s.center + V2::Constant(bound), x1, y1);
      x0 = std::max(x0, 0L), y0 = std::max(y0, 0L);
      x1 = std::min(x1, g.nx - 1), y1 = std::min(y1, g.ny - 1);
      for (long y = y0; y <= y1; ++y)
        for (long x = x0; x <= x1; ++x)
          if (obstacle_distance(s, g.centre(x, y)) < p.radius) g.blocked[std::size_t(y * g.nx + x)] = 1;
    });
  long sx, sy, gx, gy;
  if (!g.cell_of(start, sx, sy) || !g.cell_of(goal, gx, gy) || !g.free(sx, sy) || !g.free(gx, gy)) return out;

  // A*, 8-connected; a diagonal step needs both cells beside it free (no corner is cut)
  const std::size_t n = g.blocked.size();
  std::vector<double> cost(n, std::numeric_limits<double>::infinity());
  std::vector<std::int64_t> from(n, -1);
  auto h = [&](long x, long y) {
    const double dx = double(std::abs(x - gx)), dy = double(std::abs(y - gy));
    return g.cell * (std::max(dx, dy) + (std::sqrt(2.0) - 1.0) * std::min(dx, dy));
  };
  using Item = std::pair<double, std::int64_t>;
  std::priority_queue<Item, std::vector<Item>, std::greater<Item>> open;
  const std::int64_t s0 = sy * g.nx + sx, goal_id = gy * g.nx + gx;
  cost[std::size_t(s0)] = 0.0;
  open.push({h(sx, sy), s0});
  while (!open.empty()) {
    const auto [f, id] = open.top();
    open.pop();
    if (id == goal_id) break;
    const long x = long(id % g.nx), y = long(id / g.nx);
    const double c = cost[std::size_t(id)];
    if (f > c + h(x, y) + 1e-9) continue;  // a stale entry
    for (int dy = -1; dy <= 1; ++dy)
      for (int dx = -1; dx <= 1; ++dx) {
        if (!dx && !dy) continue;
        const long ux = x + dx, uy = y + dy;
        if (!g.free(ux, uy) || (dx && dy && (!g.free(x + dx, y) || !g.free(x, y + dy)))) continue;
        const double nc = c + g.cell * (dx && dy ? std::sqrt(2.0) : 1.0);
        const std::int64_t uid = uy * g.nx + ux;
        if (nc < cost[std::size_t(uid)]) {
          cost[std::size_t(uid)] = nc;
          from[std::size_t(uid)] = id;
          open.push({nc + h(ux, uy), uid});
        }
      }
  }
  if (!std::isfinite(cost[std::size_t(goal_id)])) return out;
  std::vector<V2> cells;
  for (std::int64_t id = goal_id; id >= 0; id = from[std::size_t(id)])
    cells.push_back(g.centre(long(id % g.nx), long(id / g.nx)));
  std::reverse(cells.begin(), cells.end());
  cells.front() = start;
  cells.back() = goal;
  // pulled tight: from each kept point, on to the last point still in its line of sight
  out.points.push_back(start);
  std::size_t anchor = 0;
  for (std::size_t k = 1; k < cells.size(); ++k) {
    if (k + 1 < cells.size() && g.line_of_sight(cells[anchor], cells[k + 1])) continue;
    out.points.push_back(cells[k]);
    anchor = k;
  }
  out.found = true;
  out.length_m = 0.0;
  for (std::size_t k = 1; k < out.points.size(); ++k)
    out.length_m += (out.points[k] - out.points[k - 1]).norm();
  return out;
}

}  // namespace imavm::sim
