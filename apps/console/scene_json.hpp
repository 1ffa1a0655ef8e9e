#pragma once
/// @file scene_json.hpp
/// The scene a console draws, as the JSON of /api/scene: what does not change during a run (the
/// obstacles at rest and the map's boxes, the moving obstacles' shapes, the robots' footprint and
/// wheels from the URDF, the start, the goal) and the names of the log's columns that do.

#include <string>

#include "imavm_sim/robot_model.hpp"
#include "imavm_sim/scenario.hpp"

namespace imavm::console {

/// {"name", "controller", "duration", "robots": {"count", "length", "width", "wheel_radius",
/// "wheels": [[x, y]...], "lidar_range"}, "start": [x, y, theta], "offsets": [[x, y]...],
/// "goal": {"x", "y", "radius"} | null, "obstacles": [{"type": "box"|"cylinder", "x", "y",
/// "w", "h", "yaw" | "r", "map": bool}...], "movers": [{"type", "w", "h", "yaw" | "r"}...]}.
/// Walls are given as their boxes (wall_boxes()).
std::string scene_json(const sim::Scenario& sc, const sim::RobotModel& robot);

}  // namespace imavm::console
