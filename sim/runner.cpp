#include "imavm_sim/runner.hpp"

#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <random>
#include <sstream>

#include "imavm/imavm.hpp"
#include "imavm_sim/clearance.hpp"
#include "imavm_sim/input_error.hpp"
#include "imavm_sim/physics_world.hpp"
#include "imavm_sim/robot_model.hpp"

namespace fs = std::filesystem;

namespace imavm::sim {

namespace {

/// What travels back from the slave to the master.
struct Feedback {
  V2 F = V2::Zero();  ///< F_final of Eq. (44), body frame [N]
  Mode mode = Mode::assist;
  double echo_stamp = -1;  ///< stamp of the command the slave used (for the RTT)
};

/// The operator: intent in the leader's body frame [v_long, v_lat].
class OperatorModel {
 public:
  OperatorModel(const OperatorSpec& spec, std::uint64_t seed)
      : spec_(spec), rng_(seed ^ 0x9E3779B97F4A7C15ull) {}
  V2 intent(double t, const Pose2<double>& leader, const V2& felt_B) {
    if (spec_.type == OperatorSpec::Type::script) {
      V2 v = spec_.commands.front().v;
      for (const auto& c : spec_.commands)
        if (c.t <= t + 1e-9) v = c.v;
      return v;
    }
    // goal operator: re-decides every reaction_time, steering towards the goal and yielding to the
    // force it feels (sideways along it), with noise
    if (t >= next_decision_) {
      next_decision_ = t + std::max(spec_.reaction_time, 1e-3);
      const V2 d = rotation(leader.theta).transpose() * (spec_.goal - leader.p_W);
      const double dist = d.norm();
      const V2 dir = dist > 1e-6 ? V2(d / dist) : V2::UnitX();
      V2 v = dir * spec_.speed * std::min(1.0, dist / 1.0);
      // yields sideways: the component of the felt force across the way to the goal
      v += spec_.force_yield * (felt_B - felt_B.dot(dir) * dir);
      std::normal_distribution<double> n(0.0, spec_.noise);
      v += V2(n(rng_), n(rng_));
      held_ = saturate_norm(v, 2.0 * spec_.speed);
    }
    return held_;
  }

