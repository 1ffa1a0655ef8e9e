#pragma once
/// @file robot_model.hpp
/// Reads a Mecanum robot from URDF (urdfdom): mass and yaw inertia of base_link, its collision box
/// (the footprint), the wheel joints' positions (l_x, l_y of Eq. (4)), the wheel radius r and the
/// wheel joint limits, and the links fixed to base_link (where sensors are mounted). See
/// urdf/mecanum.urdf.

#include <map>
#include <string>

#include "imavm/tracking/mecanum.hpp"

namespace imavm::sim {

struct RobotModel {
  MecanumParams<double> params;
  double length = 0.5;  ///< Footprint box along x [m].
  double width = 0.4;   ///< Footprint box along y [m].
  double height = 0.2;  ///< Collision box height [m].
  std::string name;
  /// A link joined to base_link by fixed joints only: its pose in base_link's frame.
  struct Mount {
    double x = 0, y = 0, z = 0, yaw = 0;
    bool upright =
        true;  ///< Its z axis points up (within 1e-3 rad): a planar scanner there scans the floor plane.
  };
  std::map<std::string, Mount> fixed_links;  ///< Every such link but base_link, by name.
};

/// Throws InputError naming the file and the missing or invalid element.
RobotModel load_robot_model(const std::string& urdf_path);

}  // namespace imavm::sim
