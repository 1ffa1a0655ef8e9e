// imavm_slave: the robot side of the teleoperation link (Fig. 1, right): the simulated formation
// paced to the wall clock (physics and torque loops at rates.physics, leader and formation control
// at rates.control), fed by imavm_master's commands over Cyclone DDS, with a watchdog that brakes
// the formation when the commands stop.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <ctime>
#include <filesystem>
#include <random>

#include "dds/codec.hpp"
#include "dds/link.hpp"
#include "dds/link_watchdog.hpp"
#include "dds/loop_timer.hpp"
#include "dds/session.hpp"
#ifdef IMAVM_WITH_CONSOLE
#include "console/console_server.hpp"
#include "console/scene_json.hpp"
#include "console/web_dir.hpp"
#include "imavm_sim/robot_model.hpp"
#endif
#include "imavm/teleop/channel.hpp"
#include "imavm/teleop/loop.hpp"
#include "imavm_sim/input_error.hpp"
#include "imavm_sim/master_station.hpp"
#include "imavm_sim/robot_model.hpp"
#include "imavm_sim/slave_station.hpp"

namespace {

using namespace imavm;
using namespace imavm::dds;

const char* kAbout =
    "Runs the scenario's formation in the ODE simulator paced to the wall clock, commanded by an\n"
    "imavm_master on the same DDS domain. Starts when the first command arrives; ends at the\n"
    "scenario's duration (or 2 s after the goal), or when the master ends the session. Writes the\n"
    "same DIR/NAME/{signals.csv, contacts.csv, summary.json, scenario.yaml} as imavm_sim, plus "
    "slave_stats.json.\n"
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

/// imavm_slave's transport: commands from the DDS link through the forward half of the scenario's
/// channel, feedback and formation state back over the link, the command watchdog. The feedback
/// goes out after every control step and, between them, every `feedback_every` physics ticks: the
/// latest control step's content (its seq tells the master whether it is new) with the link stamps
/// of the newest command received. A lost datagram then costs one tick, not one control period,
/// and the receive path stays warm (docs/performance.md).
class DdsSlaveTransport {
 public:
  DdsSlaveTransport(Link& link, sim::SlaveStation& slave, const sim::Scenario& sc, const SessionOptions& o,
                    const imavm_msgs_OperatorCommand& first, double first_arrival, const LoopTimer& timer)
      : link_(link),
        slave_(slave),
        o_(o),
        timer_(timer),
        // the forward half of the scenario's channel, as imavm_sim runs it (same law, same seed);
        // sized for commands arriving twice as fast as the master sends them (loopback bursts)
        forward_(sc.forward_channel(), slave.dt() / 2, sc.forward_channel_seed()),
        watchdog_(o.watchdog_s),
        control_stats_(slave.dt() * slave.control_ratio(), std::size_t(sc.duration * sc.control_rate) + 16),
        last_arrival_(first_arrival),
        last_sent_(first.sent) {
    control_cost_.reserve(std::size_t(sc.duration * sc.control_rate) + 16);
    forward_.send(first_arrival - timer.start_time(), Arrived{first, first_arrival});
  }

