#include "imavm_sim/physics_world.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <mutex>

#include "imavm/perception/scan.hpp"

namespace imavm::sim {

namespace {
constexpr double kHeight = 1.0;  // obstacle height [m]
constexpr double kG = 9.81;

void init_ode_once() {
  static std::once_flag once;
  std::call_once(once, [] { dInitODE2(0); });
}

/// Geom data: robots are 1..n, moving obstacles kMoverTag + k, static obstacles 0.
constexpr std::size_t kMoverTag = std::size_t(1) << 30;
constexpr double kMoverMass = 80.0;  // a person, or a loaded cart [kg]
constexpr double kMoverGain = 5.0;   // how fast a moving obstacle is pulled back onto its track [1/s]

dGeomID make_box(dSpaceID space, const V2& c, double lx, double ly, double yaw) {
  dGeomID g = dCreateBox(space, lx, ly, kHeight);
  dGeomSetPosition(g, c.x(), c.y(), 0.0);
  dMatrix3 R;
  dRFromAxisAndAngle(R, 0, 0, 1, yaw);
  dGeomSetRotation(g, R);
  return g;
}
}  // namespace

PhysicsWorld::Shape PhysicsWorld::shape_of(dGeomID g) {
  Shape sh;
  const dReal* p = dGeomGetPosition(g);
  sh.c = V2(p[0], p[1]);
  if (dGeomGetClass(g) == dBoxClass) {
    dVector3 len;
    dGeomBoxGetLengths(g, len);
    const dReal* R = dGeomGetRotation(g);  // row-major 3x4: the body x axis is column 0
    sh.hx = 0.5 * len[0];
    sh.hy = 0.5 * len[1];
    sh.cos_yaw = R[0];
    sh.sin_yaw = R[4];
    sh.bound = std::hypot(sh.hx, sh.hy);
  } else {
    dReal rad, l;
    dGeomCylinderGetParams(g, &rad, &l);
    sh.r = sh.bound = rad;
  }
  return sh;
}

PhysicsWorld::PhysicsWorld(const Scenario& sc, const RobotModel& robot, const PlantSpec& plant)
    : model_(robot), plant_(plant) {
  init_ode_once();
  // QuickStep reorders the constraints at random from ODE's one process-wide generator: each world
  // starts it where a fresh process does, so that a run does not depend on what ran before it in
  // the same process (imavm_sim runs its scenarios one after another). Worlds step one at a time.
  dRandSetSeed(0);
  world_ = dWorldCreate();
  dWorldSetGravity(world_, 0, 0, 0);            // planar: weight enters through the friction model
  dWorldSetQuickStepNumIterations(world_, 10);  // contacts are rare; the plane joints converge fast
  robots_space_ = dSimpleSpaceCreate(nullptr);
  contacts_ = dJointGroupCreate(0);
  for (const auto& o : sc.obstacles) {
    std::vector<dGeomID> made;
    if (o.type == Obstacle::Type::box) {
      made.push_back(make_box(nullptr, o.center, o.size.x(), o.size.y(), o.yaw));
    } else if (o.type == Obstacle::Type::cylinder) {
      dGeomID g = dCreateCylinder(nullptr, o.radius, kHeight);  // axis along z
      dGeomSetPosition(g, o.center.x(), o.center.y(), 0.0);
      made.push_back(g);
    } else {
      for (const Box2& w : wall_boxes(o))
        made.push_back(make_box(nullptr, w.center, w.size.x(), w.size.y(), w.yaw));
    }
    for (dGeomID g : made) {  // the LiDAR's 2-D copy of the geom
      static_geoms_.push_back(g);
      statics_.push_back(shape_of(g));
    }
  }
  // moving obstacles: heavy planar bodies servoed to their tracks (drive_mover()), so that they push
  // robots but a robot caught between one and something else stops it rather than being crushed
  for (std::size_t k = 0; k < sc.movers.size(); ++k) {
    const Obstacle& o = sc.movers[k].shape;
    Mover m;
    m.body = dBodyCreate(world_);
    dMass mass;
    if (o.type == Obstacle::Type::box)
      dMassSetBoxTotal(&mass, kMoverMass, o.size.x(), o.size.y(), kHeight);
    else
      dMassSetCylinderTotal(&mass, kMoverMass, 3, o.radius, kHeight);
    dBodySetMass(m.body, &mass);
    m.geom = o.type == Obstacle::Type::box ? make_box(nullptr, V2::Zero(), o.size.x(), o.size.y(), 0.0)
                                           : dCreateCylinder(nullptr, o.radius, kHeight);
    dGeomSetBody(m.geom, m.body);
    m.yaw = o.type == Obstacle::Type::box ? o.yaw : 0.0;
    dBodySetPosition(m.body, o.center.x(), o.center.y(), 0.0);
    dMatrix3 R;
    dRFromAxisAndAngle(R, 0, 0, 1, m.yaw);
    dBodySetRotation(m.body, R);
    dJointAttach(dJointCreatePlane2D(world_, nullptr), m.body, nullptr);
    dGeomSetData(m.geom, reinterpret_cast<void*>(kMoverTag + k));
    m.shape = shape_of(m.geom);
    movers_.push_back(m);
  }
  std::vector<V2> centres;
  std::vector<double> radii;
  for (const Shape& sh : statics_) {
    centres.push_back(sh.c);
    radii.push_back(sh.bound);
  }
  statics_grid_ = DiscGrid(centres, radii);
}

PhysicsWorld::~PhysicsWorld() {
  dJointGroupDestroy(contacts_);
  for (dGeomID g : static_geoms_) dGeomDestroy(g);
  for (const Mover& m : movers_) dGeomDestroy(m.geom);
  dSpaceDestroy(robots_space_);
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
  r.geom = dCreateBox(robots_space_, model_.length, model_.width, model_.height);
  dGeomSetBody(r.geom, r.body);
  dJointID plane = dJointCreatePlane2D(world_, nullptr);
  dJointAttach(plane, r.body, nullptr);
  r.touched_movers.assign(movers_.size(), 0);
  r.onset_v.assign(movers_.size(), V2::Zero());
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
  const std::size_t da = reinterpret_cast<std::size_t>(dGeomGetData(a));
  const std::size_t db = reinterpret_cast<std::size_t>(dGeomGetData(b));
  auto is_robot = [](std::size_t d) { return d > 0 && d < kMoverTag; };
  for (const auto& [me, other] : {std::pair(da, db), std::pair(db, da)}) {
    if (!is_robot(me)) continue;
    Robot& r = self->robots_[me - 1];
    if (is_robot(other))
      r.touched_robot = true;
    else if (other >= kMoverTag) {
      char& t = r.touched_movers[other - kMoverTag];
      if (!t) {
        const dReal* v = dBodyGetLinearVel(r.body);
        r.onset_v[other - kMoverTag] = V2(v[0], v[1]);
      }
      t = 1;
    } else
      r.touched_obstacle = true;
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

void PhysicsWorld::place_mover(std::size_t k, const V2& p) {
  Mover& m = movers_[k];
  dBodySetPosition(m.body, p.x(), p.y(), 0.0);
  dBodySetLinearVel(m.body, 0.0, 0.0, 0.0);
  m.shape.c = p;
}

void PhysicsWorld::drive_mover(std::size_t k, const V2& p, const V2& v) {
  Mover& m = movers_[k];
  // its track's velocity, and back onto the track where a contact held it up (at most 1 m/s faster)
  V2 cmd = v + kMoverGain * (p - m.shape.c);
  const double limit = v.norm() + 1.0;
  if (cmd.norm() > limit) cmd *= limit / cmd.norm();
  dBodySetLinearVel(m.body, cmd.x(), cmd.y(), 0.0);
  dBodySetAngularVel(m.body, 0.0, 0.0, 0.0);  // it translates without turning
  dMatrix3 R;
  dRFromAxisAndAngle(R, 0, 0, 1, m.yaw);
  dBodySetRotation(m.body, R);
}

bool PhysicsWorld::take_mover_touch(std::size_t i, std::size_t k, V2& onset_v) {
  char& t = robots_[i].touched_movers[k];
  const bool touched = t != 0;
  if (touched) onset_v = robots_[i].onset_v[k];
  t = 0;
  return touched;
}

void PhysicsWorld::step(double dt) {
  for (auto& r : robots_) r.touched_obstacle = r.touched_robot = false;
  dSpaceCollide(robots_space_, this, &PhysicsWorld::near_callback);
  // each robot against the obstacles whose bounding discs meet its footprint's, in index order
  const double reach = 0.5 * std::hypot(model_.length, model_.width);
  for (const Robot& r : robots_) {
    const dReal* p = dBodyGetPosition(r.body);
    const V2 c(p[0], p[1]);
    near_.clear();
    statics_grid_.visit(c - V2::Constant(reach), c + V2::Constant(reach), [&](std::size_t k) {
      if ((statics_[k].c - c).norm() <= statics_[k].bound + reach) near_.push_back(k);
    });
    std::sort(near_.begin(), near_.end());
    for (std::size_t k : near_) near_callback(this, r.geom, static_geoms_[k]);
    for (const Mover& m : movers_)
      if ((m.shape.c - c).norm() <= m.shape.bound + reach) near_callback(this, r.geom, m.geom);
  }
  dWorldQuickStep(world_, dt);
  dJointGroupEmpty(contacts_);
  for (Mover& m : movers_) {
    const dReal* p = dBodyGetPosition(m.body);
    m.shape.c = V2(p[0], p[1]);
  }
}

namespace {
/// Distance along the ray o + t u (|u| = 1) to where it enters a shape, if that is within t_max;
/// +inf otherwise (0 from inside).
template <typename Shape>
double ray_hit(const Shape& s, const V2& o, const V2& u, double t_max) {
  const double dx = o.x() - s.c.x(), dy = o.y() - s.c.y();
  double t = std::numeric_limits<double>::infinity();
  if (s.r > 0) {  // |o + t u - c| = r
    const double b = u.x() * dx + u.y() * dy, cc = dx * dx + dy * dy - s.r * s.r;
    if (cc <= 0) return 0.0;
    const double disc = b * b - cc;
    if (disc < 0 || b > 0) return t;
    t = -b - std::sqrt(disc);
  } else {  // slabs in the rectangle's frame
    const double ox = s.cos_yaw * dx + s.sin_yaw * dy, oy = -s.sin_yaw * dx + s.cos_yaw * dy;
    const double ux = s.cos_yaw * u.x() + s.sin_yaw * u.y(), uy = -s.sin_yaw * u.x() + s.cos_yaw * u.y();
    double t_in = -std::numeric_limits<double>::infinity(), t_out = std::numeric_limits<double>::infinity();
    auto slab = [&](double oq, double uq, double h) {
      if (std::abs(uq) < 1e-15) return std::abs(oq) <= h;
      double a = (-h - oq) / uq, b = (h - oq) / uq;
      if (a > b) std::swap(a, b);
      t_in = std::max(t_in, a);
      t_out = std::min(t_out, b);
      return true;
    };
    if (!slab(ox, ux, s.hx) || !slab(oy, uy, s.hy) || t_in > t_out || t_out < 0) return t;
    t = std::max(t_in, 0.0);
  }
  return t <= t_max ? t : std::numeric_limits<double>::infinity();
}
}  // namespace

void PhysicsWorld::scan(std::size_t i, const LidarSpec& spec, std::mt19937_64& rng,
                        std::vector<double>& ranges) {
  const std::size_t n = std::size_t(spec.beams);
  ranges.assign(n, std::numeric_limits<double>::infinity());
  const V3 body = pose(i);
  const double cb = std::cos(body(2)), sb = std::sin(body(2));
  // the scanner's pose in W
  const V3 q(body(0) + cb * spec.x - sb * spec.y, body(1) + sb * spec.x + cb * spec.y, body(2) + spec.yaw);
  const V2 o(q(0), q(1));
  const double inc = spec.fov / spec.beams;
  if (spec.beams != dir_beams_ || spec.fov != dir_fov_) {  // body-frame directions, once per LiDAR
    beam_cos_.resize(n);
    beam_sin_.resize(n);
    for (std::size_t k = 0; k < n; ++k) {
      beam_cos_[k] = std::cos(-0.5 * spec.fov + double(k) * inc);
      beam_sin_[k] = std::sin(-0.5 * spec.fov + double(k) * inc);
    }
    dir_beams_ = spec.beams;
    dir_fov_ = spec.fov;
  }
  const double c = std::cos(q(2)), s = std::sin(q(2));
  // the beams' angles in the body frame, for the window search (the ranges are not read)
  ScanView<double> beams;
  beams.ranges = ranges.data();
  beams.count = n;
  beams.angle_min = -0.5 * spec.fov;
  beams.angle_increment = inc;
  // each shape within range is cast against the beams its bounding circle subtends (all of them
  // from inside it), widened by a beam: the intersection decides
  auto cast = [&](const Shape& sh) {
    const double dx = sh.c.x() - o.x(), dy = sh.c.y() - o.y(), d = std::hypot(dx, dy);
    if (d - sh.bound > spec.range) return;
    const double bearing = d > sh.bound ? std::atan2(dy, dx) - q(2) : 0.0;
    const double half = d > sh.bound ? std::asin(sh.bound / d) + inc : 4.0;  // >= pi: every beam
    for_each_beam_within(beams, bearing, half, [&](std::size_t k) {
      const V2 u(c * beam_cos_[k] - s * beam_sin_[k], s * beam_cos_[k] + c * beam_sin_[k]);
      const double t = ray_hit(sh, o, u, spec.range);
      if (t < ranges[k]) ranges[k] = t;
      return true;
    });
  };
  statics_grid_.visit(o - V2::Constant(spec.range), o + V2::Constant(spec.range),
                      [&](std::size_t k) { cast(statics_[k]); });
  for (const Mover& m : movers_) cast(m.shape);
  for (std::size_t j = 0; j < robots_.size(); ++j) {  // the other robots' footprints
    if (j == i) continue;
    const V3 p = pose(j);
    Shape sh;
    sh.c = V2(p(0), p(1));
    sh.hx = 0.5 * model_.length;
    sh.hy = 0.5 * model_.width;
    sh.cos_yaw = std::cos(p(2));
    sh.sin_yaw = std::sin(p(2));
    sh.bound = std::hypot(sh.hx, sh.hy);
    cast(sh);
  }
  std::normal_distribution<double> noise(0.0, 1.0);
  for (std::size_t k = 0; k < n; ++k) {
    double r = ranges[k];
    const double nk = noise(rng);  // drawn for every beam, so that the stream does not depend on hits
    if (std::isfinite(r)) r = std::clamp(r + spec.noise * nk, 0.0, spec.range);
    ranges[k] = r < spec.range ? r : std::numeric_limits<double>::infinity();
  }
}

}  // namespace imavm::sim