 private:
  OperatorSpec spec_;
  std::mt19937_64 rng_;
  double next_decision_ = 0;
  V2 held_ = V2::Zero();
};

std::string fmt(double v) {
  char b[32];
  std::snprintf(b, sizeof b, "%.6g", std::abs(v) < 1e-12 ? 0.0 : v);
  return b;
}

}  // namespace

std::string summary_json(const RunSummary& s) {
  std::ostringstream o;
  auto num = [&](double v) { return std::isfinite(v) ? fmt(v) : std::string("null"); };
  o << "{\n";
  o << "  \"scenario\": \"" << s.scenario << "\",\n";
  o << "  \"controller\": \"" << s.controller << "\",\n";
  o << "  \"success\": " << (s.success ? "true" : "false") << ",\n";
  o << "  \"time_to_goal_s\": " << (s.time_to_goal_s < 0 ? "null" : num(s.time_to_goal_s)) << ",\n";
  o << "  \"collisions\": " << s.collisions << ",\n";
  o << "  \"min_clearance_m\": " << num(s.min_clearance_m) << ",\n";
  o << "  \"formation_rms_m\": " << num(s.formation_rms_m) << ",\n";
  o << "  \"escape_activations\": " << s.escape_activations << ",\n";
  o << "  \"max_haptic_force_n\": " << num(s.max_haptic_force_n) << ",\n";
  o << "  \"operator_lateral_effort\": " << num(s.operator_lateral_effort) << ",\n";
  o << "  \"mean_speed_mps\": " << num(s.mean_speed_mps) << ",\n";
  o << "  \"sigma_min\": " << num(s.sigma_min) << ",\n";
  o << "  \"min_passivity_margin_j\": " << num(s.min_passivity_margin_j) << ",\n";
  o << "  \"max_rtt_s\": " << num(s.max_rtt_s) << ",\n";
  o << "  \"sim_time_s\": " << num(s.sim_time_s) << ",\n";
  o << "  \"wall_time_s\": " << num(s.wall_time_s) << ",\n";
  o << "  \"real_time_factor\": " << num(s.real_time_factor) << "\n";
  o << "}\n";
  return o.str();
}

RunSummary run_scenario(const Scenario& sc, const RunOptions& opt) {
  const auto wall0 = std::chrono::steady_clock::now();
  const RobotModel model = load_robot_model(sc.robot);
  SimParams sp = sc.params;
  sp.follower.robot = model.params;
  sp.finalize();

  const double dt = 1.0 / sc.physics_rate;
  const int ratio = int(std::lround(sc.physics_rate / sc.control_rate));
  const int lidar_every = std::max(1, int(std::lround(sc.control_rate / sc.lidar_rate)));
  const std::size_t n_f = sc.follower_offsets.size();
  const std::size_t n = 1 + n_f;

  PlantSpec plant;
  plant.load = sc.load;
  PhysicsWorld world(sc, model, plant);
  std::vector<Pose2<double>> start(n);
  start[0] = sc.leader_pose;
  for (std::size_t i = 0; i < n_f; ++i) {
    start[1 + i].p_W =
        desired_position(sc.leader_pose.p_W, sc.leader_pose.theta, 1.0, sc.follower_offsets[i]);
    start[1 + i].theta = sc.leader_pose.theta;
  }
  for (const auto& p : start) world.add_robot(p);
  ClearanceMonitor clearance(sc, model);

  // controllers
  LeaderController<double> leader(sp.leader);
  VelocityTracker<double> leader_tracker(sp.tracker, model.params);
  leader_tracker.reset(sc.leader_pose.theta);
  std::vector<FollowerController<double>> followers;
  followers.reserve(n_f);
  for (std::size_t i = 0; i < n_f; ++i) {
    FollowerParams<double> fp = sp.follower;
    fp.offset = sc.follower_offsets[i];
    followers.emplace_back(fp);
    followers.back().reset(start[1 + i]);
  }
  // master side
  TeleopMapping<double> mapping(sp.teleop);
  MasterDevice<double> device(sp.master);
  SmithPredictor<double> smith(sp.smith, sp.master, dt);
  DampingInjection<double> injection(sp.damping, sp.master);
  PassivityObserver<double> passivity(sp.master);
  passivity.reset();
  OperatorModel op(sc.op, sc.seed);
  // channel (12)
  const double max_delay = std::max(sc.forward_delay, sc.backward_delay) + sc.jitter + 0.1;
  DelayLine<V2> forward(std::size_t(max_delay / dt) + 16);
  DelayLine<Feedback> backward(std::size_t(max_delay * sc.control_rate) + 16);
  std::mt19937_64 rng(sc.seed);
  std::normal_distribution<double> gauss(0.0, 1.0);
  std::uniform_real_distribution<double> unif(0.0, 1.0);

  // output
  fs::path final_dir = fs::path(opt.out_dir) / sc.name;
  fs::path tmp_dir = fs::path(opt.out_dir) / ("." + sc.name + ".tmp");
  std::ofstream csv;
  if (opt.write) {
    std::error_code ec;
    fs::create_directories(opt.out_dir, ec);
    fs::remove_all(tmp_dir, ec);
    if (!fs::create_directories(tmp_dir, ec))
      throw Error("cannot create the output directory " + tmp_dir.string() + ": " + ec.message());
    csv.open(tmp_dir / "signals.csv");
    if (!csv) throw Error("cannot write " + (tmp_dir / "signals.csv").string());
    csv << "t";
    for (std::size_t i = 0; i < n; ++i) {
      const std::string r = i == 0 ? "leader" : "f" + std::to_string(i);
      csv << "," << r << "_x," << r << "_y," << r << "_theta," << r << "_vx," << r << "_vy," << r << "_omega";
    }
    csv << ",intent_long,intent_lat,cmd_long,cmd_lat,vL_x,vL_y,mode,k_chi,omega_index,lambda_stagnation,"
           "lambda_conflict,D_lock,alpha,sigma,F_avoid_x,F_avoid_y,F_guide_x,F_guide_y,F_master_x,F_master_y,"
           "rtt,passivity_margin,leader_err_x,leader_err_y";
    for (std::size_t i = 1; i < n; ++i) {
      const std::string r = "f" + std::to_string(i);
      csv << "," << r << "_formation_err," << r << "_tau_x," << r << "_tau_y";
    }
    csv << ",min_clearance\n";
  }

  RunSummary sum;
  sum.scenario = sc.name;
  sum.controller = to_string(sc.controller);
  sum.min_clearance_m = std::numeric_limits<double>::infinity();
  std::vector<std::vector<double>> ranges(n);
  std::vector<V3> poses(n), vels(n), odom_p(n), odom_v(n);
  std::vector<bool> in_collision(n, false);
  std::vector<double> f_err(n, 0.0);
  std::vector<V3> f_tau(n, V3::Zero());
  LidarSpec lidar{sc.lidar_beams, sc.lidar_range, sc.lidar_noise, sc.lidar_fov};
  const double beam_inc = sc.lidar_fov / sc.lidar_beams, beam_min = -0.5 * sc.lidar_fov;
  LeaderOutput<double> lo;
  Feedback fb_master;
  double rtt = sc.forward_delay + sc.backward_delay;
  double cmd_stamp = -1;
  V2 v_cmd = V2::Zero(), intent = V2::Zero();
  double formation_sq = 0;
  long formation_samples = 0;
  double path_len = 0;
  V2 last_leader = sc.leader_pose.p_W;
  double stop_at = sc.duration;
  const long steps = long(std::ceil(sc.duration / dt - 1e-9));
  int last_progress = -1;
  Mode prev_mode = Mode::assist;

  for (long k = 0; k < steps; ++k) {
    const double t = double(k) * dt;
    if (t >= stop_at) break;
    for (std::size_t i = 0; i < n; ++i) {
      poses[i] = world.pose(i);
      vels[i] = world.velocity(i);
    }
    Pose2<double> leader_pose;
    leader_pose.p_W = poses[0].head<2>();
    leader_pose.theta = poses[0](2);

    // ---- master side, 1 kHz: operator, virtual device, Smith predictor, damping injection
    intent = op.intent(t, leader_pose, device.f_m());
    const V2 target = saturate_norm(mapping.displacement_for(intent), sp.master.max_displacement);
    const V2 f_h = sp.hand_stiffness * (target - device.x()) - sp.hand_damping * device.xdot();
    double stamp = 0;
    const Feedback& fbr = backward.read(t, sc.backward_delay + sc.jitter * unif(rng), &stamp);
    if (stamp > -1e300) {
      fb_master = fbr;
      if (fb_master.echo_stamp >= 0) rtt = t - fb_master.echo_stamp;
    }
    const V2 F_star = smith.step(f_h, fb_master.F, fb_master.mode, rtt);
    const auto& cmd = injection.step(F_star, device.xdot(), f_h, rtt, dt);
    device.step(f_h, cmd.F, cmd.b, dt);
    passivity.update(device.xdot(), f_h, cmd.F, cmd.b, dt);
    if (unif(rng) >= sc.loss) forward.push(t, mapping.map_task(device.x()));
    sum.operator_lateral_effort += std::abs(intent.y()) * dt;

    // ---- slave side, control rate
    if (k % ratio == 0) {
      const long tick = k / ratio;
      v_cmd = forward.read(t, sc.forward_delay + sc.jitter * unif(rng), &cmd_stamp);
      if (tick % lidar_every == 0) {
        for (std::size_t i = 0; i < n; ++i) world.scan(i, lidar, rng, ranges[i]);
        // team filtering: the leader does not treat its followers as obstacles, nor a follower its
        // leader (their poses are on the formation network and the formation geometry keeps them
        // apart); followers do see each other, so a compressed formation keeps its members apart.
        // Robot-robot contact is monitored by the clearance metrics either way.
        const double rr = model.params.footprint_radius + 0.05;
        for (std::size_t i = 0; i < n; ++i) {
          for (std::size_t b = 0; b < ranges[i].size(); ++b) {
            const double r = ranges[i][b];
            if (!std::isfinite(r)) continue;
            const double a = poses[i](2) + beam_min + double(b) * beam_inc;
            const V2 hit = poses[i].head<2>() + r * V2(std::cos(a), std::sin(a));
            for (std::size_t j = 0; j < n; ++j)
              if (j != i && (i == 0 || j == 0) && (hit - poses[j].head<2>()).norm() < rr)
                ranges[i][b] = std::numeric_limits<double>::infinity();
          }
        }
      }
      auto view = [&](std::size_t i) {
        return ScanView<double>{ranges[i].data(), ranges[i].size(), beam_min, beam_inc, sc.lidar_range};
      };
      // odometry as the controllers see it (optional noise); the truth stays in poses/vels
      for (std::size_t i = 0; i < n; ++i) {
        odom_p[i] = poses[i];
        odom_v[i] = vels[i];
        if (sc.odom_noise > 0)
          odom_p[i] +=
              V3(sc.odom_noise * gauss(rng), sc.odom_noise * gauss(rng), 0.1 * sc.odom_noise * gauss(rng));
        if (sc.odom_vel_noise > 0)
          odom_v[i] += V3(sc.odom_vel_noise * gauss(rng), sc.odom_vel_noise * gauss(rng), 0.0);
      }
      LeaderInput<double> li;
      li.scan = view(0);
      li.v_cmd_B = v_cmd;
      li.pose.p_W = odom_p[0].head<2>();
      li.pose.theta = odom_p[0](2);
      li.v_W = odom_v[0].head<2>();
      lo = leader.step(li);
      if (!is_ok(lo.status))
        throw Error(std::string("leader controller rejected its input: ") + to_string(lo.status));
      leader_tracker.set_reference(lo.v_L_W, sc.leader_pose.theta);
      if (lo.escape_entered) {  // Eq. (37)
        leader_tracker.reset_integral();
        for (auto& f : followers) f.reset_integral();
      }
      if (lo.mode == Mode::escape && prev_mode == Mode::assist) ++sum.escape_activations;
      prev_mode = lo.mode;
      LeaderState<double> ls;
      ls.pose = li.pose;
      ls.v_W = lo.v_L_W;
      ls.omega = odom_v[0](2);
      ls.sigma = lo.sigma;
      for (std::size_t i = 0; i < n_f; ++i) {
        FollowerInput<double> fi;
        fi.scan = view(1 + i);
        fi.pose.p_W = odom_p[1 + i].head<2>();
        fi.pose.theta = odom_p[1 + i](2);
        fi.leader = ls;
        followers[i].step_formation(fi);  // sets the follower's torque-loop reference
        const V2 pd = desired_position(leader_pose.p_W, leader_pose.theta, lo.sigma, sc.follower_offsets[i]);
        f_err[1 + i] = (pd - poses[1 + i].head<2>()).norm();  // true formation error
        formation_sq += f_err[1 + i] * f_err[1 + i];
        ++formation_samples;
      }
      Feedback fb;
      fb.F = lo.haptic.F_final_B;
      fb.mode = lo.mode;
      fb.echo_stamp = cmd_stamp;
      if (unif(rng) >= sc.loss) backward.push(t, fb);

      // metrics
      double min_c = std::numeric_limits<double>::infinity();
      for (std::size_t i = 0; i < n; ++i) {
        const double c = clearance.clearance(i, poses);
        min_c = std::min(min_c, c);
        const bool hit = c <= 0.0 || world.touched(i);
        if (hit && !in_collision[i]) ++sum.collisions;
        in_collision[i] = hit;
      }
      sum.min_clearance_m = std::min(sum.min_clearance_m, min_c);
      sum.max_haptic_force_n = std::max(sum.max_haptic_force_n, lo.haptic.F_final_B.norm());
      sum.sigma_min = std::min(sum.sigma_min, lo.sigma);
      sum.max_rtt_s = std::max(sum.max_rtt_s, rtt);
      path_len += (leader_pose.p_W - last_leader).norm();
      last_leader = leader_pose.p_W;
      if (sc.has_goal && !sum.success && (leader_pose.p_W - sc.goal).norm() <= sc.goal_radius) {
        sum.success = true;
        sum.time_to_goal_s = t;
        stop_at = std::min(sc.duration, t + 2.0);
      }
      if (opt.write) {
        std::string row = fmt(t);
        for (std::size_t i = 0; i < n; ++i) {
          for (int c = 0; c < 3; ++c) row += "," + fmt(poses[i](c));
          for (int c = 0; c < 3; ++c) row += "," + fmt(vels[i](c));
        }
        const V2 lerr = vels[0].head<2>() - lo.v_L_W;
        const double vals[] = {intent.x(),
                               intent.y(),
                               v_cmd.x(),
                               v_cmd.y(),
                               lo.v_L_W.x(),
                               lo.v_L_W.y(),
                               double(lo.mode),
                               double(lo.k_chi),
                               lo.omega,
                               lo.lambda_stagnation,
                               lo.lambda_conflict,
                               lo.D_lock,
                               lo.alpha,
                               lo.sigma,
                               lo.haptic.F_avoid_B.x(),
                               lo.haptic.F_avoid_B.y(),
                               lo.haptic.F_guide_B.x(),
                               lo.haptic.F_guide_B.y(),
                               device.f_m().x(),
                               device.f_m().y(),
                               rtt,
                               passivity.passivity_margin(),
                               lerr.x(),
                               lerr.y()};
        for (double v : vals) row += "," + fmt(v);
        for (std::size_t i = 1; i < n; ++i)
          row += "," + fmt(f_err[i]) + "," + fmt(f_tau[i](0)) + "," + fmt(f_tau[i](1));
        row += "," + fmt(min_c) + "\n";
        csv << row;
      }
    }

    // ---- torque loop (physics rate) and physics
    {
      const auto o = leader_tracker.step(poses[0], vels[0]);
      world.apply(0, o.tau_wheels,
                  V3(sc.dist_force * gauss(rng), sc.dist_force * gauss(rng), sc.dist_torque * gauss(rng)));
    }
    for (std::size_t i = 0; i < n_f; ++i) {
      const auto o = followers[i].step_torque(poses[1 + i], vels[1 + i]);
      f_tau[1 + i] = o.tau_W;
      world.apply(1 + i, o.tau_wheels,
                  V3(sc.dist_force * gauss(rng), sc.dist_force * gauss(rng), sc.dist_torque * gauss(rng)));
    }
    world.step(dt);
    sum.sim_time_s = t + dt;
    if (opt.progress) {
      const int pct = int(50.0 * double(k) / double(steps));
      if (pct != last_progress) {
        last_progress = pct;
        opt.progress(double(k) / double(steps));
      }
    }
  }
  if (opt.progress) opt.progress(1.0);
  sum.formation_rms_m = formation_samples > 0 ? std::sqrt(formation_sq / double(formation_samples)) : 0.0;
  sum.mean_speed_mps = sum.sim_time_s > 0 ? path_len / sum.sim_time_s : 0.0;
  sum.min_passivity_margin_j = passivity.min_passivity_margin();
  sum.wall_time_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - wall0).count();
  sum.real_time_factor = sum.wall_time_s > 0 ? sum.sim_time_s / sum.wall_time_s : 0.0;

  if (opt.write) {
    csv.close();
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
    sum.output_dir = final_dir.string();
  }
  return sum;
}

}  // namespace imavm::sim