  bool poll(long, double t) {
    if (g_stop) return false;
    double arr = 0;
    if (link_.commands().take(in_, &arr)) {
      if (in_.stop) {
        master_stopped_ = true;
        return false;
      }
      ++received_;
      last_arrival_ = arr;
      last_sent_ = in_.sent;
      if (!forward_.send(arr - timer_.start_time(), Arrived{in_, arr})) ++dropped_;
    }
    // watchdog, every physics tick: brake within one period of the timeout
    now_ = monotonic_now();
    rejected_.poll(link_.command_check().counts(), now_);
    const double silence = now_ - last_arrival_;
    switch (watchdog_.check(t, silence)) {
      case LinkWatchdog::Event::tripped:
        slave_.set_braking(true);
        std::fprintf(stderr,
                     "imavm_slave: watchdog: no command for %.0f ms at t = %.3f s, braking the formation\n",
                     1e3 * silence, t);
        break;
      case LinkWatchdog::Event::restored:
        slave_.set_braking(false);
        std::fprintf(stderr, "imavm_slave: link restored at t = %.3f s, resuming\n", t);
        break;
      case LinkWatchdog::Event::none:
        break;
    }
    return true;
  }
  const sim::Feedback* feedback(double) { return nullptr; }  // the master is in the other process
  void send_command(long, double, const sim::Command&) {}
  const sim::Command* command(double t) {
    control_stats_.record(now_, timer_.start_time() + t);
    const Arrived& a = forward_.receive(now_ - timer_.start_time());
    control_start_ = monotonic_now();
    if (!forward_.has_sample()) return nullptr;
    cmd_ = decode(a.cmd);
    return &cmd_;
  }
  void send_feedback(long k, double t, const sim::Feedback& f) {
    if (control_cost_.size() < control_cost_.capacity())
      control_cost_.push_back(float(monotonic_now() - control_start_));
    const auto& lo = slave_.leader_output();
    fb_ = encode(f, lo, fb_seq_++, t);
    resend_feedback();
    static_assert(sim::kMaxFollowers + 1 <= imavm_msgs_MAX_ROBOTS, "the link must carry every robot");
    imavm_msgs_FormationState st =
        encode_state(state_seq_++, t, lo, slave_.braking(), slave_.summary().success, slave_.robots(),
                     [this](std::size_t i) { return slave_.robot(i); });
    for (int c = 0; c < 2; ++c) st.footprint[c] = geometry_[c];
    for (int c = 0; c < 3; ++c) st.wheels[c] = geometry_[2 + c];
    double vmax = 0;
    for (std::size_t i = 0; i < slave_.robots(); ++i)
      vmax = std::max(vmax, slave_.robot(i).velocity.head<2>().norm());
    link_.send(st);
    if (LinkWatchdog::Trip* trip = watchdog_.tripped() ? watchdog_.current_record() : nullptr;
        trip && trip->stopped_after_s < 0 && vmax < 0.02)
      trip->stopped_after_s = t - trip->t;
    if (k % (slave_.control_ratio() * 2) == 0) link_.heartbeat(true);
  }
  /// The robots' geometry the state carries (FormationState::footprint, wheels).
  void set_geometry(const sim::RobotModel& m) {
    const double g[5] = {m.length, m.width, m.params.l_x, m.params.l_y, m.params.wheel_radius};
    std::copy(g, g + 5, geometry_);
  }
  void idle(long k, double) {
    if (fb_seq_ > 0 && k % o_.feedback_every == 0) resend_feedback();
  }

  /// The run is over: say so (reliable state, a few samples).
  void send_finished(double t) {
    imavm_msgs_FormationState fin{};
    fin.seq = state_seq_++;
    fin.t = t;
    fin.finished = true;
    fin.goal_reached = slave_.summary().success;
    fin.robot_count = 1;
    const sim::RobotState r0 = slave_.robot(0);
    for (int c = 0; c < 3; ++c) fin.robots[0].pose[c] = r0.pose(c);
    for (int i = 0; i < 5; ++i) {
      link_.send(fin);
      sleep_s(0.01);
    }
  }
  /// slave_stats.json's link and control-loop figures.
  void write_stats(sim::Json& js) const {
    const LoopStats ctrl = control_stats_.stats();
    js["control_loop"] = ctrl.json();
    js["control_step_us"] = {{"median", sim::json_number(1e6 * percentile(control_cost_, 0.5))},
                             {"p99", sim::json_number(1e6 * percentile(control_cost_, 0.99))}};
    js["commands_received"] = received_;
    js["commands_dropped_by_emulation"] = dropped_;
    js["master_ended_session"] = master_stopped_;
    js["commands_checked"] = dds::reject_json(link_.command_check().counts());
    js["watchdog_timeout_s"] = sim::json_number(o_.watchdog_s);
    js["watchdog_trip_count"] = watchdog_.trip_count();
    js["watchdog_trips"] = watchdog_.trips_json(true);
  }
  double control_jitter_p99() const { return control_stats_.stats().jitter_p99_s; }
  long watchdog_trips() const { return watchdog_.trip_count(); }

 private:
  void resend_feedback() {
    fb_.echo_sent = last_sent_;
    fb_.forward_leg = last_arrival_ - last_sent_;
    fb_.sent = monotonic_now();
    fb_.hold = fb_.sent - last_arrival_;
    link_.send(fb_);
  }

