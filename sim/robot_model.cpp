#include "imavm_sim/robot_model.hpp"

#include <urdf_parser/urdf_parser.h>

#include <Eigen/Geometry>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <vector>

#include "imavm_sim/input_error.hpp"
#include "imavm_sim/scenario.hpp"

namespace imavm::sim {

Scenario load_scenario(const std::string& path, const std::vector<std::string>& overrides,
                       const std::string& params_file) {
  return read_scenario(path, overrides, params_file, &load_robot_model);
}

namespace {
[[noreturn]] void fail(const std::string& file, const std::string& what) {
  throw InputError(file + ": " + what);
}
}  // namespace

RobotModel load_robot_model(const std::string& path) {
  std::error_code ec;
  const auto st = std::filesystem::status(path, ec);
  if (ec || !std::filesystem::exists(st)) fail(path, "no such robot description (URDF)");
  if (!std::filesystem::is_regular_file(st)) fail(path, "not a regular file; give a URDF file");
  constexpr std::uintmax_t kMaxBytes = 4u << 20;  // a robot description is a few kB
  const auto size = std::filesystem::file_size(path, ec);
  if (ec || size > kMaxBytes)
    fail(path, std::to_string(size) + " bytes is too large for a URDF (allowed: at most " +
                   std::to_string(kMaxBytes) + " bytes)");
  std::ifstream in(path);
  if (!in) fail(path, "cannot read the robot description (URDF)");
  std::stringstream ss;
  ss << in.rdbuf();
  const urdf::ModelInterfaceSharedPtr m = urdf::parseURDF(ss.str());
  if (!m) fail(path, "not a valid URDF (urdfdom could not parse it)");
  RobotModel r;
  r.name = m->getName();
  const auto base = m->getLink("base_link");
  if (!base) fail(path, "link 'base_link' is missing");
  if (!base->inertial) fail(path, "base_link has no <inertial>");
  r.params.mass = base->inertial->mass;
  r.params.inertia_z = base->inertial->izz;
  // urdfdom reads a mass or inertia it cannot parse (nan, text) as 0
  auto num = [](double v) {
    std::ostringstream o;
    o << v;
    return o.str();
  };
  if (!(std::isfinite(r.params.mass) && r.params.mass > 0))
    fail(path, "base_link <mass value> = " + num(r.params.mass) + " is out of range (allowed: (0, inf) kg)");
  if (!(std::isfinite(r.params.inertia_z) && r.params.inertia_z > 0))
    fail(path, "base_link <inertia izz> = " + num(r.params.inertia_z) +
                   " is out of range (allowed: (0, inf) kg m^2)");
  if (!base->collision || !base->collision->geometry ||
      base->collision->geometry->type != urdf::Geometry::BOX)
    fail(path, "base_link needs a <collision> <box> (the footprint)");
  const auto* box = static_cast<const urdf::Box*>(base->collision->geometry.get());
  r.length = box->dim.x;
  r.width = box->dim.y;
  r.height = box->dim.z;
  r.params.footprint_radius = 0.5 * std::hypot(r.length, r.width);
  const char* wheels[4] = {"wheel_fl_joint", "wheel_fr_joint", "wheel_rl_joint", "wheel_rr_joint"};
  double lx = 0, ly = 0, radius = -1, effort = -1, velocity = -1;
  for (const char* w : wheels) {
    const auto j = m->getJoint(w);
    if (!j) fail(path, std::string("joint '") + w + "' is missing (expected wheel_fl/fr/rl/rr_joint)");
    const auto& p = j->parent_to_joint_origin_transform.position;
    lx += std::abs(p.x) / 4;
    ly += std::abs(p.y) / 4;
    const auto child = m->getLink(j->child_link_name);
    if (!child || !child->collision || !child->collision->geometry ||
        child->collision->geometry->type != urdf::Geometry::CYLINDER)
      fail(path, std::string("the wheel of '") + w + "' needs a <collision> <cylinder>");
    radius = static_cast<const urdf::Cylinder*>(child->collision->geometry.get())->radius;
    if (!j->limits) fail(path, std::string("joint '") + w + "' needs <limit effort=... velocity=...>");
    effort = j->limits->effort;
    velocity = j->limits->velocity;
  }
  r.params.l_x = lx;
  r.params.l_y = ly;
  r.params.wheel_radius = radius;
  r.params.max_wheel_torque = effort;
  r.params.max_wheel_speed = velocity;
  // the links fixed to base_link: each one's pose, composed along its chain of fixed joints
  std::vector<urdf::LinkSharedPtr> links;
  m->getLinks(links);
  for (const urdf::LinkSharedPtr& link : links) {
    const std::string& name = link->name;
    if (name == "base_link") continue;
    Eigen::Quaterniond q = Eigen::Quaterniond::Identity();
    Eigen::Vector3d t = Eigen::Vector3d::Zero();
    bool fixed = true;
    for (urdf::LinkConstSharedPtr l = link; l && l->name != "base_link"; l = l->getParent()) {
      const urdf::JointConstSharedPtr j = l->parent_joint;
      if (!j || j->type != urdf::Joint::FIXED) {
        fixed = false;
        break;
      }
      const urdf::Pose& o = j->parent_to_joint_origin_transform;
      const Eigen::Quaterniond qj(o.rotation.w, o.rotation.x, o.rotation.y, o.rotation.z);
      t = qj * t + Eigen::Vector3d(o.position.x, o.position.y, o.position.z);  // child in parent
      q = qj * q;
    }
    if (!fixed) continue;
    const Eigen::Vector3d x_axis = q * Eigen::Vector3d::UnitX(), z_axis = q * Eigen::Vector3d::UnitZ();
    RobotModel::Mount mt;
    mt.x = t.x();
    mt.y = t.y();
    mt.z = t.z();
    mt.yaw = std::atan2(x_axis.y(), x_axis.x());
    mt.upright = z_axis.z() >= std::cos(1e-3);
    r.fixed_links[name] = mt;
  }
  try {
    r.params.validate();
  } catch (const Error& e) {
    fail(path, std::string("invalid robot: ") + e.what());
  }
  return r;
}

}  // namespace imavm::sim
