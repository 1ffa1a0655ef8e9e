#include "imavm_sim/slave_station.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <optional>

#include "imavm/imavm.hpp"
#include "imavm_sim/movers.hpp"
#include "imavm_sim/physics_world.hpp"
#include "imavm_sim/robot_model.hpp"
#include "imavm_sim/run_log.hpp"
#include "imavm_sim/run_metrics.hpp"

namespace imavm::sim {

namespace {

SimParams finalized(const Scenario& sc, const RobotModel& model) {
  SimParams sp = sc.params;
  sp.follower.robot = model.params;
  // the safety filter guards the URDF's footprint
  sp.leader.safety.half_length = 0.5 * model.length;
  sp.leader.safety.half_width = 0.5 * model.width;
  sp.finalize();
  return sp;
}

std::vector<Pose2<double>> start_poses(const Scenario& sc) {
  std::vector<Pose2<double>> s(1 + sc.follower_offsets.size());
  s[0] = sc.leader_pose;
  for (std::size_t i = 0; i < sc.follower_offsets.size(); ++i) {
    s[1 + i].p_W = desired_position(sc.leader_pose.p_W, sc.leader_pose.theta, 1.0, sc.follower_offsets[i]);
    s[1 + i].theta = sc.leader_pose.theta;
  }
  return s;
}

FormationControllerParams<double> formation_params(const Scenario& sc, const SimParams& sp,
                                                   const RobotModel& model) {
  FormationControllerParams<double> p;
  p.leader = sp.leader;
  p.leader_tracker = sp.tracker;
  p.robot = model.params;
  p.follower = sp.follower;
  p.offsets = sc.follower_offsets;
  p.leader_heading = sc.leader_pose.theta;
  return p;
}

PlantSpec plant_spec(const Scenario& sc) {
  PlantSpec p;
  p.load = sc.load;
  return p;
}

RobotStationParams<double> station_params(const Scenario& sc, const SimParams& sp, const RobotModel& model) {
  RobotStationParams<double> p;
  p.formation = formation_params(sc, sp, model);
  p.control_ratio = int(std::lround(sc.physics_rate / sc.control_rate));
  return p;
}

}  // namespace

/// The ODE world as the robot station's robots: the LiDARs and the odometry (with the scenario's
/// noise) at the control rate, the wheel torques with the disturbance at the physics rate.
/// The ODE world as the robot station's robots: the LiDARs and the odometry (with the scenario's
/// noise) at the control rate, the wheel torques with the disturbance at the physics rate. The
/// station composes the parts: the world (physics and sensors), the core's RobotStation (control),
/// RunMetrics (the summary) and RunLog (the files).
struct SlaveStation::Impl final : FormationRobots<double> {
  Impl(const Scenario& s, std::mt19937_64& noise, const RunOptions& o)
      : sc(s),
        rng(noise),
        model(load_robot_model(sc.robot)),
        sp(finalized(sc, model)),
        dt(1.0 / sc.physics_rate),
        ratio(int(std::lround(sc.physics_rate / sc.control_rate))),
        n_f(sc.follower_offsets.size()),
        n(1 + n_f),
        world(sc, model, plant_spec(sc)),
        tracks(sc),
        metrics(sc, model, world),
        station(station_params(sc, sp, model), *this),
        rig(lidar_rig(sc, 0.5 * model.length, 0.5 * model.width)),
        steps(long(std::ceil(sc.duration / dt - 1e-9))) {
    const auto start = start_poses(sc);
    for (const auto& p : start) world.add_robot(p);
    station.reset(start.data());
    trail_slots = formation().trail_slots();
    for (std::size_t i = 0; i < n_f; ++i) slot.push_back(start[1 + i].p_W);
    slot_now.resize(n_f);
    for (const LidarSpec& l : rig) every.push_back(std::max(1, int(std::lround(sc.control_rate / l.rate))));
    ranges.assign(n, std::vector<std::vector<double>>(rig.size()));
    if (!centre()) {  // one merged centre scan per robot (scan_merge.hpp)
      std::vector<LidarMount<double>> mounts;
      for (const LidarSpec& l : rig)
        mounts.push_back({l.x, l.y, l.yaw, l.fov, std::size_t(l.beams), l.range, l.over_chassis});
      ScanMergeParams<double> mp;
      mp.beams = std::size_t(sc.merged_beams);
      mp.half_length = 0.5 * model.length;
      mp.half_width = 0.5 * model.width;
      mergers.assign(n, ScanMerger<double>(mounts, mp));
      merged.resize(n);
    }
    poses.resize(n);
    vels.resize(n);
    odom_p.resize(n);
    odom_v.resize(n);
    f_tau.assign(n, V3::Zero());
    v_ref.assign(n, V2::Zero());
    mover_p.resize(tracks.size());
    for (std::size_t k = 0; k < tracks.size(); ++k) world.place_mover(k, tracks.position(k));
    drive_movers();
    if (o.write) log.emplace(o.out_dir, sc.name, n, tracks.size(), o.row_tap);
    scan_tap = o.scan_tap;
  }

