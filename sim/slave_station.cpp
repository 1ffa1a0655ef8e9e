#include "imavm_sim/slave_station.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <limits>

#include "imavm/imavm.hpp"
#include "imavm_sim/clearance.hpp"
#include "imavm_sim/input_error.hpp"
#include "imavm_sim/physics_world.hpp"
#include "imavm_sim/robot_model.hpp"

namespace fs = std::filesystem;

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

/// What a control tick's leader block of signals.csv is read from.
struct Tick {
  const V2& v_cmd;           ///< the delayed command the leader used
  const MasterTelemetry& m;  ///< what the master measured
  const LeaderOutput<double>& lo;
  V2 leader_err;  ///< the leader's velocity against v_L
};

/// The leader's block of signals.csv, each column's name beside its value: the header and every
/// row are written from this one table.
struct LeaderColumn {
  const char* name;
  double (*value)(const Tick&);
};
using TickRef = const Tick&;
const LeaderColumn kLeaderColumns[] = {
    {"intent_long", [](TickRef k) { return k.m.intent.x(); }},
    {"intent_lat", [](TickRef k) { return k.m.intent.y(); }},
    {"cmd_long", [](TickRef k) { return k.v_cmd.x(); }},
    {"cmd_lat", [](TickRef k) { return k.v_cmd.y(); }},
    {"vL_x", [](TickRef k) { return k.lo.v_L_W.x(); }},
    {"vL_y", [](TickRef k) { return k.lo.v_L_W.y(); }},
    {"mode", [](TickRef k) { return double(k.lo.mode); }},
    {"k_chi", [](TickRef k) { return double(k.lo.k_chi); }},
    {"omega_index", [](TickRef k) { return k.lo.omega; }},
    {"lambda_stagnation", [](TickRef k) { return k.lo.lambda_stagnation; }},
    {"lambda_conflict", [](TickRef k) { return k.lo.lambda_conflict; }},
    {"D_lock", [](TickRef k) { return k.lo.D_lock; }},
    {"alpha", [](TickRef k) { return k.lo.alpha; }},
    {"sigma", [](TickRef k) { return k.lo.sigma; }},
    {"F_avoid_x", [](TickRef k) { return k.lo.haptic.F_avoid_B.x(); }},
    {"F_avoid_y", [](TickRef k) { return k.lo.haptic.F_avoid_B.y(); }},
    {"F_guide_x", [](TickRef k) { return k.lo.haptic.F_guide_B.x(); }},
    {"F_guide_y", [](TickRef k) { return k.lo.haptic.F_guide_B.y(); }},
    {"F_master_x", [](TickRef k) { return k.m.f_m.x(); }},
    {"F_master_y", [](TickRef k) { return k.m.f_m.y(); }},
    {"rtt", [](TickRef k) { return k.m.rtt; }},
    {"passivity_margin", [](TickRef k) { return k.m.passivity_margin; }},
    {"leader_err_x", [](TickRef k) { return k.leader_err.x(); }},
    {"leader_err_y", [](TickRef k) { return k.leader_err.y(); }},
};

/// Every robot's block of signals.csv (leader_x, ..., f1_x, ...): name suffix and value.
struct RobotTick {
  const V3& pose;  ///< [x, y, theta] (W), the truth
  const V3& vel;   ///< [vx, vy, omega] (W), the truth
};
struct RobotColumn {
  const char* suffix;
  double (*value)(const RobotTick&);
};
const RobotColumn kRobotColumns[] = {
    {"x", [](const RobotTick& r) { return r.pose(0); }},
    {"y", [](const RobotTick& r) { return r.pose(1); }},
    {"theta", [](const RobotTick& r) { return r.pose(2); }},
    {"vx", [](const RobotTick& r) { return r.vel(0); }},
    {"vy", [](const RobotTick& r) { return r.vel(1); }},
    {"omega", [](const RobotTick& r) { return r.vel(2); }},
};

