#pragma once
/// @file scenario.hpp
/// A simulation scenario (the YAML contract of imavm_sim) and its strict loader: unknown keys,
/// wrong types and out-of-range values are InputErrors naming the file, line, column, key path and
/// the allowed values. Absent keys keep their documented defaults.

#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <string>
#include <vector>

#include "imavm/common.hpp"
#include "imavm/control/strategy_registry.hpp"
#include "imavm/param_schema.hpp"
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

/// How a moving obstacle moves (world.obstacles[].motion): a heavy body (80 kg) servoed along its
/// track, translating without turning, seen by the LiDARs and touched in the physics like any other.
struct Motion {
  enum class Kind { path, walk } kind = Kind::path;
  /// path: from the obstacle's centre through these in order at `speed`; with `loop`, back to the
  /// centre and round again, else it stops at the last one.
  std::vector<V2> waypoints;
  bool loop = false;
  /// walk: a random walk at `speed` inside the rectangle [area_lo, area_hi] (reflected at its
  /// edges), the heading diffusing at `turn` rad per sqrt(s), from the scenario's seed.
  V2 area_lo = V2::Zero(), area_hi = V2::Zero();
  double turn = 1.0;
  double speed = 0.5;  ///< [m/s]
  double start = 0.0;  ///< it stands still until then [s]
};

/// A world.obstacles entry with a `motion`: a box or a cylinder that moves.
struct MovingObstacle {
  Obstacle shape;  ///< at its start (center: where it is at t = 0)
  Motion motion;
  std::size_t index = 0;  ///< its place in world.obstacles (for messages)
};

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

struct Scenario;

/// The scenario's blocks of plain values, each field declared once in the visitor form of
/// param_schema.hpp (name, value, unit, bounds, one-line doc; relations as `require`): the loader
/// reads them at each key's own line, and the resolved scenario.yaml and the campaign's world
/// files write them. The structured keys (formation, world, operator, goal) are read and written
/// by scenario.cpp.
struct ScenarioBlocks {
  /// `channel:` the two directions of the channel of Eq. (12).
  template <class S, class V>
  static void channel(S& s, V& v) {
    using namespace bounds;
    v.number("forward_delay", s.forward_delay, "s", closed(0, 1), "master -> slave delay T0");
    v.number("backward_delay", s.backward_delay, "s", closed(0, 1), "slave -> master delay T0");
    v.number("jitter", s.jitter, "s", closed(0, 0.5), "extra delay, uniform in [0, jitter) per sample");
    v.number("loss", s.loss, "", right_open(0, 1), "probability that a sample is lost");
    v.number("delay_amplitude", s.delay_amplitude, "s", closed(0, 1), "A of T0 + A sin(2 pi t / P)");
    v.number("delay_period", s.delay_period, "s", left_open(0, 1e4), "P of T0 + A sin(2 pi t / P)");
    v.require(s.delay_amplitude <= std::min(s.forward_delay, s.backward_delay), "delay_amplitude",
              "<= min(forward_delay, backward_delay), so the delay never goes negative");
  }
  /// `disturbance:` what the plant meets that the controllers do not model.
  template <class S, class V>
  static void disturbance(S& s, V& v) {
    using namespace bounds;
    v.number("force", s.dist_force, "N", closed(0, 100), "std dev of a random force on each robot per tick");
    v.number("torque", s.dist_torque, "N m", closed(0, 100), "std dev of a random yaw torque per tick");
    v.number("load", s.load, "(fraction of the mass)", left_open(-0.5, 2),
             "extra mass the controllers do not know");
  }
  /// `rates:` the physics (and torque loop, haptic loop) rate and the control rate.
  template <class S, class V>
  static void rates(S& s, V& v) {
    using namespace bounds;
    v.number("physics", s.physics_rate, "Hz", closed(100, 10000),
             "physics, torque loops and the 1 kHz haptic loop");
    v.number("control", s.control_rate, "Hz", closed(1, 10000), "leader and formation control");
    v.require(s.control_rate <= s.physics_rate, "control", "<= rates.physics");
    const double ratio = s.physics_rate / s.control_rate;
    v.require(std::abs(ratio - std::round(ratio)) <= 1e-9, "control",
              "rates.physics / rates.control is an integer");
  }
  /// `sensors.lidar:` every robot's LiDAR, at its centre, the FOV centred on the body x axis.
  template <class S, class V>
  static void lidar(S& s, V& v) {
    using namespace bounds;
    v.number("beams", s.lidar_beams, "", closed(8, 4096), "beams per scan, evenly over the FOV");
    v.number("range", s.lidar_range, "m", left_open(0, 50), "maximum range");
    v.number("noise", s.lidar_noise, "m", closed(0, 1), "std dev of the range noise");
    v.number("rate", s.lidar_rate, "Hz", left_open(0, 10000), "scan rate (default: the control rate)");
    v.number("fov", s.lidar_fov, "rad", closed(0.1, 2 * 3.14159265358979323846 + 1e-9), "field of view");
    v.require(s.lidar_rate <= s.control_rate, "rate", "<= rates.control");
  }
  /// `sensors.odometry:` the pose and velocity the controllers read.
  template <class S, class V>
  static void odometry(S& s, V& v) {
    using namespace bounds;
    v.number("noise", s.odom_noise, "m", closed(0, 1),
             "std dev of the position noise (yaw: a tenth, in rad)");
    v.number("velocity_noise", s.odom_vel_noise, "m/s", closed(0, 1), "std dev of the velocity noise");
  }
};