  Pose2<double> leader_pose() const {
    Pose2<double> p;
    p.p_W = poses[0].head<2>();
    p.theta = poses[0](2);
    return p;
  }

  /// One LiDAR at the centre facing forward over the full circle: its scan is the robot's.
  bool centre() const {
    return rig.size() == 1 && rig[0].x == 0.0 && rig[0].y == 0.0 && rig[0].yaw == 0.0 &&
           rig[0].fov >= 2 * pi<double>() - 1e-12;
  }
  ScanView<double> view(std::size_t i) const {
    if (!centre()) return merged[i];
    const LidarSpec& l = rig[0];
    return ScanView<double>{ranges[i][0].data(), ranges[i][0].size(), -0.5 * l.fov, l.fov / l.beams, l.range};
  }

  void set_braking(bool on) { station.set_braking(on); }
  const FormationController<double>& formation() const { return station.formation(); }

  // FormationRobots: the world's robots
  std::size_t size() const override { return n; }
  Actuation actuation() const override { return Actuation::wheel_torque; }
  bool sense(double t, ScanView<double>* sv, Pose2<double>* ps, V3* vs) override {
    const long tick = long(std::lround(t / dt)) / ratio;
    // every LiDAR sees the other robots too; the controllers drop those returns (“The robots are not
    // obstacles of each other's scans”)
    bool scanned = false;
    for (std::size_t i = 0; i < n; ++i)
      for (std::size_t k = 0; k < rig.size(); ++k)
        if (tick % every[k] == 0) {
          world.scan(i, rig[k], rng, ranges[i][k]);
          scanned = true;
        }
    if (scanned && !centre()) {
      const double* data[8];
      std::size_t counts[8];
      for (std::size_t i = 0; i < n; ++i) {
        for (std::size_t k = 0; k < rig.size(); ++k) {
          data[k] = ranges[i][k].data();
          counts[k] = ranges[i][k].size();
        }
        merged[i] = mergers[i].merge(data, counts);
      }
    }
    // odometry as the controllers see it (optional noise); the truth stays in poses/vels
    for (std::size_t i = 0; i < n; ++i) {
      odom_p[i] = poses[i];
      odom_v[i] = vels[i];
      if (sc.odom_noise > 0)
        odom_p[i] +=
            V3(sc.odom_noise * gauss(rng), sc.odom_noise * gauss(rng), 0.1 * sc.odom_noise * gauss(rng));
      if (sc.odom_vel_noise > 0)
        odom_v[i] += V3(sc.odom_vel_noise * gauss(rng), sc.odom_vel_noise * gauss(rng), 0.0);
      ps[i].p_W = odom_p[i].head<2>();
      ps[i].theta = odom_p[i](2);
      sv[i] = view(i);
      vs[i] = odom_v[i];
    }
    return true;
  }
  void apply_velocity(std::size_t, const V2&) override {}
  void joint_state(std::size_t i, V3& q, V3& qdot) override {
    q = poses[i];
    qdot = vels[i];
  }
  void apply_torque(std::size_t i, const TorqueOutput<double>& o) override {
    if (i > 0) f_tau[i] = o.tau_W;
    world.apply(i, o.tau_wheels,
                V3(sc.dist_force * gauss(rng), sc.dist_force * gauss(rng), sc.dist_torque * gauss(rng)));
  }

