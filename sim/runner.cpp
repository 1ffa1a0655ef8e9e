#include "imavm_sim/runner.hpp"

#include <chrono>
#include <cmath>
#include <cstdio>
#include <random>
#include <thread>

#include "imavm/teleop/channel.hpp"
#include "imavm/teleop/loop.hpp"
#include "imavm_sim/json_out.hpp"
#include "imavm_sim/master_station.hpp"
#include "imavm_sim/slave_station.hpp"

namespace imavm::sim {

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
      {"contacts_moving_obstacle", K::integer, [](R s) { return double(s.contacts_moving_obstacle); }},
      {"contacts_moving_obstacle_at_fault", K::integer,
       [](R s) { return double(s.contacts_moving_obstacle_at_fault); }},
      {"contacts_moving_obstacle_commanded", K::integer,
       [](R s) { return double(s.contacts_moving_obstacle_commanded); }},
      {"min_clearance_m", K::real, [](R s) { return s.min_clearance_m; }},
      {"min_clearance_leader_m", K::real, [](R s) { return s.min_clearance_leader_m; }},
      {"min_clearance_followers_m", K::real, [](R s) { return s.min_clearance_followers_m; }},
      {"min_robot_separation_m", K::real, [](R s) { return s.min_robot_separation_m; }},
      {"min_clearance_moving_m", K::real, [](R s) { return s.min_clearance_moving_m; }},
      {"stuck_time_s", K::real, [](R s) { return s.stuck_time_s; }},
      {"formation_split_s", K::real, [](R s) { return s.formation_split_s; }},
      {"formation_rejoin_s", K::real, [](R s) { return s.formation_rejoin_s; }},
      {"formation_arrival_s", K::real,
       [](R s) { return s.formation_arrival_s < 0 ? std::nan("") : s.formation_arrival_s; }},
      {"formation_rms_m", K::real, [](R s) { return s.formation_rms_m; }},
      {"escape_activations", K::integer, [](R s) { return double(s.escape_activations); }},
      {"max_haptic_force_n", K::real, [](R s) { return s.max_haptic_force_n; }},
      {"operator_lateral_effort", K::real, [](R s) { return s.operator_lateral_effort; }},
      {"mean_speed_mps", K::real, [](R s) { return s.mean_speed_mps; }},
      {"sigma_min", K::real, [](R s) { return s.sigma_min; }},
      {"min_passivity_margin_j", K::real, [](R s) { return s.min_passivity_margin_j; }},
      {"max_rtt_s", K::real, [](R s) { return s.max_rtt_s; }},
      {"sim_time_s", K::real, [](R s) { return s.sim_time_s; }},
      {"shortest_path_m", K::real, [](R s) { return s.shortest_path_m; }},
      {"path_length_m", K::real, [](R s) { return s.path_length_m; }},
      {"path_efficiency", K::real, [](R s) { return s.path_efficiency; }},
      {"time_efficiency", K::real, [](R s) { return s.time_efficiency; }},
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

namespace {

/// imavm_sim's transport: both halves of the channel of Eq. (12) in memory, the haptic trace and
/// the progress bar.
class InProcessTransport {
 public:
  InProcessTransport(const Scenario& sc, double dt, int control_ratio, const HapticDevice& device,
                     const MasterStation& master, const RunOptions& opt, long steps)
      : forward_(sc.forward_channel(), dt, sc.forward_channel_seed()),
        backward_(sc.backward_channel(), dt * control_ratio, sc.backward_channel_seed()),
        device_(device),
        master_(master),
        opt_(opt),
        steps_(steps) {}

  bool poll(long k, double t) {
    if (opt_.stop && opt_.stop->load(std::memory_order_relaxed)) return false;
    if (opt_.pace > 0) {
      const auto due = wall0_ + std::chrono::duration_cast<std::chrono::steady_clock::duration>(
                                    std::chrono::duration<double>(t / opt_.pace));
      if (due - std::chrono::steady_clock::now() > std::chrono::milliseconds(2))
        std::this_thread::sleep_until(due);
    }
    if (opt_.progress) {
      const int pct = int(50.0 * double(k) / double(steps_));
      if (pct != last_progress_) {
        last_progress_ = pct;
        opt_.progress(double(k) / double(steps_));
      }
    }
    return true;
  }
  const Feedback* feedback(double t) {
    const Feedback& fb = backward_.receive(t);
    trace_.t = t;
    trace_.xdot = device_.velocity();  // before the tick
    return backward_.fresh() ? &fb : nullptr;
  }
  void send_command(long, double t, const Command& c) {
    if (opt_.haptic_trace) {
      trace_.f_h = master_.sample().f_h;
      trace_.F_recv = master_.feedback().F;
      trace_.F_target_recv = master_.feedback().F_target;
      trace_.since = master_.feedback_age();
      trace_.mode = master_.feedback().mode;
      trace_.rtt = master_.telemetry().rtt;
      opt_.haptic_trace(trace_);
    }
    forward_.send(t, c);
  }
  const Command* command(double t) {
    const Command& c = forward_.receive(t);
    return forward_.has_sample() ? &c : nullptr;
  }
  void send_feedback(long, double t, const Feedback& f) {
    trace_.F_slave = f.F;
    trace_.F_target_slave = f.F_target;
    backward_.send(t, f);
  }
  void idle(long, double) {}

 private:
  Channel<Command> forward_;
  Channel<Feedback> backward_;
  const HapticDevice& device_;
  const MasterStation& master_;
  const RunOptions& opt_;
  long steps_;
  HapticTraceSample trace_;
  int last_progress_ = -1;
  std::chrono::steady_clock::time_point wall0_ = std::chrono::steady_clock::now();
};

}  // namespace

RunSummary run_scenario(const Scenario& sc, const RunOptions& opt) {
  const auto wall0 = std::chrono::steady_clock::now();
  // the slave's noise (sensors, disturbances) and each direction of the channel draw from their
  // own streams, seeded as imavm_slave and imavm_master seed theirs
  std::mt19937_64 rng(sc.seed);
  SlaveStation slave(sc, rng, opt);
  SimParams sp = sc.params;
  sp.finalize();
  VirtualDevice device(sc, sp, opt.intent ? &opt.intent : nullptr);
  MasterStation master(master_station_params(sp), device, slave.dt(), sc.forward_delay + sc.backward_delay);
  InProcessTransport transport(sc, slave.dt(), slave.control_ratio(), device, master, opt, slave.steps());
  imavm::SimulatedClock clock{slave.dt()};
  const imavm::TeleopRecord rec = imavm::run_teleop(
      imavm::TeleopStations<SlaveStation, MasterStation>{&slave, &master}, transport, clock, slave.steps());
  if (opt.progress) opt.progress(1.0);
  const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - wall0).count();
  return slave.finish(wall, rec.operator_lateral_effort, rec.min_passivity_margin);
}

}  // namespace imavm::sim
