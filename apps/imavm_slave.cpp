// imavm_slave: the robot side of the teleoperation link (Fig. 1, right): the simulated formation
// paced to the wall clock (physics and torque loops at rates.physics, leader and formation control
// at rates.control), fed by imavm_master's commands over Cyclone DDS, with a watchdog that brakes
// the formation when the commands stop.
#include <cmath>
#include <cstdio>
#include <ctime>
#include <filesystem>
#include <random>

#include "dds/link.hpp"
#include "dds/link_watchdog.hpp"
#include "dds/loop_timer.hpp"
#include "dds/session.hpp"
#include "imavm/channel.hpp"
#include "imavm_sim/input_error.hpp"
#include "imavm_sim/slave_station.hpp"

namespace {

using namespace imavm;
using namespace imavm::dds;

const char* kAbout =
    "Runs the scenario's formation in the ODE simulator paced to the wall clock, commanded by an\n"
    "imavm_master on the same DDS domain. Starts when the first command arrives; ends at the\n"
    "scenario's duration (or 2 s after the goal), or when the master ends the session. Writes the\n"
    "same DIR/NAME/{signals.csv, summary.json, scenario.yaml} as imavm_sim, plus slave_stats.json.\n"
    "The forward half of the scenario's channel (delay, variation, jitter, loss) is emulated on\n"
    "receipt; the master emulates the backward half.\n"
    "\n"
    "exit codes: 0 completed, 2 bad input (nothing written), 3 no master (nothing written),\n"
    "1 internal failure, 130 interrupted (the run so far is written)\n";

struct Arrived {
  imavm_msgs_OperatorCommand cmd;
  double arrival;  ///< monotonic [s]
};

void sleep_s(double s) {
  timespec ts{time_t(s), long((s - std::floor(s)) * 1e9)};
  nanosleep(&ts, nullptr);
}

}  // namespace

