#pragma once
/// @file physics_world.hpp
/// The ODE world of a scenario: static obstacles (box, cylinder, wall segments as boxes), moving
/// obstacles (heavy bodies servoed to their tracks), Mecanum robots as planar rigid
/// bodies (dPlane2D) driven through the wheel model, contacts between robots and obstacles and among
/// robots, and a 2-D LiDAR per robot.

#include <ode/ode.h>

#include <cstddef>
#include <random>
#include <vector>

#include "imavm/tracking/mecanum.hpp"
#include "imavm_sim/disc_grid.hpp"
#include "imavm_sim/robot_model.hpp"
#include "imavm_sim/scenario.hpp"

namespace imavm::sim {

using V3 = Vec3<double>;
using V4 = Vec4<double>;

/// Friction and disturbance of the simulated platform (what the controller does not model).
struct PlantSpec {
  double coulomb = 0.02;  ///< Coulomb friction as a fraction of the weight (per axis, smoothed)
  double load = 0.0;      ///< Extra mass as a fraction of the nominal mass
};

class PhysicsWorld {
 public:
  PhysicsWorld(const Scenario& sc, const RobotModel& robot, const PlantSpec& plant);
  ~PhysicsWorld();
  PhysicsWorld(const PhysicsWorld&) = delete;
  PhysicsWorld& operator=(const PhysicsWorld&) = delete;

  std::size_t add_robot(const Pose2<double>& pose);
  std::size_t robot_count() const { return robots_.size(); }

  /// Applies wheel torques [N m] (after the motor's torque-speed limit) plus the platform's
  /// viscous and Coulomb friction and a body-frame disturbance tau_d_B [N, N, N m] for the next step.
  void apply(std::size_t i, const V4& tau_wheels, const V3& tau_d_B);
  /// Collisions and one dWorldQuickStep.
  void step(double dt);

  V3 pose(std::size_t i) const;      ///< [x, y, theta] in W
  V3 velocity(std::size_t i) const;  ///< [xdot, ydot, thetadot] in W
  /// True when robot i touched an obstacle during the last step.
  bool touched_obstacle(std::size_t i) const { return robots_[i].touched_obstacle; }
  /// True when robot i touched another robot during the last step.
  bool touched_robot(std::size_t i) const { return robots_[i].touched_robot; }

  /// The moving obstacles (Scenario::movers, in order).
  std::size_t mover_count() const { return movers_.size(); }
  /// Puts moving obstacle k at p, at rest (W).
  void place_mover(std::size_t k, const V2& p);
  /// Drives moving obstacle k for the next step along its track: now at p moving at v (W). It is a
  /// heavy body (80 kg) with that velocity, plus 5 1/s of the way back to p where a contact held it
  /// up: it pushes robots, and a robot it pins against something stops it.
  void drive_mover(std::size_t k, const V2& p, const V2& v);
  /// Where moving obstacle k is (the physics' truth).
  V2 mover_position(std::size_t k) const { return movers_[k].shape.c; }
  /// True when robot i touched moving obstacle k in some step since the last call for (i, k) (a
  /// touch between two reads is not missed); `onset_v`: robot i's velocity (W) at the first of those
  /// steps, before the contact acted.
  bool take_mover_touch(std::size_t i, std::size_t k, V2& onset_v);

  /// Casts a LiDAR of robot i, at its pose on the robot: beams over [-fov/2, fov/2) about its x axis;
  /// "no return" = +inf. The robot's own chassis is not in its way (scan_merge.hpp drops the beams
  /// it would hide).
  void scan(std::size_t i, const LidarSpec& spec, std::mt19937_64& rng, std::vector<double>& ranges);

  const RobotModel& robot_model() const { return model_; }

 private:
  struct Robot {
    dBodyID body = nullptr;
    dGeomID geom = nullptr;
    bool touched_obstacle = false, touched_robot = false;
    std::vector<char> touched_movers;  ///< per moving obstacle: touched since take_mover_touch()
    std::vector<V2> onset_v;           ///< per moving obstacle: the velocity at the first such touch
  };
  static void near_callback(void* data, dGeomID a, dGeomID b);

  RobotModel model_;
  PlantSpec plant_;
  dWorldID world_ = nullptr;
  dSpaceID robots_space_ = nullptr;  ///< the robots (every pair tested)
  /// The obstacles' geoms, in no space: a step tests each robot against those whose bounding disc
  /// meets its own (statics_grid_), so the cost does not grow with what is far away.
  std::vector<dGeomID> static_geoms_;
  dJointGroupID contacts_ = nullptr;
  std::vector<Robot> robots_;
  /// The LiDAR's view of the world: each obstacle geom's footprint in the plane (the beams run at
  /// z = 0, inside every geom's height), a rectangle or a circle, with its bounding radius.
  struct Shape {
    V2 c = V2::Zero();
    double hx = 0, hy = 0, cos_yaw = 1, sin_yaw = 0;  ///< rectangle: half extents, orientation
    double r = 0;                                     ///< circle: radius (0: a rectangle)
    double bound = 0;                                 ///< radius of the bounding circle
  };
  static Shape shape_of(dGeomID g);  ///< a box or cylinder geom's footprint where it is
  std::vector<Shape> statics_;
  struct Mover {
    dBodyID body = nullptr;
    dGeomID geom = nullptr;
    double yaw = 0;  ///< held
    Shape shape;     ///< at the mover's current position
  };
  std::vector<Mover> movers_;
  DiscGrid statics_grid_;          ///< the statics' bounding discs: the broad phase of contacts and the LiDAR
  std::vector<std::size_t> near_;  ///< a step's candidate statics, reused
  std::vector<double> beam_cos_, beam_sin_;  ///< body-frame beam directions for dir_beams_, dir_fov_
  int dir_beams_ = -1;
  double dir_fov_ = 0;
};

}  // namespace imavm::sim