/// Every follower's block after the leader's (f1_formation_err, ...).
struct FollowerTick {
  double formation_err;  ///< to its slot [m]
  const V3& tau;         ///< the torque loop's generalized force (W)
  V2 v_ref;  ///< the reference its torque loop tracks (after the safety filter); zero while braking
};
struct FollowerColumn {
  const char* suffix;
  double (*value)(const FollowerTick&);
};
const FollowerColumn kFollowerColumns[] = {
    {"formation_err", [](const FollowerTick& f) { return f.formation_err; }},
    {"tau_x", [](const FollowerTick& f) { return f.tau(0); }},
    {"tau_y", [](const FollowerTick& f) { return f.tau(1); }},
    {"vref_x", [](const FollowerTick& f) { return f.v_ref.x(); }},
    {"vref_y", [](const FollowerTick& f) { return f.v_ref.y(); }},
};

RobotStationParams<double> station_params(const Scenario& sc, const SimParams& sp, const RobotModel& model) {
  RobotStationParams<double> p;
  p.formation = formation_params(sc, sp, model);
  p.control_ratio = int(std::lround(sc.physics_rate / sc.control_rate));
  return p;
}

}  // namespace

std::size_t signals_columns(std::size_t robots) {
  return 1 + std::size(kRobotColumns) * robots + std::size(kLeaderColumns) +
         std::size(kFollowerColumns) * (robots - 1) + 1;
}

/// The ODE world as the robot station's robots: the LiDARs and the odometry (with the scenario's
/// noise) at the control rate, the wheel torques with the disturbance at the physics rate.
struct SlaveStation::Impl final : FormationRobots<double> {
  Impl(const Scenario& s, std::mt19937_64& noise, const RunOptions& o)
      : sc(s),
        opt(o),
        rng(noise),
        model(load_robot_model(sc.robot)),
        sp(finalized(sc, model)),
        dt(1.0 / sc.physics_rate),
        ratio(int(std::lround(sc.physics_rate / sc.control_rate))),
        lidar_every(std::max(1, int(std::lround(sc.control_rate / sc.lidar_rate)))),
        n_f(sc.follower_offsets.size()),
        n(1 + n_f),
        world(sc, model, plant_spec(sc)),
        clearance(sc, model),
        station(station_params(sc, sp, model), *this),
        lidar{sc.lidar_beams, sc.lidar_range, sc.lidar_noise, sc.lidar_fov},
        beam_inc(sc.lidar_fov / sc.lidar_beams),
        beam_min(-0.5 * sc.lidar_fov),
        stop_at(sc.duration),
        steps(long(std::ceil(sc.duration / dt - 1e-9))) {
    const auto start = start_poses(sc);
    for (const auto& p : start) world.add_robot(p);
    station.reset(start.data());
    trail_slots = formation().trail_slots();
    for (std::size_t i = 0; i < n_f; ++i) slot.push_back(start[1 + i].p_W);
    ranges.resize(n);
    poses.resize(n);
    vels.resize(n);
    odom_p.resize(n);
    odom_v.resize(n);
    in_collision.assign(n, false);
    obstacle_contact.assign(n, false);
    pair_contact.assign(n * n, false);
    progress.assign(std::size_t(std::lround(10.0 * sc.control_rate)) + 1, sc.leader_pose.p_W);
    footprint_radius = 0.5 * std::hypot(model.length, model.width);
    f_err.assign(n, 0.0);
    f_tau.assign(n, V3::Zero());
    sum.scenario = sc.name;
    sum.controller = sc.controller.name;
    sum.min_clearance_m = std::numeric_limits<double>::infinity();
    sum.min_clearance_leader_m = sum.min_clearance_followers_m = sum.min_robot_separation_m =
        std::numeric_limits<double>::infinity();
    last_leader = sc.leader_pose.p_W;
    if (opt.write) open_log();
  }

  void open_log() {
    final_dir = fs::path(opt.out_dir) / sc.name;
    tmp_dir = fs::path(opt.out_dir) / ("." + sc.name + ".tmp");
    std::error_code ec;
    fs::create_directories(opt.out_dir, ec);
    fs::remove_all(tmp_dir, ec);
    if (!fs::create_directories(tmp_dir, ec))
      throw InputError("--out " + opt.out_dir + ": cannot create the output directory " + tmp_dir.string() +
                       ": " + ec.message());
    csv.open(tmp_dir / "signals.csv");
    if (!csv)
      throw InputError("--out " + opt.out_dir + ": cannot write " + (tmp_dir / "signals.csv").string());
    csv << "t";
    for (std::size_t i = 0; i < n; ++i) {
      const std::string r = i == 0 ? "leader" : "f" + std::to_string(i);
      for (const RobotColumn& c : kRobotColumns) csv << "," << r << "_" << c.suffix;
    }
    for (const LeaderColumn& c : kLeaderColumns) csv << "," << c.name;
    for (std::size_t i = 1; i < n; ++i)
      for (const FollowerColumn& c : kFollowerColumns) csv << ",f" << i << "_" << c.suffix;
    csv << ",min_clearance\n";
    {
      // removed when the run finishes; after a kill it says what the directory holds
      std::ofstream mark(tmp_dir / "PARTIAL");
      mark << "This run did not finish (the process was killed or stopped): signals.csv is valid up to its\n"
              "last complete line, written at most one simulated second before the end; summary.json is "
              "missing.\n";
    }
    log_open = true;
  }

