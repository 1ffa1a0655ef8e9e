#include "imavm_sim/runner.hpp"

#include <chrono>
#include <cmath>
#include <cstdio>
#include <random>
#include <sstream>

#include "imavm/delay_line.hpp"
#include "imavm_sim/master_station.hpp"
#include "imavm_sim/slave_station.hpp"

namespace imavm::sim {

void append_number(std::string& out, double v) {
  char b[32];
  std::snprintf(b, sizeof b, "%.6g", std::abs(v) < 1e-12 ? 0.0 : v);
  out += b;
}

std::string format_number(double v) {
  std::string s;
  append_number(s, v);
  return s;
}

std::string summary_json(const RunSummary& s) {
  std::ostringstream o;
  auto num = [&](double v) { return std::isfinite(v) ? format_number(v) : std::string("null"); };
  o << "{\n";
  o << "  \"scenario\": \"" << s.scenario << "\",\n";
  o << "  \"controller\": \"" << s.controller << "\",\n";
  o << "  \"success\": " << (s.success ? "true" : "false") << ",\n";
  o << "  \"time_to_goal_s\": " << (s.time_to_goal_s < 0 ? "null" : num(s.time_to_goal_s)) << ",\n";
  o << "  \"collisions\": " << s.collisions << ",\n";
  o << "  \"contacts_leader_obstacle\": " << s.contacts_leader_obstacle << ",\n";
  o << "  \"contacts_follower_obstacle\": " << s.contacts_follower_obstacle << ",\n";
  o << "  \"contacts_robot_robot\": " << s.contacts_robot_robot << ",\n";
  o << "  \"min_clearance_m\": " << num(s.min_clearance_m) << ",\n";
  o << "  \"min_clearance_leader_m\": " << num(s.min_clearance_leader_m) << ",\n";
  o << "  \"min_clearance_followers_m\": " << num(s.min_clearance_followers_m) << ",\n";
  o << "  \"min_robot_separation_m\": " << num(s.min_robot_separation_m) << ",\n";
  o << "  \"stuck_time_s\": " << num(s.stuck_time_s) << ",\n";
  o << "  \"formation_split_s\": " << num(s.formation_split_s) << ",\n";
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
  // one noise source for the channel and the slave, in a fixed order, so the seed fixes the run
  std::mt19937_64 rng(sc.seed);
  std::uniform_real_distribution<double> unif(0.0, 1.0);
  SlaveStation slave(sc, rng, opt);
  const double dt = slave.dt();
  SimParams sp = sc.params;
  sp.finalize();
  VirtualDevice device(sc, sp);
  MasterStation master(sp, device, dt, sc.forward_delay + sc.backward_delay);

  // the channel of Eq. (12)
  const double max_delay =
      std::max(sc.forward_delay, sc.backward_delay) + sc.delay_amplitude + sc.jitter + 0.1;
  DelayLine<V2> forward(std::size_t(max_delay / dt) + 16);
  DelayLine<Feedback> backward(std::size_t(max_delay * sc.control_rate) + 16);

  double lateral_effort = 0, cmd_stamp = -1;
  HapticTraceSample trace;
  const long steps = slave.steps();
  int last_progress = -1;
  for (long k = 0; k < steps; ++k) {
    const double t = double(k) * dt;
    if (slave.done(t)) break;
    slave.sense();
    // master side, at the physics rate
    double stamp = 0;
    const Feedback& fb = backward.read(t, sc.backward_delay_at(t, unif(rng)), &stamp);
    trace.t = t;
    trace.xdot = device.velocity();
    const V2 v_s = master.step(t, slave.leader_pose(), stamp > -1e300 ? &fb : nullptr);
    if (opt.haptic_trace) {
      trace.f_h = master.sample().f_h;
      trace.F_recv = master.feedback().F;
      trace.mode = master.feedback().mode;
      trace.rtt = master.telemetry().rtt;
      opt.haptic_trace(trace);
    }
    if (unif(rng) >= sc.loss) forward.push(t, v_s);
    lateral_effort += std::abs(master.telemetry().intent.y()) * dt;
    // slave side, at the control rate
    if (k % slave.control_ratio() == 0) {
      const V2 v_cmd = forward.read(t, sc.forward_delay_at(t, unif(rng)), &cmd_stamp);
      const Feedback out = slave.control(t, v_cmd, cmd_stamp, master.telemetry());
      trace.F_slave = out.F;
      if (unif(rng) >= sc.loss) backward.push(t, out);
    }
    slave.physics(t);
    if (opt.progress) {
      const int pct = int(50.0 * double(k) / double(steps));
      if (pct != last_progress) {
        last_progress = pct;
        opt.progress(double(k) / double(steps));
      }
    }
  }
  if (opt.progress) opt.progress(1.0);
  const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - wall0).count();
  return slave.finish(wall, lateral_effort, master.min_passivity_margin());
}

}  // namespace imavm::sim
