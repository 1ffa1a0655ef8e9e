#pragma once
/// @file occupancy_map.hpp
/// A site's map as ROS map_server writes it: a YAML file (image, resolution, origin, negate,
/// occupied_thresh, free_thresh, mode) beside a PGM or PNG image. The occupied cells become the
/// world's obstacles, merged into as few boxes as cover them exactly (each row's runs of occupied
/// cells, stacked while the rows above repeat them), so physics, the LiDAR, the metrics and the
/// renderer see a map as they see any obstacle.
///
/// Cells map_server calls unknown (between free_thresh and occupied_thresh) are occupied here: a
/// robot never drives where the map does not say it is free.

#include <cstdint>
#include <string>
#include <vector>

#include "imavm_sim/scenario.hpp"
#include "imavm_sim/yaml_reader.hpp"

namespace imavm::sim {

/// The largest image a map may be: 4096 x 4096 cells (205 x 205 m at 0.05 m), 16 Mi cells.
constexpr long kMaxMapCells = 4096L * 4096L;
/// The largest image file read [bytes].
constexpr long kMaxMapImageBytes = 64L << 20;

struct OccupancyMap {
  std::string yaml_file, image_file;
  double resolution = 0.05;            ///< cell side [m]
  V2 origin = V2::Zero();              ///< the lower-left cell's lower-left corner (W) [m]
  double origin_yaw = 0.0;             ///< the map's rotation about that corner [rad]
  bool negate = false;                 ///< white is occupied
  double occupied_thresh = 0.65;       ///< occupancy above: occupied
  double free_thresh = 0.196;          ///< occupancy below: free
  long width = 0, height = 0;          ///< cells
  std::vector<std::uint8_t> occupied;  ///< row-major, row 0 the bottom row (y = origin.y); 1: occupied

  bool occupied_cell(long col, long row) const { return occupied[std::size_t(row * width + col)] != 0; }
  /// The cell that holds world point p, or false when p is off the map.
  bool cell_of(const V2& p, long& col, long& row) const;
  /// Whether every cell within r of world point p lies on the map and is free.
  bool free_within(const V2& p, double r) const;
  /// The world point at fractions (u, v) of the map's width and height.
  V2 point_at(double u, double v) const;
  /// The occupied cells as boxes that cover them exactly, in the world frame.
  std::vector<Obstacle> boxes() const;
};

/// Reads the map_server map `yaml_path` (the image path relative to it). Every problem is an
/// InputError naming the file and the key: a missing or unreadable image, a resolution or a
/// threshold out of range, an image over kMaxMapCells or kMaxMapImageBytes, an unknown key or mode.
/// `r`, `at` and `key` name where the map was referred to (a scenario's world.map, a campaign
/// family's map).
OccupancyMap read_occupancy_map(const std::string& yaml_path, const Reader& r, const YAML::Node& at,
                                const std::string& key = "world.map");

}  // namespace imavm::sim