  Pose2<double> leader_pose() const {
    Pose2<double> p;
    p.p_W = poses[0].head<2>();
    p.theta = poses[0](2);
    return p;
  }

  ScanView<double> view(std::size_t i) const {
    return ScanView<double>{ranges[i].data(), ranges[i].size(), beam_min, beam_inc, sc.lidar_range};
  }

  void set_braking(bool on) { station.set_braking(on); }
  const FormationController<double>& formation() const { return station.formation(); }

  // FormationRobots: the world's robots
  std::size_t size() const override { return n; }
  Actuation actuation() const override { return Actuation::wheel_torque; }
  bool sense(double t, ScanView<double>* sv, Pose2<double>* ps, V3* vs) override {
    const long tick = long(std::lround(t / dt)) / ratio;
    if (tick % lidar_every == 0) {
      // every LiDAR sees the other robots too; the controllers drop those returns (“The robots are not
      // obstacles of each other's scans”)
      for (std::size_t i = 0; i < n; ++i) world.scan(i, lidar, rng, ranges[i]);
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
    sum.escape_activations = formation().escape_activations();
    const Pose2<double> lp = leader_pose();
    for (std::size_t i = 0; i < n_f; ++i) {
      if (!brake && trail_slots && formation().follower_output(i).p_d_W.allFinite())
        slot[i] = formation().follower_output(i).p_d_W;
      // true formation error: to the slot of Eq. (16), or to the slot on the leader's trail (“The followers'
      // slots lie along the leader's trail”)
      const V2 pd =
          trail_slots ? slot[i] : desired_position(lp.p_W, lp.theta, lo.sigma, sc.follower_offsets[i]);
      f_err[1 + i] = (pd - poses[1 + i].head<2>()).norm();
      formation_sq += f_err[1 + i] * f_err[1 + i];
      ++formation_samples;
    }
    fb.leader = lp;  // the operator watches the scene: the leader's true pose

    // metrics
    const double min_c = update_contacts(v_cmd, brake);
    sum.min_clearance_m = std::min(sum.min_clearance_m, min_c);
    sum.max_haptic_force_n = std::max(sum.max_haptic_force_n, lo.haptic.F_final_B.norm());
    sum.sigma_min = std::min(sum.sigma_min, lo.sigma);
    sum.max_rtt_s = std::max(sum.max_rtt_s, m.rtt);
    path_len += (lp.p_W - last_leader).norm();
    last_leader = lp.p_W;
    if (sc.has_goal && !sum.success && (lp.p_W - sc.goal).norm() <= sc.goal_radius) {
      sum.success = true;
      sum.time_to_goal_s = t;
      if (!(sc.formation_tolerance > 0.0)) stop_at = std::min(sc.duration, t + 2.0);
    }
    // goal.formation_tolerance: the run lasts until the formation has arrived too (every follower
    // within the tolerance of its slot, none split from the leader), then 2 s
    if (sum.success && sc.formation_tolerance > 0.0 && sum.formation_arrival_s < 0.0 &&
        !(split_stretch_s > 0.0) &&
        std::all_of(f_err.begin() + 1, f_err.end(), [&](double e) { return e <= sc.formation_tolerance; })) {
      sum.formation_arrival_s = t;
      stop_at = std::min(sc.duration, t + 2.0);
    }
    if (log_open) write_row(t, v_cmd, m, min_c);
    return fb;
  }

  /// Clearance, contact onsets, stuck and split time at this control tick; returns the smallest
  /// clearance of any robot to anything.
  double update_contacts(const V2& v_cmd, bool brake) {
    const double inf = std::numeric_limits<double>::infinity();
    const double tick = 1.0 / sc.control_rate;
    double min_c = inf;
    for (std::size_t i = 0; i < n; ++i) {
      const double co = clearance.obstacle_clearance(poses[i]);
      const bool hit = co <= 0.0 || world.touched_obstacle(i);
      if (hit && !obstacle_contact[i])
        ++(i == 0 ? sum.contacts_leader_obstacle : sum.contacts_follower_obstacle);
      obstacle_contact[i] = hit;
      double& worst = i == 0 ? sum.min_clearance_leader_m : sum.min_clearance_followers_m;
      worst = std::min(worst, co);
      min_c = std::min(min_c, co);
      for (std::size_t j = i + 1; j < n; ++j) {
        const double centres = (poses[j].head<2>() - poses[i].head<2>()).norm();
        const double sep = centres > 2 * footprint_radius + 1.0 ? centres - 2 * footprint_radius
                                                                : clearance.separation(poses[i], poses[j]);
        const bool touch = sep <= 0.0;
        if (touch && !pair_contact[i * n + j]) ++sum.contacts_robot_robot;
        pair_contact[i * n + j] = touch;
        sum.min_robot_separation_m = std::min(sum.min_robot_separation_m, sep);
        min_c = std::min(min_c, sep);
      }
    }
    for (std::size_t i = 0; i < n; ++i) in_collision[i] = obstacle_contact[i];
    for (std::size_t i = 0; i < n; ++i)
      for (std::size_t j = i + 1; j < n; ++j)
        if (pair_contact[i * n + j]) in_collision[i] = in_collision[j] = true;
    sum.collisions = sum.contacts_leader_obstacle + sum.contacts_follower_obstacle + sum.contacts_robot_robot;
    // progress checker: net displacement over the last 10 s
    const V2 p = poses[0].head<2>();
    const bool full = progress_count >= progress.size();
    const V2 old = progress[progress_head];
    progress[progress_head] = p;
    progress_head = (progress_head + 1) % progress.size();
    ++progress_count;
    if (full && !brake && v_cmd.norm() > 0.05 && (p - old).norm() < 0.5) sum.stuck_time_s += tick;
    bool split = false;
    for (std::size_t i = 1; i < n && !split; ++i) split = clearance.segment_blocked(poses[i].head<2>(), p);
    split_stretch_s = split ? split_stretch_s + tick : 0.0;
    if (split) sum.formation_split_s += tick;
    sum.formation_rejoin_s = std::max(sum.formation_rejoin_s, split_stretch_s);
    return min_c;
  }

  /// Appends "v," to the row (the last ',' becomes the newline).
  void put(double v) {
    append_number(row_, v);
    row_ += ',';
  }

  void write_row(double t, const V2& v_cmd, const MasterTelemetry& m, double min_c) {
    // one buffer for every row: its capacity is kept, so a row allocates nothing after the first
    row_.clear();
    put(t);
    for (std::size_t i = 0; i < n; ++i)
      for (const RobotColumn& c : kRobotColumns) put(c.value(RobotTick{poses[i], vels[i]}));
    const Tick tick{v_cmd, m, lo, vels[0].head<2>() - lo.v_L_W};
    for (const LeaderColumn& c : kLeaderColumns) put(c.value(tick));
    for (std::size_t i = 1; i < n; ++i) {
      const FollowerTick f{f_err[i], f_tau[i], station.reference(i)};
      for (const FollowerColumn& c : kFollowerColumns) put(c.value(f));
    }
    put(min_c);
    row_.back() = '\n';
    csv << row_;
    if (t >= next_flush_) {  // whole lines reach the file at least once per simulated second
      csv.flush();
      next_flush_ = t + 1.0;
    }
  }

  void physics(double t) {
    station.physics(t);
    world.step(dt);
    sum.sim_time_s = t + dt;
  }

  RunSummary finish(double wall, double lateral_effort, double min_passivity) {
    sum.formation_rms_m = formation_samples > 0 ? std::sqrt(formation_sq / double(formation_samples)) : 0.0;
    sum.mean_speed_mps = sum.sim_time_s > 0 ? path_len / sum.sim_time_s : 0.0;
    sum.operator_lateral_effort = lateral_effort;
    sum.min_passivity_margin_j = min_passivity;
    sum.wall_time_s = wall;
    sum.real_time_factor = wall > 0 ? sum.sim_time_s / wall : 0.0;
    if (!log_open) return sum;
    csv.close();
    {
      std::error_code mark_ec;
      fs::remove(tmp_dir / "PARTIAL", mark_ec);
    }
    if (!csv) throw Error("writing " + (tmp_dir / "signals.csv").string() + " failed");
    {
      std::ofstream js(tmp_dir / "summary.json");
      js << summary_json(sum);
      YAML::Emitter e;
      e.SetDoublePrecision(12);  // 0.3, not 0.29999999999999999
      e << sc.resolved;
      std::ofstream ys(tmp_dir / "scenario.yaml");
      ys << "# resolved scenario: every key with the value this run used\n" << e.c_str() << "\n";
      if (!js || !ys) throw Error("writing the run's files in " + tmp_dir.string() + " failed");
    }
    std::error_code ec;
    fs::remove_all(final_dir, ec);
    fs::rename(tmp_dir, final_dir, ec);
    if (ec)
      throw Error("cannot move " + tmp_dir.string() + " to " + final_dir.string() + ": " + ec.message());
    log_open = false;
    sum.output_dir = final_dir.string();
    return sum;
  }

  ~Impl() {
    if (log_open) {  // not finished: leave nothing half-written
      csv.close();
      std::error_code ec;
      fs::remove_all(tmp_dir, ec);
    }
  }

  double next_flush_ = 1.0;
  const Scenario& sc;
  RunOptions opt;
  std::mt19937_64& rng;
  std::normal_distribution<double> gauss{0.0, 1.0};
  RobotModel model;
  SimParams sp;
  double dt;
  int ratio, lidar_every;
  std::size_t n_f, n;
  PhysicsWorld world;
  ClearanceMonitor clearance;
  RobotStation<double> station;
  LidarSpec lidar;
  double beam_inc, beam_min;
  double stop_at;
  long steps;
  std::vector<std::vector<double>> ranges;
  std::vector<V3> poses, vels, odom_p, odom_v;
  std::vector<bool> in_collision;      ///< per robot: touching an obstacle or another robot now
  std::vector<bool> obstacle_contact;  ///< per robot: touching an obstacle now
  std::vector<bool> pair_contact;      ///< [i * n + j], i < j: robots i and j touching now
  std::vector<V2> progress;            ///< leader positions of the last 10 s (ring)
  std::size_t progress_head = 0, progress_count = 0;
  double footprint_radius = 0;
  std::vector<double> f_err;
  std::vector<V3> f_tau;
  LeaderOutput<double> lo;
  RunSummary sum;
  double formation_sq = 0;
  std::vector<V2>
      slot;  ///< each follower's latest slot (“The followers' slots lie along the leader's trail”)
  bool trail_slots = false;
  long formation_samples = 0;
  double split_stretch_s = 0;  ///< the split stretch in progress [s] (> 0: split at the last tick)
  double path_len = 0;
  V2 last_leader;
  fs::path final_dir, tmp_dir;
  std::ofstream csv;
  std::string row_;
  bool log_open = false;
};

SlaveStation::SlaveStation(const Scenario& sc, std::mt19937_64& noise, const RunOptions& opt)
    : d_(std::make_unique<Impl>(sc, noise, opt)) {}
SlaveStation::~SlaveStation() = default;

double SlaveStation::dt() const { return d_->dt; }
long SlaveStation::steps() const { return d_->steps; }
int SlaveStation::control_ratio() const { return d_->ratio; }
std::size_t SlaveStation::robots() const { return d_->n; }
bool SlaveStation::done(double t) const { return t >= d_->stop_at; }
void SlaveStation::sense() {
  for (std::size_t i = 0; i < d_->n; ++i) {
    d_->poses[i] = d_->world.pose(i);
    d_->vels[i] = d_->world.velocity(i);
  }
}
Pose2<double> SlaveStation::leader_pose() const { return d_->leader_pose(); }
RobotState SlaveStation::robot(std::size_t i) const {
  return RobotState{d_->poses.at(i), d_->vels.at(i), d_->in_collision.at(i)};
}
double SlaveStation::sigma() const { return d_->lo.sigma; }
Mode SlaveStation::mode() const { return d_->lo.mode; }
const LeaderOutput<double>& SlaveStation::leader_output() const { return d_->lo; }
const RunSummary& SlaveStation::summary() const { return d_->sum; }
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