int main(int argc, char** argv) {
  SessionOptions o;
  sim::Scenario sc;
  if (const int rc = begin_session(argc, argv, "imavm_slave", kAbout, false, o, sc); rc >= 0) return rc;
  try {
    std::mt19937_64 noise(sc.seed);
    sim::RunOptions ro;
    ro.out_dir = o.out;
    std::unique_ptr<sim::SlaveStation> slave;
    try {
      slave = std::make_unique<sim::SlaveStation>(sc, noise, ro);
    } catch (const sim::InputError& e) {
      std::fprintf(stderr, "imavm_slave: error: %s\n", e.what());
      return exit_bad_input;
    }
    const auto link_ptr = open_link(Role::slave, o, 70, "imavm_slave");
    Link& link = *link_ptr;
    if (!o.quiet)
      std::fprintf(stderr, "imavm_slave: %s, %zu robots, domain %u, waiting for the master...\n",
                   sc.name.c_str(), slave->robots(), o.domain);
    const double w0 = monotonic_now();
    imavm_msgs_OperatorCommand first{};
    double first_arrival = 0;
    bool started = false;
    while (!g_stop && monotonic_now() - w0 < o.wait_s) {
      link.heartbeat(true);
      if (link.commands().take(first, &first_arrival) && !first.stop) {
        started = true;
        break;
      }
      sleep_s(0.02);
    }
    if (g_stop) return exit_interrupted;  // the station removes its temporary directory
    if (!started) {
      std::fprintf(stderr,
                   "imavm_slave: error: no command from an imavm_master on DDS domain %u after %.0f s\n",
                   o.domain, o.wait_s);
      return exit_link;
    }

    const double dt = slave->dt();
    const int ratio = slave->control_ratio();
    const double dt_c = dt * ratio;
    // the forward half of the scenario's channel, as imavm_sim runs it (same law, same seed); sized
    // for commands arriving twice as fast as the master sends them (loopback bursts)
    Channel<Arrived> forward(sc.forward_channel(), dt / 2, sc.forward_channel_seed());
    const std::size_t cap = std::size_t(sc.duration * sc.physics_rate) + 16;
    LoopTimer timer(dt, cap, LoopTimer::Overrun::catch_up);
    std::vector<float> control_cost;
    control_cost.reserve(std::size_t(sc.duration * sc.control_rate) + 16);
    PeriodStats control_stats(dt_c, std::size_t(sc.duration * sc.control_rate) + 16);
    LinkWatchdog watchdog(o.watchdog_s);
    timer.set_spin(std::min(o.spin_s, 0.9 * dt));
    timer.start();
    const double t0 = monotonic_now();
    forward.send(first_arrival - t0, Arrived{first, first_arrival});
    double last_arrival = first_arrival;
    imavm_msgs_OperatorCommand in{};
    std::uint64_t received = 1, dropped = 0, fb_seq = 0, state_seq = 0;
    double lateral_effort = 0, min_passivity = std::numeric_limits<double>::infinity();
    bool master_stopped = false;
    double t = 0;
    double last_sent = first.sent;  // the newest command's master-clock write time
    // The feedback goes out every o.feedback_every physics ticks and after every control step:
    // the latest control step's content (its seq tells the master whether it is new) with the
    // link stamps of the newest command received. A lost datagram then costs one tick, not one
    // control period, and the receive path stays warm (docs/performance.md).
    imavm_msgs_EnvironmentFeedback fb{};
    auto send_feedback = [&]() {
      fb.echo_sent = last_sent;
      fb.forward_leg = last_arrival - last_sent;
      fb.sent = monotonic_now();
      fb.hold = fb.sent - last_arrival;
      link.send(fb);
    };
    dds::RejectWarner rejected("imavm_slave", "commands");
    for (long k = 0; k < slave->steps() && !g_stop; ++k) {
      t = double(k) * dt;
      if (slave->done(t)) break;
      slave->sense();
      double arr = 0;
      if (link.commands().take(in, &arr)) {
        if (in.stop) {
          master_stopped = true;
          break;
        }
        ++received;
        last_arrival = arr;
        last_sent = in.sent;
        if (!forward.send(arr - t0, Arrived{in, arr})) ++dropped;
      }
      // watchdog, every physics tick: brake within one period of the timeout
      const double now = monotonic_now();
      rejected.poll(link.command_check().counts(), now);
      const double silence = now - last_arrival;
      switch (watchdog.check(t, silence)) {
        case LinkWatchdog::Event::tripped:
          slave->set_braking(true);
          std::fprintf(stderr,
                       "imavm_slave: watchdog: no command for %.0f ms at t = %.3f s, braking the formation\n",
                       1e3 * silence, t);
          break;
        case LinkWatchdog::Event::restored:
          slave->set_braking(false);
          std::fprintf(stderr, "imavm_slave: link restored at t = %.3f s, resuming\n", t);
          break;
        case LinkWatchdog::Event::none:
          break;
      }
      if (k % ratio == 0) {
        control_stats.record(now, t0 + t);
        const Arrived& a = forward.receive(now - t0);
        const bool have = forward.has_sample();
        sim::MasterTelemetry m;
        m.intent = sim::V2(a.cmd.intent[0], a.cmd.intent[1]);
        m.f_m = sim::V2(a.cmd.f_m[0], a.cmd.f_m[1]);
        m.rtt = a.cmd.rtt;
        m.passivity_margin = a.cmd.passivity_margin;
        if (have) {
          lateral_effort += std::abs(m.intent.y()) * dt_c;
          min_passivity = std::min(min_passivity, m.passivity_margin);
        }
        const sim::V2 v_cmd = have ? sim::V2(a.cmd.v_s[0], a.cmd.v_s[1]) : sim::V2::Zero();
        const double c0 = monotonic_now();
        const sim::Feedback f = slave->control(t, v_cmd, have ? a.cmd.stamp : -1.0, m);
        if (control_cost.size() < control_cost.capacity())
          control_cost.push_back(float(monotonic_now() - c0));
        const auto& lo = slave->leader_output();
        fb.seq = fb_seq++;
        fb.stamp = t;
        fb.echo_stamp = f.echo_stamp;
        fb.F_final[0] = f.F.x();
        fb.F_final[1] = f.F.y();
        fb.F_avoid[0] = lo.haptic.F_avoid_B.x();
        fb.F_avoid[1] = lo.haptic.F_avoid_B.y();
        fb.F_guide[0] = lo.haptic.F_guide_B.x();
        fb.F_guide[1] = lo.haptic.F_guide_B.y();
        fb.mode = int(f.mode);
        fb.lambda_stagnation = lo.lambda_stagnation;
        fb.lambda_conflict = lo.lambda_conflict;
        fb.d_lock = lo.D_lock;
        fb.alpha = lo.alpha;
        fb.sigma = lo.sigma;
        fb.leader_pose[0] = f.leader.p_W.x();
        fb.leader_pose[1] = f.leader.p_W.y();
        fb.leader_pose[2] = f.leader.theta;
        send_feedback();
        imavm_msgs_FormationState st{};
        st.seq = state_seq++;
        st.t = t;
        st.sigma = lo.sigma;
        st.mode = int(lo.mode);
        st.braking = slave->braking();
        st.goal_reached = slave->summary().success;
        static_assert(sim::kMaxFollowers + 1 <= imavm_msgs_MAX_ROBOTS, "the link must carry every robot");
        st.robot_count = std::uint32_t(slave->robots());
        double vmax = 0;
        for (std::uint32_t i = 0; i < st.robot_count; ++i) {
          const sim::RobotState r = slave->robot(i);
          for (int c = 0; c < 3; ++c) {
            st.robots[i].pose[c] = r.pose(c);
            st.robots[i].velocity[c] = r.velocity(c);
          }
          st.robots[i].in_contact = r.in_contact;
          vmax = std::max(vmax, r.velocity.head<2>().norm());
        }
        link.send(st);
        if (LinkWatchdog::Trip* trip = watchdog.tripped() ? watchdog.current_record() : nullptr;
            trip && trip->stopped_after_s < 0 && vmax < 0.02)
          trip->stopped_after_s = t - trip->t;
        if (k % (ratio * 2) == 0) link.heartbeat(true);
      } else if (fb_seq > 0 && k % o.feedback_every == 0) {
        send_feedback();
      }
      slave->physics(t);
      timer.wait();
    }
    const bool interrupted = g_stop.load();
    // the run is over: say so (reliable state), then write
    imavm_msgs_FormationState fin{};
    fin.seq = state_seq++;
    fin.t = t;
    fin.finished = true;
    fin.goal_reached = slave->summary().success;
    fin.robot_count = 1;
    const sim::RobotState r0 = slave->robot(0);
    for (int c = 0; c < 3; ++c) fin.robots[0].pose[c] = r0.pose(c);
    for (int i = 0; i < 5; ++i) {
      link.send(fin);
      sleep_s(0.01);
    }
    const sim::RunSummary s =
        slave->finish(timer.elapsed(), lateral_effort, std::isfinite(min_passivity) ? min_passivity : 0.0);
    const LoopStats phys = timer.stats(), ctrl = control_stats.stats();
    sim::Json js;
    js["physics_loop"] = phys.json();
    js["control_loop"] = ctrl.json();
    js["control_step_us"] = {{"median", sim::json_number(1e6 * percentile(control_cost, 0.5))},
                             {"p99", sim::json_number(1e6 * percentile(control_cost, 0.99))}};
    js["commands_received"] = received;
    js["commands_dropped_by_emulation"] = dropped;
    js["master_ended_session"] = master_stopped;
    js["commands_checked"] = dds::reject_json(link.command_check().counts());
    js["watchdog_timeout_s"] = sim::json_number(o.watchdog_s);
    js["watchdog_trip_count"] = watchdog.trip_count();
    js["watchdog_trips"] = watchdog.trips_json(true);
    write_file_atomic(s.output_dir + "/slave_stats.json", sim::json_text(js));
    if (!o.quiet)
      std::printf(
          "%s: %s over DDS, %s in %.1f s, %d collisions, min clearance %.3f m; control loop jitter p99 "
          "%.1f us, %ld watchdog trips -> %s\n",
          sc.name.c_str(), s.controller.c_str(), s.success ? "goal reached" : "goal not reached",
          s.success ? s.time_to_goal_s : s.sim_time_s, s.collisions, s.min_clearance_m,
          1e6 * ctrl.jitter_p99_s, watchdog.trip_count(), s.output_dir.c_str());
    return interrupted ? exit_interrupted : exit_ok;
  } catch (const LinkError& e) {
    std::fprintf(stderr, "imavm_slave: error: %s\n", e.what());
    return exit_link;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "imavm_slave: internal failure: %s\n", e.what());
    return exit_internal;
  }
}