  Link& link_;
  sim::SlaveStation& slave_;
  const SessionOptions& o_;
  const LoopTimer& timer_;  ///< its start_time() is the loop clock's zero
  Channel<Arrived> forward_;
  LinkWatchdog watchdog_;
  PeriodStats control_stats_;
  std::vector<float> control_cost_;
  dds::RejectWarner rejected_{"imavm_slave", "commands"};
  imavm_msgs_OperatorCommand in_{};
  imavm_msgs_EnvironmentFeedback fb_{};
  sim::Command cmd_;
  double now_ = 0, control_start_ = 0;
  double last_arrival_;
  double last_sent_;  ///< the newest command's master-clock write time
  std::uint64_t received_ = 1, dropped_ = 0, fb_seq_ = 0, state_seq_ = 0;
  bool master_stopped_ = false;
  double geometry_[5] = {0.5, 0.4, 0.2, 0.17, 0.05};
};

}  // namespace

int main(int argc, char** argv) {
  SessionOptions o;
  sim::Scenario sc;
  if (const int rc = begin_session(argc, argv, "imavm_slave", kAbout, false, &sim::load_robot_model,
                                   &sim::estimated_output_bytes, o, sc);
      rc >= 0)
    return rc;
  try {
    std::mt19937_64 noise(sc.seed);
    sim::RunOptions ro;
    ro.out_dir = o.out;
#ifdef IMAVM_WITH_CONSOLE
    // the console, view-only: the slave's log streamed line by line (docs/console.md)
    std::unique_ptr<console::ConsoleServer> page;
    if (o.console) {
      console::ConsoleOptions copt;
      copt.port = o.console_port;
      copt.bind = o.console_bind;
      copt.web_root = console::web_dir();
      try {
        page = std::make_unique<console::ConsoleServer>(copt);
        page->set_scene(console::scene_json(sc, sim::load_robot_model(sc.robot)));
      } catch (const console::ConsoleError& e) {
        std::fprintf(stderr, "imavm_slave: error: %s\n", e.what());
        return exit_bad_input;
      }
      ro.row_tap = [p = page.get()](const std::string& line, bool header) { p->tap(line, header); };
      ro.scan_tap = [p = page.get()](double t, const double* pts, std::size_t n, const double* links,
                                     std::size_t m) { p->publish_scan(t, pts, n, links, m); };
      std::printf("imavm_slave: console at %s (view only)\n", page->url().c_str());
      std::fflush(stdout);
    }
#else
    if (o.console) {
      std::fprintf(stderr,
                   "imavm_slave: error: --console: this build has no console (libcivetweb-dev, npm)\n");
      return exit_bad_input;
    }
#endif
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

    const std::size_t cap = std::size_t(sc.duration * sc.physics_rate) + 16;
    LoopTimer timer(slave->dt(), cap, LoopTimer::Overrun::catch_up);
    timer.set_spin(std::min(o.spin_s, 0.9 * slave->dt()));
    timer.start();
    DdsSlaveTransport transport(link, *slave, sc, o, first, first_arrival, timer);
    transport.set_geometry(sim::load_robot_model(sc.robot));
    TeleopClock clock(timer, true);
    const imavm::TeleopRecord rec =
        imavm::run_teleop(imavm::TeleopStations<sim::SlaveStation, sim::MasterStation>{slave.get(), nullptr},
                          transport, clock, slave->steps());
    const bool interrupted = g_stop.load();
    // the run is over: say so, then write
    transport.send_finished(rec.t_end);
    const sim::RunSummary s =
        slave->finish(timer.elapsed(), rec.operator_lateral_effort, rec.min_passivity_margin);
    sim::Json js;
    js["physics_loop"] = timer.stats().json();
    transport.write_stats(js);
    write_file_atomic(s.output_dir + "/slave_stats.json", sim::json_text(js));
    if (!o.quiet)
      std::printf(
          "%s: %s over DDS, %s in %.1f s, %d collisions, min clearance %.3f m; control loop jitter p99 "
          "%.1f us, %ld watchdog trips -> %s\n",
          sc.name.c_str(), s.controller.c_str(), s.success ? "goal reached" : "goal not reached",
          s.success ? s.time_to_goal_s : s.sim_time_s, s.collisions, s.min_clearance_m,
          1e6 * transport.control_jitter_p99(), transport.watchdog_trips(), s.output_dir.c_str());
#ifdef IMAVM_WITH_CONSOLE
    if (page)
      page->publish_end(interrupted ? "stopped" : s.success ? "goal reached" : "run ended, goal not reached");
#endif
    return interrupted ? exit_interrupted : exit_ok;
  } catch (const LinkError& e) {
    std::fprintf(stderr, "imavm_slave: error: %s\n", e.what());
    return exit_link;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "imavm_slave: internal failure: %s\n", e.what());
    return exit_internal;
  }
}
