#include "imavm_sim/scenario.hpp"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <limits>
#include <optional>
#include <set>
#include <sstream>

#include "imavm_sim/input_error.hpp"
#include "imavm_sim/occupancy_map.hpp"
#include "imavm_sim/robot_model.hpp"
#include "imavm_sim/schema_yaml.hpp"
#include "imavm_sim/yaml_reader.hpp"

namespace fs = std::filesystem;

namespace imavm::sim {

double point_segment_distance(const V2& p, const V2& a, const V2& b) {
  const V2 d = b - a;
  const double l2 = d.squaredNorm();
  const double u = l2 > 0 ? std::clamp((p - a).dot(d) / l2, 0.0, 1.0) : 0.0;
  return (a + u * d - p).norm();
}

double obstacle_distance(const Obstacle& o, const V2& p) {
  switch (o.type) {
    case Obstacle::Type::cylinder:
      return (p - o.center).norm() - o.radius;
    case Obstacle::Type::box: {
      const V2 q = rotation(o.yaw).transpose() * (p - o.center);
      const V2 d = q.cwiseAbs() - 0.5 * o.size;
      return d.cwiseMax(0.0).norm() + std::min(std::max(d.x(), d.y()), 0.0);
    }
    case Obstacle::Type::wall: {
      double best = std::numeric_limits<double>::infinity();
      for (std::size_t i = 0; i + 1 < o.points.size(); ++i)
        best = std::min(best, point_segment_distance(p, o.points[i], o.points[i + 1]));
      return best - 0.5 * o.thickness;
    }
  }
  return std::numeric_limits<double>::infinity();
}

namespace {

/// A copy of n without source marks, so that errors about it say "(from --set)" instead of
/// pointing at line 1 of the scenario file.
YAML::Node without_marks(const YAML::Node& n) {
  if (n.IsScalar()) return YAML::Node(n.Scalar());
  if (n.IsSequence()) {
    YAML::Node out(YAML::NodeType::Sequence);
    for (const auto& e : n) out.push_back(without_marks(e));
    return out;
  }
  if (n.IsMap()) {
    YAML::Node out(YAML::NodeType::Map);
    for (const auto& kv : n) out[without_marks(kv.first)] = without_marks(kv.second);
    return out;
  }
  return YAML::Node(n.Type());
}

/// Applies "a.b[2].c=VALUE" to root. The value is parsed as YAML (so lists work: v=[0.5,0]).
void apply_override(YAML::Node& root, const std::string& spec) {
  const auto eq = spec.find('=');
  if (eq == std::string::npos || eq == 0)
    throw InputError("--set " + spec + ": expected KEY=VALUE (e.g. --set duration=30)");
  const std::string key = spec.substr(0, eq), value = spec.substr(eq + 1);
  YAML::Node parsed;
  try {
    parsed = without_marks(YAML::Load(value));
  } catch (const YAML::Exception& e) {
    throw InputError("--set " + spec + ": the value is not valid YAML: " + e.msg);
  }
  YAML::Node cur;
  cur.reset(root);
  std::string done;
  std::size_t pos = 0;
  while (pos <= key.size()) {
    std::size_t dot = key.find('.', pos);
    if (dot == std::string::npos) dot = key.size();
    std::string seg = key.substr(pos, dot - pos);
    std::vector<long> idx;
    const auto br = seg.find('[');
    if (br != std::string::npos) {
      std::string rest = seg.substr(br);
      seg = seg.substr(0, br);
      while (!rest.empty()) {
        const auto close = rest.find(']');
        if (rest[0] != '[' || close == std::string::npos)
          throw InputError("--set " + spec + ": malformed index in '" + key + "'");
        try {
          idx.push_back(std::stol(rest.substr(1, close - 1)));
        } catch (const std::exception&) {
          throw InputError("--set " + spec + ": malformed index in '" + key + "'");
        }
        rest = rest.substr(close + 1);
      }
    }
    if (seg.empty()) throw InputError("--set " + spec + ": empty key segment in '" + key + "'");
    const bool last = dot == key.size();
    if (!cur.IsMap() && !cur.IsNull())
      throw InputError("--set " + spec + ": '" + done + "' is not a mapping");
    done = done.empty() ? seg : done + "." + seg;
    if (last && idx.empty()) {
      cur[seg] = parsed;
      return;
    }
    if (idx.empty() && (!cur[seg] || cur[seg].IsNull())) cur[seg] = YAML::Node(YAML::NodeType::Map);
    YAML::Node next = cur[seg];
    cur.reset(next);
    for (std::size_t i = 0; i < idx.size(); ++i) {
      if (!cur.IsSequence() || idx[i] < 0 || std::size_t(idx[i]) >= cur.size())
        throw InputError("--set " + spec + ": '" + done + "' has no element [" + std::to_string(idx[i]) +
                         "]");
      done += "[" + std::to_string(idx[i]) + "]";
      if (last && i + 1 == idx.size()) {
        cur[std::size_t(idx[i])] = parsed;
        return;
      }
      YAML::Node el = cur[std::size_t(idx[i])];
      cur.reset(el);
    }
    pos = dot + 1;
  }
}

const char* obstacle_kind(const Obstacle& o) {
  return o.type == Obstacle::Type::box ? "box" : o.type == Obstacle::Type::cylinder ? "cylinder" : "wall";
}

/// The first obstacle that a robot footprint (length x width at pose) touches, or -1. The footprint
/// is sampled every 1/8 of its sides, finer than the thinnest wall the loader accepts.
long footprint_hit(const std::vector<Obstacle>& obs, const Pose2<double>& pose, double length, double width) {
  const Mat2<double> R = rotation(pose.theta);
  for (std::size_t k = 0; k < obs.size(); ++k)
    for (int i = 0; i <= 8; ++i)
      for (int j = 0; j <= 8; ++j) {
        const V2 b((i / 8.0 - 0.5) * length, (j / 8.0 - 0.5) * width);
        if (obstacle_distance(obs[k], pose.p_W + R * b) <= 0.0) return long(k);
      }
  return -1;
}

/// The scenario's blocks of plain values (ScenarioBlocks), as visitor-generic callables.
constexpr auto kChannel = [](auto& s, auto& v) { ScenarioBlocks::channel(s, v); };
constexpr auto kDisturbance = [](auto& s, auto& v) { ScenarioBlocks::disturbance(s, v); };
constexpr auto kRates = [](auto& s, auto& v) { ScenarioBlocks::rates(s, v); };
constexpr auto kLidar = [](auto& s, auto& v) { ScenarioBlocks::lidar(s, v); };
constexpr auto kOdometry = [](auto& s, auto& v) { ScenarioBlocks::odometry(s, v); };

/// Reads the block at `path` (its last part a key of `parent`; absent: the defaults stay), each
/// key at its own line, then checks the block's relations (reported at the key when the file sets
/// it, else at the block).
template <class Fields>
void read_block(const Reader& r, const YAML::Node& parent, const std::string& path, Scenario& s,
                Fields fields) {
  const std::size_t dot = path.rfind('.');
  const std::string key = dot == std::string::npos ? path : path.substr(dot + 1);
  const YAML::Node n = parent[key];
  if (!n) return;
  schema_yaml::read_block(r, n, path, s, fields);
  // the parameters' relation checker, with the scenario as its one source
  const std::vector<ParamSource> source{{&r, parent, dot == std::string::npos ? "" : path.substr(0, dot)}};
  schema_yaml::RelationChecker rel{{}, source};
  rel.group_name = key.c_str();
  fields(static_cast<const Scenario&>(s), rel);
}

Obstacle read_obstacle(const Reader& r, const YAML::Node& n, const std::string& p) {
  if (!n.IsMap()) r.fail(n, p, "expected a mapping with a 'type'");
  if (!n["type"]) r.fail(n, p, "missing key 'type' (allowed: box | cylinder | wall)");
  Obstacle o;
  const std::string t = r.choice(n["type"], p + ".type", {"box", "cylinder", "wall"});
  if (t == "box") {
    r.map(n, p, {"type", "center", "size", "yaw", "motion"});
    o.type = Obstacle::Type::box;
    if (!n["center"] || !n["size"]) r.fail(n, p, "a box needs 'center' and 'size'");
    o.center = r.vec2(n["center"], p + ".center");
    const YAML::Node s = n["size"];
    if (!s.IsSequence() || s.size() != 2) r.fail(s, p + ".size", "expected [x, y] (two numbers)");
    o.size = V2(r.number(s[0], p + ".size[0]", 0, 1e3, true, false, "m"),
                r.number(s[1], p + ".size[1]", 0, 1e3, true, false, "m"));
    if (n["yaw"]) o.yaw = r.number(n["yaw"], p + ".yaw", -10, 10, false, false, "rad");
  } else if (t == "cylinder") {
    r.map(n, p, {"type", "center", "radius", "motion"});
    o.type = Obstacle::Type::cylinder;
    if (!n["center"] || !n["radius"]) r.fail(n, p, "a cylinder needs 'center' and 'radius'");
    o.center = r.vec2(n["center"], p + ".center");
    o.radius = r.number(n["radius"], p + ".radius", 0, 1e3, true, false, "m");
  } else {
    if (n["motion"]) r.fail(n["motion"], p + ".motion", "a wall cannot move (a box or a cylinder can)");
    r.map(n, p, {"type", "points", "thickness"});
    o.type = Obstacle::Type::wall;
    const YAML::Node pts = n["points"];
    if (!pts || !pts.IsSequence() || pts.size() < 2)
      r.fail(pts ? pts : n, p + ".points", "a wall needs 'points': at least two [x, y]");
    for (std::size_t i = 0; i < pts.size(); ++i)
      o.points.push_back(r.vec2(pts[i], p + ".points[" + std::to_string(i) + "]"));
    for (std::size_t i = 1; i < o.points.size(); ++i)
      if ((o.points[i] - o.points[i - 1]).norm() < 1e-6)
        r.fail(pts[i], p + ".points[" + std::to_string(i) + "]",
               "repeats the previous point (zero-length segment)");
    if (n["thickness"]) o.thickness = r.number(n["thickness"], p + ".thickness", 0, 10, true, false, "m");
  }
  return o;
}

/// world.obstacles[k].motion of the box or cylinder `o` read from `n`.
MovingObstacle read_mover(const Reader& r, const YAML::Node& n, const std::string& p, const Obstacle& o,
                          std::size_t index) {
  MovingObstacle m;
  m.shape = o;
  m.index = index;
  const std::string q = p + ".motion";
  const YAML::Node mo = n["motion"];
  r.map(mo, q, {"waypoints", "loop", "walk", "speed", "turn", "start"});
  Motion& mt = m.motion;
  if (mo["waypoints"] && mo["walk"])
    r.fail(mo["walk"], q + ".walk", "give either waypoints or walk, not both");
  if (!mo["waypoints"] && !mo["walk"])
    r.fail(mo, q, "expected 'waypoints' (a path from the centre) or 'walk' (the area of a random walk)");
  if (mo["speed"]) mt.speed = r.number(mo["speed"], q + ".speed", 0, 3, true, false, "m/s");
  if (mo["start"]) mt.start = r.number(mo["start"], q + ".start", 0, 1e4, false, false, "s");
  if (const YAML::Node w = mo["waypoints"]) {
    mt.kind = Motion::Kind::path;
    if (mo["turn"]) r.fail(mo["turn"], q + ".turn", "only a walk turns at random (a path has waypoints)");
    if (!w.IsSequence() || w.size() == 0 || w.size() > 64)
      r.fail(w, q + ".waypoints", "expected a list of 1 to 64 points [x, y]");
    V2 last = o.center;
    for (std::size_t i = 0; i < w.size(); ++i) {
      const std::string k = q + ".waypoints[" + std::to_string(i) + "]";
      mt.waypoints.push_back(r.vec2(w[i], k));
      if ((mt.waypoints.back() - last).norm() < 1e-6)
        r.fail(
            w[i], k,
            "repeats the point before it (" + std::string(i == 0 ? "the centre" : "a zero-length leg") + ")");
      last = mt.waypoints.back();
    }
    if (mo["loop"]) mt.loop = r.choice(mo["loop"], q + ".loop", {"true", "false"}) == "true";
  } else {
    mt.kind = Motion::Kind::walk;
    if (mo["loop"]) r.fail(mo["loop"], q + ".loop", "only a path loops (a walk has an area)");
    const YAML::Node a = mo["walk"];
    if (!a.IsSequence() || a.size() != 2)
      r.fail(a, q + ".walk", "expected the area [[x_min, y_min], [x_max, y_max]]");
    mt.area_lo = r.vec2(a[0], q + ".walk[0]");
    mt.area_hi = r.vec2(a[1], q + ".walk[1]");
    if (!(mt.area_lo.x() < mt.area_hi.x() && mt.area_lo.y() < mt.area_hi.y()))
      r.fail(a, q + ".walk", "expected x_min < x_max and y_min < y_max");
    if ((o.center.array() < mt.area_lo.array()).any() || (o.center.array() > mt.area_hi.array()).any())
      r.fail(a, q + ".walk", "the obstacle's center must lie in the area");
    if (mo["turn"]) mt.turn = r.number(mo["turn"], q + ".turn", 0, 10, false, false, "rad/sqrt(s)");
  }
  return m;
}

YAML::Node v2node(const V2& v) {
  YAML::Node n;
  n.SetStyle(YAML::EmitterStyle::Flow);
  n.push_back(v.x());
  n.push_back(v.y());
  return n;
}

/// yaml-cpp stores doubles with 17 significant digits (0.29999999999999999); rewrite every
/// numeric scalar with the fewest digits (from 12) that read back as the same double.
void tidy_numbers(YAML::Node n) {
  if (n.IsScalar()) {
    const std::string& v = n.Scalar();
    char* end = nullptr;
    const double d = std::strtod(v.c_str(), &end);
    if (!v.empty() && end && *end == '\0' && v.find_first_of(".eE") != std::string::npos) {
      char buf[32];
      for (int digits = 12; digits <= 17; ++digits) {
        std::snprintf(buf, sizeof buf, "%.*g", digits, d);
        if (std::strtod(buf, nullptr) == d) break;
      }
      n = std::string(buf);
    }
    return;
  }
  if (n.IsSequence() || n.IsMap())
    for (auto it = n.begin(); it != n.end(); ++it) tidy_numbers(n.IsMap() ? it->second : *it);
}

/// sensors.layout, sensors.lidars and sensors.merged_beams (after sensors.lidar, whose values each
/// listed LiDAR starts from).
void read_sensors(const Reader& r, const YAML::Node& se, Scenario& s, const RobotModel& model) {
  if (se["layout"] && se["lidars"])
    r.fail(se["lidars"], "sensors.lidars", "give either sensors.layout or sensors.lidars, not both");
  if (const YAML::Node l = se["layout"]) {
    s.sensor_layout = r.choice(l, "sensors.layout", {"lidar360", "front270", "two270"});
  }
  if (const YAML::Node m = se["merged_beams"])
    s.merged_beams = int(r.integer(m, "sensors.merged_beams", 36, 4096));
  const YAML::Node list = se["lidars"];
  if (!list) return;
  if (!list.IsSequence() || list.size() == 0 || list.size() > 8)
    r.fail(list, "sensors.lidars",
           "expected a list of 1 to 8 LiDARs ({pose: [x, y, yaw] or link: NAME, fov, beams, range, noise, "
           "rate, over_chassis})");
  s.sensor_layout = "custom";
  for (std::size_t i = 0; i < list.size(); ++i) {
    const std::string p = "sensors.lidars[" + std::to_string(i) + "]";
    const YAML::Node e = list[i];
    r.map(e, p, {"pose", "link", "fov", "beams", "range", "noise", "rate", "over_chassis"});
    LidarSpec l = s.centre_lidar();
    if (e["pose"] && e["link"]) r.fail(e["link"], p + ".link", "give either pose or link, not both");
    if (const YAML::Node k = e["link"]) {  // the pose of a link fixed to base_link in the URDF
      const std::string name = r.text(k, p + ".link");
      const auto it = model.fixed_links.find(name);
      if (it == model.fixed_links.end()) {
        std::string names;
        for (const auto& [n, m] : model.fixed_links) names += (names.empty() ? "" : ", ") + n;
        r.fail(k, p + ".link",
               "'" + name + "' is not a link fixed to base_link in " + s.robot +
                   " (allowed: " + (names.empty() ? std::string("none there") : names) + ")");
      }
      const RobotModel::Mount& m = it->second;
      if (!m.upright)
        r.fail(k, p + ".link", "link '" + name + "' is tilted: a planar LiDAR's z axis must point up");
      if (std::abs(m.x) > 2 || std::abs(m.y) > 2)
        r.fail(k, p + ".link", "link '" + name + "' lies more than 2 m from the centre (allowed: [-2, 2] m)");
      l.x = m.x;
      l.y = m.y;
      l.yaw = m.yaw;
      l.over_chassis = m.z > 0.5 * model.height;  // above the collision box: over the chassis
    }
    if (const YAML::Node q = e["pose"]) {
      if (!q.IsSequence() || q.size() != 3)
        r.fail(q, p + ".pose", "expected [x, y, yaw] on the robot (body frame)");
      l.x = r.number(q[0], p + ".pose[0]", -2, 2, false, false, "m");
      l.y = r.number(q[1], p + ".pose[1]", -2, 2, false, false, "m");
      l.yaw = r.number(q[2], p + ".pose[2]", -2 * pi<double>(), 2 * pi<double>(), false, false, "rad");
    }
    if (e["fov"]) l.fov = r.number(e["fov"], p + ".fov", 0.1, 2 * pi<double>() + 1e-9, false, false, "rad");
    l.fov = std::min(l.fov, 2 * pi<double>());
    if (e["beams"]) l.beams = int(r.integer(e["beams"], p + ".beams", 8, 4096));
    if (e["range"]) l.range = r.number(e["range"], p + ".range", 0, 50, true, false, "m");
    if (e["noise"]) l.noise = r.number(e["noise"], p + ".noise", 0, 1, false, false, "m");
    if (e["over_chassis"])
      l.over_chassis = r.choice(e["over_chassis"], p + ".over_chassis", {"true", "false"}) == "true";
    if (e["rate"])
      l.rate = r.number(e["rate"], p + ".rate", 0, s.control_rate, true, false, "Hz (<= rates.control)");
    s.lidars.push_back(l);
  }
}

}  // namespace

YAML::Node scenario_node(const Scenario& s, ScenarioKeys keys) {
  const bool all = keys == ScenarioKeys::resolved;
  YAML::Node n;
  n["name"] = s.name;
  n["duration"] = s.duration;
  n["seed"] = s.seed;
  if (all) n["robot"] = s.robot;
  YAML::Node pose;
  pose.SetStyle(YAML::EmitterStyle::Flow);
  pose.push_back(s.leader_pose.p_W.x());
  pose.push_back(s.leader_pose.p_W.y());
  pose.push_back(s.leader_pose.theta);
  n["formation"]["leader"]["pose"] = pose;
  n["formation"]["followers"] = YAML::Node(YAML::NodeType::Sequence);
  for (const auto& f : s.follower_offsets) {
    YAML::Node e;
    e["offset"] = v2node(f);
    n["formation"]["followers"].push_back(e);
  }
  n["world"]["obstacles"] = YAML::Node(YAML::NodeType::Sequence);
  if (!s.map_file.empty()) n["world"]["map"] = s.map_file;
  // world.obstacles in their order: those at rest and the moving ones (each at its index)
  const std::size_t at_rest = s.obstacles.size() - s.map_boxes;
  std::size_t next_static = 0, next_mover = 0;
  for (std::size_t i = 0; i < at_rest + s.movers.size(); ++i) {
    const bool moving = next_mover < s.movers.size() && s.movers[next_mover].index == i;
    const MovingObstacle* mv = moving ? &s.movers[next_mover++] : nullptr;
    if (!moving && next_static >= at_rest) break;
    const Obstacle& o = moving ? mv->shape : s.obstacles[next_static++];
    YAML::Node e;
    if (o.type == Obstacle::Type::box) {
      e["type"] = "box";
      e["center"] = v2node(o.center);
      e["size"] = v2node(o.size);
      e["yaw"] = o.yaw;
    } else if (o.type == Obstacle::Type::cylinder) {
      e["type"] = "cylinder";
      e["center"] = v2node(o.center);
      e["radius"] = o.radius;
    } else {
      e["type"] = "wall";
      for (const auto& p : o.points) e["points"].push_back(v2node(p));
      e["thickness"] = o.thickness;
    }
    if (mv) {
      const Motion& m = mv->motion;
      YAML::Node mo;
      if (m.kind == Motion::Kind::path) {
        for (const V2& w : m.waypoints) mo["waypoints"].push_back(v2node(w));
        mo["loop"] = m.loop;
      } else {
        mo["walk"].push_back(v2node(m.area_lo));
        mo["walk"].push_back(v2node(m.area_hi));
        mo["turn"] = m.turn;
      }
      mo["speed"] = m.speed;
      mo["start"] = m.start;
      e["motion"] = mo;
    }
    n["world"]["obstacles"].push_back(e);
  }
  YAML::Node op;
  if (s.op.type == OperatorSpec::Type::script) {
    op["type"] = "script";
    for (const auto& c : s.op.commands) {
      YAML::Node e;
      e["t"] = c.t;
      e["v"] = v2node(c.v);
      op["commands"].push_back(e);
    }
  } else {
    op["type"] = "goal";
    op["goal"] = v2node(s.op.goal);
    op["speed"] = s.op.speed;
    op["reaction_time"] = s.op.reaction_time;
    op["noise"] = s.op.noise;
    op["force_yield"] = s.op.force_yield;
  }
  n["operator"] = op;
  if (s.has_goal) {
    n["goal"]["position"] = v2node(s.goal);
    n["goal"]["radius"] = s.goal_radius;
    n["goal"]["formation_tolerance"] = s.formation_tolerance;
  }
  if (all) n["controller"] = s.controller.name;
  using schema_yaml::write_block;
  n["channel"] = write_block(s, kChannel);
  n["disturbance"] = write_block(s, kDisturbance);
  if (!all && s.sensor_layout != "lidar360" && s.lidars.empty()) n["sensors"]["layout"] = s.sensor_layout;
  if (all) {
    n["sensors"]["lidar"] = write_block(s, kLidar);
    n["sensors"]["odometry"] = write_block(s, kOdometry);
    if (s.lidars.empty()) {
      n["sensors"]["layout"] = s.sensor_layout;
    } else {
      for (const LidarSpec& l : s.lidars) {
        YAML::Node e, q;
        q.SetStyle(YAML::EmitterStyle::Flow);
        q.push_back(l.x);
        q.push_back(l.y);
        q.push_back(l.yaw);
        e["pose"] = q;
        e["fov"] = l.fov;
        e["beams"] = l.beams;
        e["range"] = l.range;
        e["noise"] = l.noise;
        e["rate"] = l.rate;
        e["over_chassis"] = l.over_chassis;
        n["sensors"]["lidars"].push_back(e);
      }
    }
    n["sensors"]["merged_beams"] = s.merged_beams;
    n["rates"] = write_block(s, kRates);
    n["params"] = params_node(s.params);
  }
  tidy_numbers(n);
  return n;
}

std::string yaml_text(const YAML::Node& n) {
  YAML::Emitter e;
  e.SetDoublePrecision(12);  // 0.3, not 0.29999999999999999
  e << n;
  return std::string(e.c_str()) + "\n";
}

std::string data_dir() {
  if (const char* env = std::getenv("IMAVM_DATA_DIR")) return env;
#ifdef IMAVM_INSTALL_DATA_DIR
  if (fs::exists(fs::path(IMAVM_INSTALL_DATA_DIR) / "config")) return IMAVM_INSTALL_DATA_DIR;
#endif
#ifdef IMAVM_SOURCE_DIR
  return IMAVM_SOURCE_DIR;
#else
  return ".";
#endif
}

/// The master's parameters that the controller's stages set (SimParams::stage_settings) are input
/// errors when the scenario (or --set) gives them another value: the value would be replaced
/// without a word. The defaults file may hold them (it serves every controller); `params:` names
/// the scenario's. s.params.leader.strategy must be the scenario's controller.
void check_stage_overrides(const Reader& r, const YAML::Node& params, const Scenario& s) {
  if (!params || !params.IsMap()) return;
  for (const SimParams::StageSetting& st : SimParams::stage_settings()) {
    const YAML::Node b = params[st.group];
    if (!st.applies(s.params) || st.holds(s.params) || !b || !b.IsMap() || !b[st.key]) continue;
    r.fail(b[st.key], std::string("params.") + st.group + "." + st.key,
           std::string("has no effect with controller '") + s.controller.name + "': " + st.why +
               "; drop the key, or choose a controller whose stages use it (imavm_sim --stages)");
  }
}

/// Robots that start inside an obstacle or on each other, and a goal inside an obstacle, are
/// input errors naming both parties (the simulator would otherwise throw them apart at speed).
void check_start(const Reader& r, const YAML::Node& root, const Scenario& s, const RobotModel& model) {
  const YAML::Node f = root["formation"];
  const YAML::Node leader_node = f && f["leader"] && f["leader"]["pose"] ? f["leader"]["pose"] : root;
  auto follower_node = [&](std::size_t i) {
    return f && f["followers"] && f["followers"][i] ? f["followers"][i]["offset"] : root;
  };
  auto describe = [&](long k) {
    const Obstacle& o = s.obstacles[std::size_t(k)];
    std::ostringstream m;
    if (std::size_t(k) + s.map_boxes >= s.obstacles.size()) {
      m << "an occupied cell of world.map (" << s.map_file << ", the cells about (" << o.center.x() << ", "
        << o.center.y() << "))";
      return m.str();
    }
    std::size_t index = std::size_t(k);  // its place in world.obstacles, the movers counted
    for (const MovingObstacle& mv : s.movers)
      if (mv.index <= index) ++index;
    m << "world.obstacles[" << index << "] (a " << obstacle_kind(o) << ")";
    return m.str();
  };
  std::vector<Pose2<double>> start(1 + s.follower_offsets.size(), s.leader_pose);
  for (std::size_t i = 0; i < s.follower_offsets.size(); ++i)
    start[1 + i].p_W = desired_position(s.leader_pose.p_W, s.leader_pose.theta, 1.0, s.follower_offsets[i]);
  std::vector<Obstacle> moving;
  for (const MovingObstacle& mv : s.movers) moving.push_back(mv.shape);
  for (std::size_t i = 0; i < start.size(); ++i) {
    const long k = footprint_hit(s.obstacles, start[i], model.length, model.width);
    const long km = footprint_hit(moving, start[i], model.length, model.width);
    if (k >= 0 || km >= 0)
      r.fail(i == 0 ? leader_node : follower_node(i - 1),
             i == 0 ? "formation.leader.pose" : "formation.followers[" + std::to_string(i - 1) + "].offset",
             "the robot would start inside " +
                 (k >= 0 ? describe(k)
                         : "world.obstacles[" + std::to_string(s.movers[std::size_t(km)].index) +
                               "] (a moving " + obstacle_kind(moving[std::size_t(km)]) + ", at its start)"));
  }
  for (std::size_t i = 1; i < start.size(); ++i)
    for (std::size_t j = i + 1; j < start.size(); ++j)
      if ((start[i].p_W - start[j].p_W).norm() < 0.5)
        r.fail(follower_node(j - 1), "formation.followers[" + std::to_string(j - 1) + "].offset",
               "closer than 0.5 m to formation.followers[" + std::to_string(i - 1) +
                   "] (the robots would overlap)");
  if (s.has_goal)
    for (std::size_t k = 0; k < s.obstacles.size(); ++k)
      if (obstacle_distance(s.obstacles[k], s.goal) <= 0.0)
        r.fail(root["goal"]["position"], "goal.position", "inside " + describe(long(k)));
}

Scenario read_scenario(const std::string& path, const std::vector<std::string>& overrides,
                       const std::string& params_file, RobotModelLoader load_model, bool with_world) {
  Scenario s;
  s.file = path;
  YAML::Node root = load_file(path);
  if (root.IsNull()) root = YAML::Node(YAML::NodeType::Map);
  for (const auto& o : overrides) apply_override(root, o);
  const Reader r{path};
  r.map(root, "",
        {"name", "duration", "seed", "robot", "formation", "world", "operator", "goal", "controller",
         "channel", "disturbance", "sensors", "rates", "params"});

  // defaults of every parameter, then the scenario's overrides
  const Reader pr{params_file};
  std::vector<ParamSource> param_sources;
  {
    const YAML::Node d = load_file(params_file);
    if (!d.IsNull()) {
      read_params(pr, d, "", s.params);
      param_sources.push_back({&pr, d, ""});
    }
  }

  s.name = root["name"] ? r.text(root["name"], "name") : fs::path(path).stem().string();
  {
    // the name is the output directory's and goes into summary.json unescaped: a safe set only
    const bool safe =
        !s.name.empty() && s.name.size() <= 64 && s.name != "." && s.name != ".." &&
        std::all_of(s.name.begin(), s.name.end(), [](char ch) {
          return std::isalnum(static_cast<unsigned char>(ch)) || ch == '_' || ch == '-' || ch == '.';
        });
    if (!safe)
      r.fail(root["name"] ? root["name"] : root, "name",
             "'" + s.name + "' is not allowed (allowed: 1 to 64 of A-Z a-z 0-9 _ - ., not '.' or '..')");
  }
  if (root["duration"]) s.duration = r.number(root["duration"], "duration", 0, 1e5, true, false, "s");
  if (root["seed"]) s.seed = std::uint64_t(r.integer(root["seed"], "seed", 0, 4294967295L));
  const fs::path base = fs::path(path).parent_path();
  if (root["robot"]) {
    const fs::path rp(r.text(root["robot"], "robot"));
    s.robot = (rp.is_absolute() ? rp : base / rp).lexically_normal().string();
    if (!fs::exists(s.robot)) r.fail(root["robot"], "robot", "file '" + s.robot + "' does not exist");
    if (!fs::is_regular_file(s.robot))
      r.fail(root["robot"], "robot", "'" + s.robot + "' is not a regular file (give a URDF file)");
  } else {
    s.robot = (fs::path(data_dir()) / "urdf" / "mecanum.urdf").string();
  }
  // the operator side (no robot model to load) reads only what it uses: the world, the followers,
  // the sensors and the disturbance are the robot side's to read and check
  const bool robot_side = load_model != nullptr;
  const bool world_side = robot_side || with_world;    // the world and the formation, for a display
  const YAML::Node absent(YAML::NodeType::Undefined);  // as a key the file does not have
  // a bad URDF is bad input: report it first
  const std::optional<RobotModel> model =
      load_model ? std::optional<RobotModel>(load_model(s.robot)) : std::optional<RobotModel>();

  if (const YAML::Node f = root["formation"]) {
    r.map(f, "formation", {"leader", "followers"});
    if (const YAML::Node l = f["leader"]) {
      r.map(l, "formation.leader", {"pose"});
      if (const YAML::Node p = l["pose"]) {
        if (!p.IsSequence() || p.size() != 3) r.fail(p, "formation.leader.pose", "expected [x, y, yaw]");
        s.leader_pose.p_W = V2(r.number(p[0], "formation.leader.pose[0]", -1e4, 1e4, false, false, "m"),
                               r.number(p[1], "formation.leader.pose[1]", -1e4, 1e4, false, false, "m"));
        s.leader_pose.theta = r.number(p[2], "formation.leader.pose[2]", -10, 10, false, false, "rad");
      }
    }
    if (const YAML::Node fs_ = world_side ? f["followers"] : absent) {
      if (!fs_.IsSequence()) r.fail(fs_, "formation.followers", "expected a list of {offset: [x, y]}");
      if (fs_.size() > kMaxFollowers)
        r.fail(fs_, "formation.followers", "at most " + std::to_string(kMaxFollowers) + " followers");
      s.follower_offsets.clear();
      for (std::size_t i = 0; i < fs_.size(); ++i) {
        const std::string p = "formation.followers[" + std::to_string(i) + "]";
        r.map(fs_[i], p, {"offset"});
        if (!fs_[i]["offset"]) r.fail(fs_[i], p, "missing key 'offset'");
        const V2 o = r.vec2(fs_[i]["offset"], p + ".offset", 50);
        if (o.norm() < 0.5)
          r.fail(fs_[i]["offset"], p + ".offset",
                 "closer than 0.5 m to the leader (the robots would overlap)");
        s.follower_offsets.push_back(o);
      }
    }
  }
  if (const YAML::Node w = world_side ? root["world"] : absent) {
    r.map(w, "world", {"obstacles", "map"});
    if (const YAML::Node obs = w["obstacles"]) {
      if (!obs.IsSequence()) r.fail(obs, "world.obstacles", "expected a list of obstacles");
      for (std::size_t i = 0; i < obs.size(); ++i) {
        const std::string p = "world.obstacles[" + std::to_string(i) + "]";
        const Obstacle o = read_obstacle(r, obs[i], p);
        if (obs[i]["motion"])
          s.movers.push_back(read_mover(r, obs[i], p, o, i));
        else
          s.obstacles.push_back(o);
      }
    }
    if (const YAML::Node m = w["map"]) {
      const fs::path mp(r.text(m, "world.map"));
      s.map_file = (mp.is_absolute() ? mp : base / mp).lexically_normal().string();
      const std::vector<Obstacle> boxes = read_occupancy_map(s.map_file, r, m).boxes();
      s.obstacles.insert(s.obstacles.end(), boxes.begin(), boxes.end());
      s.map_boxes = boxes.size();
    }
  }
  if (const YAML::Node o = root["operator"]) {
    if (!o.IsMap()) r.fail(o, "operator", "expected a mapping");
    const std::string t = o["type"] ? r.choice(o["type"], "operator.type", {"script", "goal"}) : "script";
    if (t == "script") {
      r.map(o, "operator", {"type", "commands"});
      if (const YAML::Node c = o["commands"]) {
        if (!c.IsSequence() || c.size() == 0)
          r.fail(c, "operator.commands", "expected a non-empty list of {t, v}");
        s.op.commands.clear();
        for (std::size_t i = 0; i < c.size(); ++i) {
          const std::string p = "operator.commands[" + std::to_string(i) + "]";
          r.map(c[i], p, {"t", "v"});
          if (!c[i]["t"] || !c[i]["v"]) r.fail(c[i], p, "each command needs 't' and 'v'");
          OperatorCommand cmd;
          cmd.t = r.number(c[i]["t"], p + ".t", 0, 1e5, false, false, "s");
          cmd.v = r.vec2(c[i]["v"], p + ".v", 2.0);
          if (!s.op.commands.empty() && cmd.t < s.op.commands.back().t)
            r.fail(c[i]["t"], p + ".t",
                   "times must not decrease (previous command at t = " +
                       std::to_string(s.op.commands.back().t) + " s)");
          s.op.commands.push_back(cmd);
        }
      }
    } else {
      r.map(o, "operator", {"type", "goal", "speed", "reaction_time", "noise", "force_yield"});
      s.op.type = OperatorSpec::Type::goal;
      if (!o["goal"]) r.fail(o, "operator", "a goal operator needs 'goal: [x, y]'");
      s.op.goal = r.vec2(o["goal"], "operator.goal");
      if (o["speed"]) s.op.speed = r.number(o["speed"], "operator.speed", 0, 2, true, false, "m/s");
      if (o["reaction_time"])
        s.op.reaction_time = r.number(o["reaction_time"], "operator.reaction_time", 0, 5, false, false, "s");
      if (o["noise"]) s.op.noise = r.number(o["noise"], "operator.noise", 0, 1, false, false, "m/s");
      if (o["force_yield"])
        s.op.force_yield = r.number(o["force_yield"], "operator.force_yield", 0, 10, false, false, "m/s/N");
    }
  }
  if (const YAML::Node g = root["goal"]) {
    r.map(g, "goal", {"position", "radius", "formation_tolerance"});
    if (!g["position"]) r.fail(g, "goal", "missing key 'position'");
    s.has_goal = true;
    s.goal = r.vec2(g["position"], "goal.position");
    if (g["radius"]) s.goal_radius = r.number(g["radius"], "goal.radius", 0, 100, true, false, "m");
    if (g["formation_tolerance"])
      s.formation_tolerance =
          r.number(g["formation_tolerance"], "goal.formation_tolerance", 0, 100, false, false, "m");
  }
  if (root["controller"]) {
    const std::string c = r.text(root["controller"], "controller");
    std::string why;
    const std::optional<StrategySpec> spec = parse_strategy(c, &why);
    if (!spec) r.fail(root["controller"], "controller", why);
    s.controller = *spec;
  }
  read_block(r, root, "channel", s, kChannel);
  if (robot_side) read_block(r, root, "disturbance", s, kDisturbance);
  read_block(r, root, "rates", s, kRates);
  s.lidar_rate = s.control_rate;
  if (const YAML::Node se = robot_side ? root["sensors"] : absent) {
    r.map(se, "sensors", {"lidar", "odometry", "layout", "lidars", "merged_beams"});
    read_block(r, se, "sensors.odometry", s, kOdometry);
    read_block(r, se, "sensors.lidar", s, kLidar);
    s.lidar_fov = std::min(s.lidar_fov, 2 * pi<double>());
    read_sensors(r, se, s, *model);
  }
  if (const YAML::Node p = root["params"]) {
    if (!p.IsNull()) {
      read_params(r, p, "params", s.params);
      param_sources.push_back({&r, p, "params"});
    }
  }
  check_params(param_sources, s.params);
  if (model) check_start(r, root, s, *model);
  s.params.leader.strategy = s.controller;
  check_stage_overrides(r, root["params"], s);
  s.params.leader.dt = 1.0 / s.control_rate;
  s.params.tracker.dt = 1.0 / s.physics_rate;
  try {
    s.params.finalize();
  } catch (const InputError&) {
    throw;
  } catch (const Error& e) {
    r.fail(root["params"] ? root["params"] : root, "params", e.what());
  }
  s.resolved = scenario_node(s, ScenarioKeys::resolved);
  return s;
}

std::vector<LidarSpec> lidar_rig(const Scenario& s, double hx, double hy) {
  if (!s.lidars.empty()) return s.lidars;
  LidarSpec l = s.centre_lidar();
  if (s.sensor_layout == "lidar360") return {l};
  l.fov = 1.5 * pi<double>();
  l.beams = std::max(8, int(std::lround(0.75 * s.lidar_beams)));
  if (s.sensor_layout == "front270") {
    l.x = hx;
    l.over_chassis = true;
    return {l};
  }
  LidarSpec a = l, b = l;  // two270
  a.x = hx, a.y = hy, a.yaw = 0.25 * pi<double>();
  b.x = -hx, b.y = -hy, b.yaw = -0.75 * pi<double>();
  return {a, b};
}

}  // namespace imavm::sim
