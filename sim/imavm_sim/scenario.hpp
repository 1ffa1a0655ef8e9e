#pragma once
/// @file scenario.hpp
/// A simulation scenario (the YAML contract of imavm_sim) and its strict loader: unknown keys,
/// wrong types and out-of-range values are InputErrors naming the file, line, column, key path and
/// the allowed values. Absent keys keep their documented defaults.

#include <yaml-cpp/yaml.h>

#include <cmath>
#include <cstdint>
#include <string>
#include <vector>

#include "imavm/common.hpp"
#include "imavm/control/strategy_registry.hpp"
#include "imavm/teleop/channel.hpp"
#include "imavm_sim/sim_params.hpp"

namespace imavm::sim {

using V2 = Vec2<double>;

struct Obstacle {
  enum class Type { box, cylinder, wall } type = Type::box;
  V2 center = V2::Zero();
  V2 size = V2(1.0, 1.0);   ///< box: [x, y] extent [m]
  double yaw = 0.0;         ///< box [rad]
  double radius = 0.5;      ///< cylinder [m]
  std::vector<V2> points;   ///< wall polyline [m]
  double thickness = 0.15;  ///< wall [m]
};

/// A rectangle in the plane: centre, [x, y] extent along its own axes, yaw [m, m, rad].
struct Box2 {
  V2 center = V2::Zero();
  V2 size = V2::Zero();
  double yaw = 0.0;
};

/// The boxes a wall is made of, one per segment of its polyline, each extended by half the
/// thickness at both ends so that corners close. The one geometry of walls: the physics, the
/// clearance metric and the renderer all build them from here.
inline std::vector<Box2> wall_boxes(const Obstacle& wall) {
  std::vector<Box2> out;
  for (std::size_t k = 1; k < wall.points.size(); ++k) {
    const V2 a = wall.points[k - 1], b = wall.points[k], d = b - a;
    out.push_back({0.5 * (a + b), V2(d.norm() + wall.thickness, wall.thickness), std::atan2(d.y(), d.x())});
  }
  return out;
}

struct OperatorCommand {
  double t = 0.0;     ///< from this time on [s]
  V2 v = V2::Zero();  ///< body-frame intent [v_long, v_lat] [m/s]
};

struct OperatorSpec {
  enum class Type { script, goal } type = Type::script;
  std::vector<OperatorCommand> commands{{0.0, V2(0.5, 0.0)}};
  V2 goal = V2::Zero();
  double speed = 0.5;          ///< goal operator: cruise speed [m/s]
  double reaction_time = 0.3;  ///< goal operator [s]
  double noise = 0.02;         ///< goal operator: std dev of the intent [m/s]
  double force_yield = 0.3;    ///< goal operator: lateral intent per newton felt [m/s/N]
};

/// The most followers a scenario may have (the link's bound, imavm_link.idl MAX_ROBOTS, is one more).
constexpr std::size_t kMaxFollowers = 64;

struct Scenario {
  std::string file;  ///< path it was read from
  std::string name;
  double duration = 60.0;
  std::uint64_t seed = 1;
  std::string robot;  ///< resolved URDF path
  Pose2<double> leader_pose{};
  std::vector<V2> follower_offsets{V2(-1.0, 0.8), V2(-1.0, -0.8)};
  std::vector<Obstacle> obstacles;
  OperatorSpec op;
  bool has_goal = false;
  V2 goal = V2::Zero();
  double goal_radius = 0.6;
  /// > 0: the run lasts after the leader's goal until every follower is within this distance of
  /// its slot and in sight of the leader (RunSummary::formation_arrival_s), then 2 s; 0: it ends
  /// 2 s after the leader's goal [m].
  double formation_tolerance = 0.0;
  StrategySpec controller = strategies::imavm;
  double forward_delay = 0.05, backward_delay = 0.05, jitter = 0.0, loss = 0.0;
  double delay_amplitude = 0.0, delay_period = 10.0;  ///< time-varying part of the delays [s]
  double dist_force = 0.5, dist_torque = 0.05, load = 0.0;
  int lidar_beams = 360;
  double lidar_range = 5.0, lidar_noise = 0.01, lidar_rate = 20.0;
  double lidar_fov = 2 * 3.14159265358979323846;  ///< centred on the body x axis [rad]
  double odom_noise = 0.0, odom_vel_noise = 0.0;  ///< std dev of odometry position [m] and velocity [m/s]
  double physics_rate = 1000.0, control_rate = 20.0;
  /// The two directions of the channel of Eq. (12), T(t) = T0 + A sin(2 pi t / P) + jitter u with u
  /// a uniform draw in [0, 1) per read, each sample lost with probability `loss`. imavm_sim and the
  /// DDS pair build the same Channel from these, with the same seeds, so a scenario's channel is one
  /// random stream per direction wherever it runs.
  ChannelParams<double> forward_channel() const { return channel(forward_delay); }
  ChannelParams<double> backward_channel() const { return channel(backward_delay); }
  std::uint64_t forward_channel_seed() const { return mix_seed(seed, 0xF0D1u); }
  std::uint64_t backward_channel_seed() const { return mix_seed(seed, 0xBAC2u); }

  SimParams params;     ///< defaults (config/params/default.yaml) + the scenario's overrides
  YAML::Node resolved;  ///< every key with its value, for DIR/NAME/scenario.yaml

 private:
  ChannelParams<double> channel(double T0) const {
    ChannelParams<double> c;
    c.delay = T0;
    c.amplitude = delay_amplitude;
    c.period = delay_period;
    c.jitter = jitter;
    c.loss = loss;
    return c;
  }
  /// SplitMix64's finaliser over seed ^ stream: well-separated streams from one scenario seed.
  static std::uint64_t mix_seed(std::uint64_t seed, std::uint64_t stream) {
    std::uint64_t z = seed ^ (stream * 0x9E3779B97F4A7C15ull);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    return z ^ (z >> 31);
  }
};

/// Distance from p to the segment [a, b] [m].
double point_segment_distance(const V2& p, const V2& a, const V2& b);
/// Signed distance from p to the obstacle's solid [m] (<= 0: inside).
double obstacle_distance(const Obstacle& o, const V2& p);

struct RobotModel;
/// Reads a robot's URDF (robot_model.hpp's load_robot_model, in imavm::sim).
using RobotModelLoader = RobotModel (*)(const std::string& urdf_path);

/// Loads `path`, applies the "KEY=VALUE" overrides (as --set gives them), validates everything.
/// `params_file` is the defaults file (config/params/default.yaml). With a `load_model`, the
/// robot's URDF is read and no robot may start inside an obstacle or another robot; without one
/// (a process that runs no robot, e.g. imavm_master) the URDF is neither read nor linked. Throws
/// InputError.
Scenario read_scenario(const std::string& path, const std::vector<std::string>& overrides,
                       const std::string& params_file, RobotModelLoader load_model);

/// read_scenario() with the URDF read (libimavm_sim).
Scenario load_scenario(const std::string& path, const std::vector<std::string>& overrides,
                       const std::string& params_file);

/// Where imavm looks for config/ and urdf/: IMAVM_DATA_DIR from the environment, else the
/// installed share directory, else the source tree.
std::string data_dir();

}  // namespace imavm::sim
