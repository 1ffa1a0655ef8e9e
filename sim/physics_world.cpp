#include "imavm_sim/physics_world.hpp"

#include <cmath>
#include <limits>
#include <mutex>

namespace imavm::sim {

namespace {
constexpr double kHeight = 1.0;  // obstacle height [m]
constexpr double kG = 9.81;

void init_ode_once() {
  static std::once_flag once;
  std::call_once(once, [] { dInitODE2(0); });
}

dGeomID make_box(dSpaceID space, const V2& c, double lx, double ly, double yaw) {
  dGeomID g = dCreateBox(space, lx, ly, kHeight);
  dGeomSetPosition(g, c.x(), c.y(), 0.0);
  dMatrix3 R;
  dRFromAxisAndAngle(R, 0, 0, 1, yaw);
  dGeomSetRotation(g, R);
  return g;
}
}  // namespace

PhysicsWorld::PhysicsWorld(const Scenario& sc, const RobotModel& robot, const PlantSpec& plant)
    : model_(robot), plant_(plant) {
  init_ode_once();
  world_ = dWorldCreate();
  dWorldSetGravity(world_, 0, 0, 0);            // planar: weight enters through the friction model
  dWorldSetQuickStepNumIterations(world_, 10);  // contacts are rare; the plane joints converge fast
  space_ = dHashSpaceCreate(nullptr);
  static_space_ = dHashSpaceCreate(nullptr);
  dSpaceSetCleanup(static_space_, 0);  // static geoms are destroyed through space_
  contacts_ = dJointGroupCreate(0);
  ray_ = dCreateRay(nullptr, 1.0);
  for (const auto& o : sc.obstacles) {
    std::vector<dGeomID> made;
    if (o.type == Obstacle::Type::box) {
      made.push_back(make_box(space_, o.center, o.size.x(), o.size.y(), o.yaw));
    } else if (o.type == Obstacle::Type::cylinder) {
      dGeomID g = dCreateCylinder(space_, o.radius, kHeight);  // axis along z
      dGeomSetPosition(g, o.center.x(), o.center.y(), 0.0);
      made.push_back(g);
    } else {
      for (std::size_t k = 1; k < o.points.size(); ++k) {
        const V2 a = o.points[k - 1], b = o.points[k], d = b - a;
        // extend each segment by half the thickness so that corners close
        made.push_back(
            make_box(space_, 0.5 * (a + b), d.norm() + o.thickness, o.thickness, std::atan2(d.y(), d.x())));
      }
    }
    for (dGeomID g : made) {
      // a second geom of the same shape in the static space, for the rays
      dGeomID r = nullptr;
      if (dGeomGetClass(g) == dBoxClass) {
        dVector3 len;
        dGeomBoxGetLengths(g, len);
        r = dCreateBox(static_space_, len[0], len[1], len[2]);
      } else {
        dReal rad, l;
        dGeomCylinderGetParams(g, &rad, &l);
        r = dCreateCylinder(static_space_, rad, l);
      }
      const dReal* p = dGeomGetPosition(g);
      dGeomSetPosition(r, p[0], p[1], p[2]);
      dGeomSetRotation(r, dGeomGetRotation(g));
    }
  }
}

PhysicsWorld::~PhysicsWorld() {
  dJointGroupDestroy(contacts_);
  dGeomDestroy(ray_);
  dSpaceSetCleanup(static_space_, 1);
  dSpaceDestroy(static_space_);
  dSpaceDestroy(space_);
  dWorldDestroy(world_);
}

std::size_t PhysicsWorld::add_robot(const Pose2<double>& pose) {
  Robot r;
  r.body = dBodyCreate(world_);
  dMass m;
  const double mass = model_.params.mass * (1.0 + plant_.load);
  dMassSetBoxTotal(&m, mass, model_.length, model_.width, model_.height);
  // yaw inertia from the URDF (scaled with the load)
  m.I[2 * 4 + 2] = model_.params.inertia_z * (1.0 + plant_.load);
  dBodySetMass(r.body, &m);
  dBodySetPosition(r.body, pose.p_W.x(), pose.p_W.y(), 0.0);
  dMatrix3 R;
  dRFromAxisAndAngle(R, 0, 0, 1, pose.theta);
  dBodySetRotation(r.body, R);
  r.geom = dCreateBox(space_, model_.length, model_.width, model_.height);
  dGeomSetBody(r.geom, r.body);
  dJointID plane = dJointCreatePlane2D(world_, nullptr);
  dJointAttach(plane, r.body, nullptr);
  robots_.push_back(r);
  dGeomSetData(r.geom, reinterpret_cast<void*>(robots_.size()));  // 1-based robot index
  return robots_.size() - 1;
}

V3 PhysicsWorld::pose(std::size_t i) const {
  const dReal* p = dBodyGetPosition(robots_[i].body);
  const dReal* R = dBodyGetRotation(robots_[i].body);
  return V3(p[0], p[1], std::atan2(R[4], R[0]));
}

V3 PhysicsWorld::velocity(std::size_t i) const {
  const dReal* v = dBodyGetLinearVel(robots_[i].body);
  const dReal* w = dBodyGetAngularVel(robots_[i].body);
  return V3(v[0], v[1], w[2]);
}

void PhysicsWorld::apply(std::size_t i, const V4& tau_wheels, const V3& tau_d_B) {
  const auto& p = model_.params;
  const V3 q = pose(i), qd = velocity(i);
  const Mat3<double> R = rotation3(q(2));
  const V3 v_B = R.transpose() * qd;
  // motor torque-speed limit: the available torque falls linearly to zero at the speed limit
  const V4 w = wheel_speeds(p, v_B);
  V4 tau = tau_wheels;
  for (int k = 0; k < 4; ++k) {
    if (tau(k) * w(k) > 0) tau(k) *= std::max(0.0, 1.0 - std::abs(w(k)) / p.max_wheel_speed);
    tau(k) = std::clamp(tau(k), -p.max_wheel_torque, p.max_wheel_torque);
  }
  V3 F_B = body_force(p, tau);
  // viscous (the nominal D of Eq. (5)) and smoothed Coulomb friction, in the body frame
  const double mass = p.mass * (1.0 + plant_.load);
  const double fc = plant_.coulomb * mass * kG;
  F_B(0) -= p.damping_lin * v_B(0) + fc * std::tanh(v_B(0) / 0.02);
  F_B(1) -= p.damping_lin * v_B(1) + fc * std::tanh(v_B(1) / 0.02);
  F_B(2) -= p.damping_yaw * v_B(2) + fc * 0.5 * (p.l_x + p.l_y) * std::tanh(v_B(2) / 0.05);
  F_B -= tau_d_B;  // Eq. (5): tau_d enters with the opposite sign of tau
  dBodyAddRelForce(robots_[i].body, F_B(0), F_B(1), 0.0);
  dBodyAddTorque(robots_[i].body, 0.0, 0.0, F_B(2));
}

void PhysicsWorld::near_callback(void* data, dGeomID a, dGeomID b) {
  auto* self = static_cast<PhysicsWorld*>(data);
  const dBodyID ba = dGeomGetBody(a), bb = dGeomGetBody(b);
  if (!ba && !bb) return;  // two obstacles
  dContact c[4];
  const int n = dCollide(a, b, 4, &c[0].geom, sizeof(dContact));
  if (n == 0) return;
  const bool robot_robot = ba && bb;
  for (dGeomID g : {a, b}) {
    const auto idx = reinterpret_cast<std::size_t>(dGeomGetData(g));
    if (idx == 0) continue;
    (robot_robot ? self->robots_[idx - 1].touched_robot : self->robots_[idx - 1].touched_obstacle) = true;
  }
  for (int k = 0; k < n; ++k) {
    c[k].surface.mode = dContactSoftCFM | dContactSoftERP | dContactApprox1;
    c[k].surface.mu = 0.3;
    c[k].surface.soft_cfm = 1e-5;
    c[k].surface.soft_erp = 0.3;
    dJointID j = dJointCreateContact(self->world_, self->contacts_, &c[k]);
    dJointAttach(j, ba, bb);
  }
}

void PhysicsWorld::step(double dt) {
  for (auto& r : robots_) r.touched_obstacle = r.touched_robot = false;
  dSpaceCollide(space_, this, &PhysicsWorld::near_callback);
  dWorldQuickStep(world_, dt);
  dJointGroupEmpty(contacts_);
}

void PhysicsWorld::ray_callback(void* data, dGeomID a, dGeomID b) {
  auto* self = static_cast<PhysicsWorld*>(data);
  dContactGeom c[1];
  if (dCollide(a, b, 1, c, sizeof(dContactGeom)) > 0 && c[0].depth < self->ray_best_)
    self->ray_best_ = c[0].depth;
}

void PhysicsWorld::scan(std::size_t i, const LidarSpec& spec, std::mt19937_64& rng,
                        std::vector<double>& ranges) {
  ranges.resize(std::size_t(spec.beams));
  const V3 q = pose(i);
  dGeomRaySetLength(ray_, spec.range);
  std::normal_distribution<double> noise(0.0, 1.0);
  const double inc = spec.fov / spec.beams;
  // broad phase for the other robots: a ray from q at angle a can only hit a footprint inside the
  // bounding circle of radius R around c if |a - bearing(c)| <= asin(R / |c - q|) (always when q
  // is inside the circle): the same hits as testing every robot, at a cost that does not grow
  // with the formation
  const double R = 0.5 * std::hypot(model_.length, model_.width) + 1e-6;
  in_view_.clear();
  for (std::size_t j = 0; j < robots_.size(); ++j) {
    if (j == i) continue;
    const dReal* c = dBodyGetPosition(robots_[j].body);
    const double dx = c[0] - q(0), dy = c[1] - q(1), d = std::hypot(dx, dy);
    if (d - R > spec.range) continue;
    if (d <= R)
      in_view_.push_back({0.0, 0.0, -2.0, robots_[j].geom});  // inside: every beam
    else
      in_view_.push_back({dx / d, dy / d, std::cos(std::asin(R / d) + 1e-9), robots_[j].geom});
  }
  for (int k = 0; k < spec.beams; ++k) {
    const double a = q(2) - 0.5 * spec.fov + k * inc;
    const double ca = std::cos(a), sa = std::sin(a);
    dGeomRaySet(ray_, q(0), q(1), 0.0, ca, sa, 0.0);
    ray_best_ = std::numeric_limits<double>::infinity();
    dSpaceCollide2(ray_, reinterpret_cast<dGeomID>(static_space_), this, &PhysicsWorld::ray_callback);
    for (const Bearing& b : in_view_)
      if (b.ux * ca + b.uy * sa >= b.cos_half) ray_callback(this, ray_, b.geom);
    double r = ray_best_;
    const double n = noise(rng);  // drawn for every beam, so that the stream does not depend on hits
    if (std::isfinite(r)) r = std::clamp(r + spec.noise * n, 0.0, spec.range);
    ranges[std::size_t(k)] = r < spec.range ? r : std::numeric_limits<double>::infinity();
  }
}

}  // namespace imavm::sim
