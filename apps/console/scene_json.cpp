#include "console/scene_json.hpp"

#include <nlohmann/json.hpp>

namespace imavm::console {

namespace {

nlohmann::json box_json(const sim::V2& c, const sim::V2& size, double yaw, bool map) {
  return {{"type", "box"}, {"x", c.x()}, {"y", c.y()}, {"w", size.x()},
          {"h", size.y()}, {"yaw", yaw}, {"map", map}};
}

nlohmann::json shape_json(const sim::Obstacle& o, bool map, nlohmann::json& out) {
  using T = sim::Obstacle::Type;
  if (o.type == T::cylinder)
    out.push_back(
        {{"type", "cylinder"}, {"x", o.center.x()}, {"y", o.center.y()}, {"r", o.radius}, {"map", map}});
  else if (o.type == T::box)
    out.push_back(box_json(o.center, o.size, o.yaw, map));
  else
    for (const sim::Box2& b : sim::wall_boxes(o)) out.push_back(box_json(b.center, b.size, b.yaw, map));
  return out;
}

}  // namespace

std::string scene_json(const sim::Scenario& sc, const sim::RobotModel& robot) {
  nlohmann::json j;
  j["name"] = sc.name;
  j["controller"] = sc.controller.name;
  j["duration"] = sc.duration;
  const auto& p = robot.params;
  j["robots"] = {{"count", 1 + sc.follower_offsets.size()},
                 {"length", robot.length},
                 {"width", robot.width},
                 {"wheel_radius", p.wheel_radius},
                 {"wheels", {{p.l_x, p.l_y}, {p.l_x, -p.l_y}, {-p.l_x, p.l_y}, {-p.l_x, -p.l_y}}},
                 {"lidar_range", sc.lidar_range}};
  j["start"] = {sc.leader_pose.p_W.x(), sc.leader_pose.p_W.y(), sc.leader_pose.theta};
  j["offsets"] = nlohmann::json::array();
  for (const auto& o : sc.follower_offsets) j["offsets"].push_back({o.x(), o.y()});
  j["goal"] = sc.has_goal ? nlohmann::json{{"x", sc.goal.x()}, {"y", sc.goal.y()}, {"radius", sc.goal_radius}}
                          : nlohmann::json();
  nlohmann::json obstacles = nlohmann::json::array();
  const std::size_t first_map = sc.obstacles.size() - sc.map_boxes;
  for (std::size_t i = 0; i < sc.obstacles.size(); ++i)
    shape_json(sc.obstacles[i], i >= first_map, obstacles);
  j["obstacles"] = std::move(obstacles);
  nlohmann::json movers = nlohmann::json::array();
  for (const auto& m : sc.movers) {
    nlohmann::json one = nlohmann::json::array();
    shape_json(m.shape, false, one);
    movers.push_back(one.empty() ? nlohmann::json() : one[0]);
  }
  j["movers"] = std::move(movers);
  return j.dump();
}

}  // namespace imavm::console