/// One LiDAR on every robot (sensors.lidars, or a sensors.layout's): its pose on the robot and its
/// scan. The beams run over [-fov/2, fov/2) about the scanner's x axis.
struct LidarSpec {
  double x = 0.0, y = 0.0, yaw = 0.0;  ///< pose on the robot, body frame [m, m, rad]
  int beams = 360;
  double range = 5.0;
  double noise = 0.0;                       ///< std dev [m]
  double fov = 2 * 3.14159265358979323846;  ///< [rad]
  double rate = 20.0;                       ///< scans per second [Hz], <= rates.control
  bool over_chassis = false;  ///< on the top plate: the chassis hides none of its beams (scan_merge.hpp)
};

/// The most followers a scenario may have (the link's bound, imavm_link.idl MAX_ROBOTS, is one more).
constexpr std::size_t kMaxFollowers = 64;

/// SplitMix64's finaliser over seed ^ stream: well-separated random streams from one seed.
inline std::uint64_t mix_seed(std::uint64_t seed, std::uint64_t stream) {
  std::uint64_t z = seed ^ (stream * 0x9E3779B97F4A7C15ull);
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
  return z ^ (z >> 31);
}

struct Scenario {
  std::string file;  ///< path it was read from
  std::string name;
  double duration = 60.0;
  std::uint64_t seed = 1;
  std::string robot;  ///< resolved URDF path
  Pose2<double> leader_pose{};
  std::vector<V2> follower_offsets{V2(-1.0, 0.8), V2(-1.0, -0.8)};
  /// world.obstacles at rest, then the boxes of world.map's occupied cells (the last map_boxes of them).
  std::vector<Obstacle> obstacles;
  std::vector<MovingObstacle> movers;  ///< world.obstacles with a motion (not in `obstacles`)
  std::string map_file;                ///< world.map, resolved ("" : none)
  std::size_t map_boxes = 0;           ///< how many of `obstacles` come from the map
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
  /// sensors.layout: lidar360 (one LiDAR at the centre: sensors.lidar), front270 (one 270 deg
  /// scanner at the front edge), two270 (two on opposite corners, facing out), or custom when
  /// sensors.lidars lists them.
  std::string sensor_layout = "lidar360";
  std::vector<LidarSpec> lidars;                  ///< sensors.lidars (empty: the layout's, see lidar_rig())
  int merged_beams = 360;                         ///< sensors.merged_beams: beams of the merged centre scan
  double odom_noise = 0.0, odom_vel_noise = 0.0;  ///< std dev of odometry position [m] and velocity [m/s]
  double physics_rate = 1000.0, control_rate = 20.0;
  /// The two directions of the channel of Eq. (12), T(t) = T0 + A sin(2 pi t / P) + jitter u with u
  /// a uniform draw in [0, 1) per read, each sample lost with probability `loss`. imavm_sim and the
  /// DDS pair build the same Channel from these, with the same seeds, so a scenario's channel is one
  /// random stream per direction wherever it runs.
  /// sensors.lidar as a LiDAR at the centre, facing forward (what each of sensors.lidars starts from).
  LidarSpec centre_lidar() const {
    LidarSpec l;
    l.beams = lidar_beams;
    l.range = lidar_range;
    l.noise = lidar_noise;
    l.fov = lidar_fov;
    l.rate = lidar_rate;
    return l;
  }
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
};

