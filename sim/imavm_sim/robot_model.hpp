#pragma once
/// @file robot_model.hpp
/// Reads a Mecanum robot from URDF (urdfdom): mass and yaw inertia of base_link, its collision box
/// (the footprint), the wheel joints' positions (l_x, l_y of Eq. (4)), the wheel radius r and the
/// wheel joint limits. See urdf/mecanum.urdf.

#include <string>

#include "imavm/tracking/mecanum.hpp"

namespace imavm::sim {

struct RobotModel {
  MecanumParams<double> params;
  double length = 0.5;  ///< Footprint box along x [m].
  double width = 0.4;   ///< Footprint box along y [m].
  double height = 0.2;  ///< Collision box height [m].
  std::string name;
};

/// Throws InputError naming the file and the missing or invalid element.
RobotModel load_robot_model(const std::string& urdf_path);

}  // namespace imavm::sim