  Feedback control(double t, const V2& v_cmd_in, double cmd_stamp, const MasterTelemetry& m) {
    const bool brake = station.braking();
    const V2 v_cmd = brake ? V2::Zero() : v_cmd_in;
    Feedback fb = station.control(t, v_cmd, cmd_stamp, m);
    lo = formation().leader_output();
    if (!is_ok(lo.status))
      throw Error(std::string("leader controller rejected its input: ") + to_string(lo.status));
    const Pose2<double> lp = leader_pose();
    for (std::size_t i = 0; i < n_f; ++i) {
      if (!brake && trail_slots && formation().follower_output(i).p_d_W.allFinite())
        slot[i] = formation().follower_output(i).p_d_W;
      // the true slot: that of Eq. (16), or the slot on the leader's trail (“The followers' slots lie
      // along the leader's trail”)
      slot_now[i] =
          trail_slots ? slot[i] : desired_position(lp.p_W, lp.theta, lo.sigma, sc.follower_offsets[i]);
    }
    fb.leader = lp;                            // the operator watches the scene: the leader's true pose
    v_ref[0] = brake ? V2::Zero() : lo.v_L_W;  // what each robot was commanded (the log reads [1..n))
    for (std::size_t i = 1; i < n; ++i) v_ref[i] = station.reference(i);
    const double min_c = metrics.control_tick(
        {t, poses, slot_now, v_cmd, brake, lo, m.rtt, formation().escape_activations(), &v_ref});
    if (log) {
      log->write({t, poses, vels, v_cmd, m, lo, metrics.formation_errors(), f_tau, v_ref, min_c,
                  tracks.size() ? &mover_p : nullptr});
    }
    if (scan_tap) tap_scan(t);
    return fb;
  }

  /// The leader's P_aug and virtual links to RunOptions::scan_tap.
  void tap_scan(double t) {
    const LeaderController<double>& lc = formation().leader();
    const auto& pts = lc.augmented_points();
    const auto& links = lc.virtual_links();
    // sized once for the buffers' capacities: no allocation in the control step after the first
    if (scan_xy.capacity() < 2 * pts.capacity()) scan_xy.reserve(2 * pts.capacity());
    if (link_xy.capacity() < 4 * links.capacity()) link_xy.reserve(4 * links.capacity());
    scan_xy.resize(2 * pts.size());
    for (std::size_t i = 0; i < pts.size(); ++i) {
      scan_xy[2 * i] = pts[i].x();
      scan_xy[2 * i + 1] = pts[i].y();
    }
    link_xy.resize(4 * links.links);
    for (std::size_t k = 0; k < links.links; ++k) {
      link_xy[4 * k] = links.link_from[k].x();
      link_xy[4 * k + 1] = links.link_from[k].y();
      link_xy[4 * k + 2] = links.link_to[k].x();
      link_xy[4 * k + 3] = links.link_to[k].y();
    }
    scan_tap(t, scan_xy.data(), pts.size(), link_xy.data(), links.links);
  }

  void physics(double t) {
    station.physics(t);
    world.step(dt);
    metrics.physics_tick(t + dt);
    if (tracks.size()) {  // the moving obstacles, along their tracks for the next step
      tracks.advance(t + dt);
      drive_movers();
    }
  }

  void drive_movers() {
    for (std::size_t k = 0; k < tracks.size(); ++k) {
      world.drive_mover(k, tracks.position(k), tracks.velocity(k));
      mover_p[k] = world.mover_position(k);
    }
  }