/// Every robot's LiDARs: sensors.lidars when given, else the layout's, placed on a footprint of half
/// extents (hx, hy): lidar360 is sensors.lidar at the centre; front270 one scanner on the top plate at
/// (hx, 0) facing forward (its blind sector the rear quarter); two270 one at (hx, hy) facing +45 deg
/// and one at (-hx, -hy) facing -135 deg, at bumper height. Each 270 deg scanner has three quarters
/// of sensors.lidar.beams; range, noise and rate are sensors.lidar's.
std::vector<LidarSpec> lidar_rig(const Scenario& s, double hx, double hy);

/// Distance from p to the segment [a, b] [m].
double point_segment_distance(const V2& p, const V2& a, const V2& b);
/// Signed distance from p to the obstacle's solid [m] (<= 0: inside).
double obstacle_distance(const Obstacle& o, const V2& p);

struct RobotModel;
/// Reads a robot's URDF (robot_model.hpp's load_robot_model, in imavm::sim).
using RobotModelLoader = RobotModel (*)(const std::string& urdf_path);

/// Loads `path`, applies the "KEY=VALUE" overrides (as --set gives them), validates everything.
/// `params_file` is the defaults file (config/params/default.yaml). With a `load_model`, the
/// robot's URDF is read and no robot may start inside an obstacle or another robot. Without one,
/// the operator side (a process that runs no robot, e.g. imavm_master) reads only the blocks it
/// uses: the URDF is neither read nor linked, and `world`, `formation.followers`, `sensors` and
/// `disturbance` are left to the robot side to read and check (the top level's keys are still
/// checked). With `with_world`, the operator side reads and checks `world` and
/// `formation.followers` too (a console draws them). Throws InputError.
Scenario read_scenario(const std::string& path, const std::vector<std::string>& overrides,
                       const std::string& params_file, RobotModelLoader load_model, bool with_world = false);

/// read_scenario() with the URDF read (libimavm_sim).
Scenario load_scenario(const std::string& path, const std::vector<std::string>& overrides,
                       const std::string& params_file);

/// Which keys scenario_node() writes.
enum class ScenarioKeys {
  world,     ///< a world as a campaign draws it: name, duration, seed, formation, world, operator,
             ///< goal, channel, disturbance (the rest keeps the loader's defaults)
  resolved,  ///< every key with its value, params included (DIR/NAME/scenario.yaml)
};
/// The scenario as YAML, written from the same declarations the loader reads (ScenarioBlocks, the
/// parameter schema): what read_scenario() reads back as the same values.
YAML::Node scenario_node(const Scenario& s, ScenarioKeys keys);
/// A node as YAML text, each number with the fewest digits (from 12) that read back the same.
std::string yaml_text(const YAML::Node& n);

/// Where imavm looks for config/ and urdf/: IMAVM_DATA_DIR from the environment, else the
/// installed share directory, else the source tree.
std::string data_dir();

}  // namespace imavm::sim
