#include "imavm_sim/runner.hpp"

#include <chrono>
#include <cmath>
#include <cstdio>
#include <random>

#include "imavm/channel.hpp"
#include "imavm_sim/json_out.hpp"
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

const std::vector<SummaryFigure>& summary_figures() {
  using K = SummaryFigure::Kind;
  using R = const RunSummary&;
  static const std::vector<SummaryFigure> figures = {
      {"success", K::boolean, [](R s) { return s.success ? 1.0 : 0.0; }},
      {"time_to_goal_s", K::real, [](R s) { return s.time_to_goal_s < 0 ? std::nan("") : s.time_to_goal_s; }},
      {"collisions", K::integer, [](R s) { return double(s.collisions); }},
      {"contacts_leader_obstacle", K::integer, [](R s) { return double(s.contacts_leader_obstacle); }},
      {"contacts_follower_obstacle", K::integer, [](R s) { return double(s.contacts_follower_obstacle); }},
      {"contacts_robot_robot", K::integer, [](R s) { return double(s.contacts_robot_robot); }},
      {"min_clearance_m", K::real, [](R s) { return s.min_clearance_m; }},
      {"min_clearance_leader_m", K::real, [](R s) { return s.min_clearance_leader_m; }},
      {"min_clearance_followers_m", K::real, [](R s) { return s.min_clearance_followers_m; }},
      {"min_robot_separation_m", K::real, [](R s) { return s.min_robot_separation_m; }},
      {"stuck_time_s", K::real, [](R s) { return s.stuck_time_s; }},
      {"formation_split_s", K::real, [](R s) { return s.formation_split_s; }},
      {"formation_rms_m", K::real, [](R s) { return s.formation_rms_m; }},
      {"escape_activations", K::integer, [](R s) { return double(s.escape_activations); }},
      {"max_haptic_force_n", K::real, [](R s) { return s.max_haptic_force_n; }},
      {"operator_lateral_effort", K::real, [](R s) { return s.operator_lateral_effort; }},
      {"mean_speed_mps", K::real, [](R s) { return s.mean_speed_mps; }},
      {"sigma_min", K::real, [](R s) { return s.sigma_min; }},
      {"min_passivity_margin_j", K::real, [](R s) { return s.min_passivity_margin_j; }},
      {"max_rtt_s", K::real, [](R s) { return s.max_rtt_s; }},
      {"sim_time_s", K::real, [](R s) { return s.sim_time_s; }},
  };
  return figures;
}

std::string summary_json(const RunSummary& s) {
  Json j;
  j["scenario"] = s.scenario;
  j["controller"] = s.controller;
  for (const SummaryFigure& f : summary_figures()) {
    const double v = f.value(s);
    switch (f.kind) {
      case SummaryFigure::Kind::boolean:
        j[f.name] = v != 0.0;
        break;
      case SummaryFigure::Kind::integer:
        j[f.name] = long(v);
        break;
      case SummaryFigure::Kind::real:
        j[f.name] = json_number(v);
        break;
    }
  }
  j["wall_time_s"] = json_number(s.wall_time_s);
  j["real_time_factor"] = json_number(s.real_time_factor);
  return json_text(j);
}

RunSummary run_scenario(const Scenario& sc, const RunOptions& opt) {
  const auto wall0 = std::chrono::steady_clock::now();
  // the slave's noise (sensors, disturbances) and each direction of the channel draw from their
  // own streams, seeded as imavm_slave and imavm_master seed theirs
  std::mt19937_64 rng(sc.seed);
  SlaveStation slave(sc, rng, opt);
  const double dt = slave.dt();
  SimParams sp = sc.params;
  sp.finalize();
  VirtualDevice device(sc, sp);
  MasterStation master(master_station_params(sp), device, dt, sc.forward_delay + sc.backward_delay);
  Channel<V2> forward(sc.forward_channel(), dt, sc.forward_channel_seed());
  Channel<Feedback> backward(sc.backward_channel(), dt * slave.control_ratio(), sc.backward_channel_seed());

  // the operator steers by what reaches the master: the leader's pose in the newest feedback
  Pose2<double> leader_seen = sc.leader_pose;
  double lateral_effort = 0;
  HapticTraceSample trace;
  const long steps = slave.steps();
  int last_progress = -1;
  for (long k = 0; k < steps; ++k) {
    const double t = double(k) * dt;
    if (slave.done(t)) break;
    slave.sense();
    // master side, at the physics rate
    const Feedback& fb = backward.receive(t);
    const bool fresh = backward.fresh();
    if (fresh) leader_seen = fb.leader;
    trace.t = t;
    trace.xdot = device.velocity();
    const V2 v_s = master.step(t, leader_seen, fresh ? &fb : nullptr);
    if (opt.haptic_trace) {
      trace.f_h = master.sample().f_h;
      trace.F_recv = master.feedback().F;
      trace.mode = master.feedback().mode;
      trace.rtt = master.telemetry().rtt;
      opt.haptic_trace(trace);
    }
    forward.send(t, v_s);
    lateral_effort += std::abs(master.telemetry().intent.y()) * dt;
    // slave side, at the control rate
    if (k % slave.control_ratio() == 0) {
      const V2& v_cmd = forward.receive(t);
      const Feedback out =
          slave.control(t, v_cmd, forward.has_sample() ? forward.stamp() : -1.0, master.telemetry());
      trace.F_slave = out.F;
      backward.send(t, out);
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