  RunSummary finish(double wall, double lateral_effort, double min_passivity) {
    RunSummary& sum = metrics.finish(wall, lateral_effort, min_passivity);
    if (!log) return sum;
    sum.output_dir = log->commit(sum, sc.resolved, metrics.contacts());
    log.reset();
    return sum;
  }

  const Scenario& sc;
  std::mt19937_64& rng;
  std::normal_distribution<double> gauss{0.0, 1.0};
  RobotModel model;
  SimParams sp;
  double dt;
  int ratio;
  std::size_t n_f, n;
  PhysicsWorld world;
  MoverTracks tracks;                       ///< the moving obstacles' ground truth
  std::vector<V2> mover_p;                  ///< where they are, for the log
  decltype(RunOptions::scan_tap) scan_tap;  ///< the console's view of P_aug and the links
  std::vector<double> scan_xy, link_xy;     ///< their coordinates for it
  RunMetrics metrics;
  RobotStation<double> station;
  std::vector<LidarSpec> rig;  ///< every robot's LiDARs (lidar_rig())
  std::vector<int> every;      ///< control ticks between two scans of each
  long steps;
  std::vector<std::vector<std::vector<double>>> ranges;  ///< [robot][LiDAR] the last scan
  std::vector<ScanMerger<double>> mergers;               ///< per robot, unless centre()
  std::vector<ScanView<double>> merged;                  ///< per robot: the merged scan
  std::vector<V3> poses, vels, odom_p, odom_v;
  std::vector<V3> f_tau;  ///< each follower's generalized force of the last torque step (W)
  std::vector<V2>
      v_ref;  ///< each robot's commanded velocity ([0]: the leader's v_L), for the metrics and the log
  LeaderOutput<double> lo;
  /// each follower's latest slot on the trail (“The followers' slots lie along the leader's trail”)
  std::vector<V2> slot;
  std::vector<V2> slot_now;  ///< each follower's true slot at this tick
  bool trail_slots = false;
  std::optional<RunLog> log;
};

SlaveStation::SlaveStation(const Scenario& sc, std::mt19937_64& noise, const RunOptions& opt)
    : d_(std::make_unique<Impl>(sc, noise, opt)) {}
SlaveStation::~SlaveStation() = default;

double SlaveStation::dt() const { return d_->dt; }
long SlaveStation::steps() const { return d_->steps; }
int SlaveStation::control_ratio() const { return d_->ratio; }
std::size_t SlaveStation::robots() const { return d_->n; }
bool SlaveStation::done(double t) const { return d_->metrics.done(t); }
void SlaveStation::sense() {
  for (std::size_t i = 0; i < d_->n; ++i) {
    d_->poses[i] = d_->world.pose(i);
    d_->vels[i] = d_->world.velocity(i);
  }
}
Pose2<double> SlaveStation::leader_pose() const { return d_->leader_pose(); }
RobotState SlaveStation::robot(std::size_t i) const {
  return RobotState{d_->poses.at(i), d_->vels.at(i), d_->metrics.in_contact(i)};
}
double SlaveStation::sigma() const { return d_->lo.sigma; }
Mode SlaveStation::mode() const { return d_->lo.mode; }
const LeaderOutput<double>& SlaveStation::leader_output() const { return d_->lo; }
const RunSummary& SlaveStation::summary() const { return d_->metrics.summary(); }
Feedback SlaveStation::control(double t, const V2& v_cmd, double cmd_stamp, const MasterTelemetry& m) {
  return d_->control(t, v_cmd, cmd_stamp, m);
}
void SlaveStation::set_braking(bool on) { d_->set_braking(on); }
bool SlaveStation::braking() const { return d_->station.braking(); }
void SlaveStation::physics(double t) { d_->physics(t); }
RunSummary SlaveStation::finish(double wall, double lateral_effort, double min_passivity) {
  return d_->finish(wall, lateral_effort, min_passivity);
}

}  // namespace imavm::sim
