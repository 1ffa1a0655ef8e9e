#pragma once
/// @file shortest_path.hpp
/// The yardstick of a run: the shortest path a robot of the formation could take from the leader's
/// start to the goal, among the world's obstacles. A grid of `cell` metres over the box of start and
/// goal grown by `margin`; a cell is blocked when its centre lies within `radius` of an obstacle (the
/// obstacles inflated by the robot's half width: single file, the narrowest way a robot fits);
/// 8-connected A*, then the path pulled tight along lines of sight between its cells. The length is
/// within a few per cent above the true shortest path among the inflated obstacles, and no path is
/// found where none exists at the grid's resolution.

#include <limits>
#include <vector>

#include "imavm_sim/scenario.hpp"

namespace imavm::sim {

struct ShortestPathParams {
  double radius = 0.2;   ///< the obstacles grow by this [m] (the robot's half width)
  double cell = 0.05;    ///< grid cell [m]; larger when the box would exceed max_cells
  double margin = 10.0;  ///< the search box is start and goal's, grown by this [m]
  long max_cells = 4L << 20;
};

struct ShortestPath {
  bool found = false;
  double length_m = std::numeric_limits<double>::infinity();  ///< +inf when not found
  std::vector<V2> points;                                     ///< start .. goal, pulled tight
};

ShortestPath shortest_path(const std::vector<Obstacle>& obstacles, const V2& start, const V2& goal,
                           const ShortestPathParams& p = {});

}  // namespace imavm::sim
