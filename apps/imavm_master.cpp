// imavm_master: the operator side of the teleoperation link at 1 kHz (Fig. 1, left): haptic
// device, Smith predictor (45)-(46), damping injection (47), passivity observer, mapping (8); sends
// the command over Cyclone DDS and renders the feedback of imavm_slave.
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <ctime>
#include <filesystem>
#include <limits>
#include <memory>
#include <random>
#include <string>
#include <thread>
#include <vector>

#include "dds/codec.hpp"
#include "dds/joystick_device.hpp"
#include "dds/link.hpp"
#include "dds/link_watchdog.hpp"
#include "dds/loop_timer.hpp"
#include "dds/session.hpp"
#include "imavm/teleop/channel.hpp"
#include "imavm/teleop/loop.hpp"
#include "imavm/teleop/robot_station.hpp"
#include "imavm_sim/input_error.hpp"
#include "imavm_sim/master_station.hpp"
#ifdef IMAVM_WITH_CONSOLE
#include "console/master_view.hpp"
#include "console/web_dir.hpp"
#endif

namespace {

using namespace imavm;
using namespace imavm::dds;

const char* kAbout =
    "Runs the master of the teleoperation link at the scenario's haptic rate (rates.physics, 1 kHz by\n"
    "default) against an imavm_slave on the same DDS domain, until the slave reports the run over.\n"
    "The operator is the scenario's (script or goal model) on a simulated device, or a gamepad.\n"
    "The backward half of the scenario's channel (delay, variation, jitter, loss) is emulated on\n"
    "receipt; the slave emulates the forward half.\n"
    "\n"
    "Use the same scenario and --set as the slave. On one host, confine DDS to loopback with\n"
    "CYCLONEDDS_URI (scripts/teleop.sh does).\n"
    "\n"
    "exit codes: 0 completed, 2 bad input, 3 no slave or slave lost, 1 internal failure, 130 interrupted\n";

/// One haptic tick of master_signals.csv (streamed to the file by RowStreamer).
struct HapticRow {
  double t;                 ///< master time [s]
  float x[2], xdot[2];      ///< device displacement [m] and velocity [m/s] as read this tick
  float f_h[2];             ///< hand force [N] (zero when the device cannot measure it)
  float F[2], b[2];         ///< rendered force [N] and damping [N s/m] of Eq. (46)-(47)
  float f_m[2];             ///< resulting force on the hand [N]
  float gain, rtt, margin;  ///< feedback gain, RTT in use [s], passivity margin [J]
  std::int8_t mode;         ///< mode of the feedback in use: 0 ASSIST, 1 ESCAPE
  std::int8_t fresh;        ///< 1 when new feedback entered this tick
};

constexpr const char* kHapticHeader =
    "t,x_x,x_y,xdot_x,xdot_y,f_h_x,f_h_y,F_render_x,F_render_y,b_x,b_y,f_m_x,f_m_y,feedback_gain,rtt,"
    "passivity_margin,mode,fresh_feedback\n";

/// Appends one row of master_signals.csv.
void append_row(std::string& out, const HapticRow& r) {
  char b[320];
  const int n = std::snprintf(
      b, sizeof b, "%.6f,%.6g,%.6g,%.6g,%.6g,%.6g,%.6g,%.6g,%.6g,%.6g,%.6g,%.6g,%.6g,%.6g,%.6g,%.6g,%d,%d\n",
      r.t, r.x[0], r.x[1], r.xdot[0], r.xdot[1], r.f_h[0], r.f_h[1], r.F[0], r.F[1], r.b[0], r.b[1], r.f_m[0],
      r.f_m[1], r.gain, r.rtt, r.margin, r.mode, r.fresh);
  out.append(b, std::size_t(n));
}

/// Streams master_signals.csv while the run goes on: the haptic loop appends rows to a
/// preallocated array and publishes their count; a writer thread formats what is new and writes
/// it, whole lines only, at least every 0.25 s. After a kill -9 the file is valid up to its last
/// complete line (master_stats.json then still says "partial": true). The loop never blocks on
/// the disk.
class RowStreamer {
 public:
  RowStreamer(const std::string& path, const HapticRow* rows) : rows_(rows) {
    f_ = std::fopen(path.c_str(), "w");
    if (!f_) throw std::runtime_error("cannot write " + path);
    std::fputs(kHapticHeader, f_);
    std::fflush(f_);
    thread_ = std::thread([this] { run(); });
  }
  ~RowStreamer() { finish(); }
  /// The loop: rows [0, n) are complete.
  void publish(std::size_t n) { published_.store(n, std::memory_order_release); }
  /// Writes what is left and closes the file; false when a write failed.
  bool finish() {
    if (thread_.joinable()) {
      stop_.store(true, std::memory_order_release);
      thread_.join();
      drain();
      ok_ = ok_ && std::fclose(f_) == 0;
      f_ = nullptr;
    }
    return ok_;
  }

 private:
  void run() {
    while (!stop_.load(std::memory_order_acquire)) {
      std::this_thread::sleep_for(std::chrono::milliseconds(250));
      drain();
    }
  }
  void drain() {
    const std::size_t n = published_.load(std::memory_order_acquire);
    if (n == written_) return;
    buf_.clear();
    for (std::size_t i = written_; i < n; ++i) append_row(buf_, rows_[i]);
    ok_ = ok_ && std::fwrite(buf_.data(), 1, buf_.size(), f_) == buf_.size() && std::fflush(f_) == 0;
    written_ = n;
  }
  const HapticRow* rows_;
  std::FILE* f_ = nullptr;
  std::thread thread_;
  std::atomic<std::size_t> published_{0};
  std::atomic<bool> stop_{false};
  std::size_t written_ = 0;
  std::string buf_;
  bool ok_ = true;
};

/// A feedback sample as it arrived (for the backward delay emulation).
struct Arrived {
  imavm_msgs_EnvironmentFeedback fb;
  double arrival;  ///< master clock [s]
};

/// imavm_master's transport: feedback from the DDS link through the backward half of the
/// scenario's channel, the formation state (the run's end), the feedback watchdog, commands out
/// over the link and the tick rows of master_signals.csv.
class DdsMasterTransport {
 public:
  DdsMasterTransport(Link& link, sim::MasterStation& master, const sim::Scenario& sc, const SessionOptions& o,
                     const LoopTimer& timer, std::size_t cap)
      : link_(link),
        master_(master),
        timer_(timer),
        // the backward half of the scenario's channel, as imavm_sim runs it (same law, same seed);
        // one sample per control step, sized for four times that rate (loopback bursts)
        backward_(sc.backward_channel(), 0.25 / sc.control_rate, sc.backward_channel_seed()),
        watchdog_(o.watchdog_s),
        stream_(o.out + "/master_signals.csv", (rows_.reserve(cap), rows_.data())) {
    rtt_control_.reserve(std::size_t((sc.duration + 30) * sc.control_rate));
    rtt_link_.reserve(cap);
    leg_forward_.reserve(cap);
    leg_backward_.reserve(cap);
  }

  bool poll(long, double t) {
    if (g_stop) return false;
    if (t - last_heard_ > 5.0) {  // silent for 5 s, or never heard in the first 5 s
      lost_slave_ = true;
      return false;
    }
    rejected_fb_.poll(link_.feedback_check().counts(), t);
    rejected_st_.poll(link_.state_check().counts(), t);
    // feedback: every sample measures the link; the first arrival of each control step's
    // sample enters the emulated backward channel (its loss drawn once per control step, as
    // imavm_sim draws it), the repeats only stand in for a lost datagram
    double arr = 0;
    if (link_.feedback().take(fb_in_, &arr)) {
      last_heard_ = t;
      heard_ = true;
      ++feedback_samples_;
      if (rtt_link_.size() < rtt_link_.capacity()) {
        rtt_link_.push_back(float(arr - fb_in_.echo_sent - fb_in_.hold));
        leg_forward_.push_back(float(fb_in_.forward_leg));
        leg_backward_.push_back(float(arr - fb_in_.sent));
      }
      if (fb_in_.seq != last_arrived_seq_) {
        last_arrived_seq_ = fb_in_.seq;
        if (!backward_.send(arr - timer_.start_time(), Arrived{fb_in_, arr - timer_.start_time()})) ++lost_;
      }
    }
    if (link_.state().take(state_)) {
      last_heard_ = t;
      heard_ = true;
      goal_ = state_.goal_reached;
#ifdef IMAVM_WITH_CONSOLE
      if (view_) view_->on_state(state_, fb_in_, master_.telemetry(), last_v_s_);
#endif
      if (state_.finished) {
        finished_ = true;
        return false;
      }
    }
    // feedback watchdog, every tick once the slave has been heard: the force fades out when the
    // link falls silent and back in when it returns (MasterStation::set_feedback_lost)
    if (heard_) {
      const double silence = t - last_heard_;
      switch (watchdog_.check(t, silence)) {
        case LinkWatchdog::Event::tripped:
          master_.set_feedback_lost(true);
          std::fprintf(stderr,
                       "imavm_master: watchdog: no feedback for %.0f ms at t = %.3f s, fading the force "
                       "feedback out\n",
                       1e3 * silence, t);
          break;
        case LinkWatchdog::Event::restored:
          master_.set_feedback_lost(false);
          std::fprintf(stderr,
                       "imavm_master: feedback restored at t = %.3f s, fading the force feedback in\n", t);
          break;
        case LinkWatchdog::Event::none:
          break;
      }
    }
    return true;
  }
  const sim::Feedback* feedback(double t) {
    const Arrived& a = backward_.receive(t);
    fresh_ = backward_.has_sample() && a.fb.seq != last_fb_seq_;
    if (!fresh_) return nullptr;
    last_fb_seq_ = a.fb.seq;
    fb_ = decode(a.fb);
    if (a.fb.echo_stamp >= 0 && rtt_control_.size() < rtt_control_.capacity())
      rtt_control_.push_back(float(t - a.fb.echo_stamp));
    return &fb_;
  }
  void send_command(long k, double t, const sim::Command& cmd) {
    imavm_msgs_OperatorCommand c = encode(cmd, seq_++);
    last_v_s_ = cmd.v_s;
    const auto& tel = cmd.telemetry;
    c.sent = monotonic_now();
    if (!link_.send(c)) ++send_failures_;
    // the tick for master_signals.csv, after the write (off the command's path)
    if (rows_.size() < rows_.capacity()) {
      const sim::DeviceSample& ds = master_.sample();
      HapticRow r{};
      r.t = t;
      for (int i = 0; i < 2; ++i) {
        r.x[i] = float(ds.x(i));
        r.xdot[i] = float(ds.xdot(i));
        r.f_h[i] = float(ds.f_h(i));
        r.F[i] = float(master_.rendered_force()(i));
        r.b[i] = float(master_.rendered_damping()(i));
        r.f_m[i] = float(tel.f_m(i));
      }
      r.gain = float(master_.feedback_gain());
      r.rtt = float(tel.rtt);
      r.margin = float(tel.passivity_margin);
      r.mode = master_.feedback().mode == Mode::escape ? 1 : 0;
      r.fresh = fresh_ ? 1 : 0;
      rows_.push_back(r);
      stream_.publish(rows_.size());
    }
    if (k % 100 == 0) link_.heartbeat(true);
  }
  const sim::Command* command(double) { return nullptr; }  // the slave is in the other process
  void send_feedback(long, double, const sim::Feedback&) {}
  void idle(long, double) {}

#ifdef IMAVM_WITH_CONSOLE
  void set_view(console::MasterView* v) { view_ = v; }
  console::MasterView* view_ = nullptr;
#endif

  /// Tells the slave the session is over (best effort: a few samples) unless it ended it.
  void send_bye() {
    imavm_msgs_OperatorCommand bye{};
    bye.seq = seq_;
    bye.stamp = monotonic_now() - timer_.start_time();
    bye.stop = true;
    for (int i = 0; i < 5 && !finished_; ++i) {
      link_.send(bye);
      struct timespec ts {
        0, 5000000
      };
      nanosleep(&ts, nullptr);
    }
  }
  /// master_stats.json's link figures.
  void write_stats(sim::Json& js) const {
    auto us = [](double s) { return 1e6 * s; };
    using sim::json_number;
    js["rtt_control_ms"] = {{"samples", rtt_control_.size()},
                            {"median", json_number(1e3 * percentile(rtt_control_, 0.5))},
                            {"p99", json_number(1e3 * percentile(rtt_control_, 0.99))}};
    js["rtt_link_us"] = {{"samples", rtt_link_.size()},
                         {"median", json_number(us(percentile(rtt_link_, 0.5)))},
                         {"p99", json_number(us(percentile(rtt_link_, 0.99)))}};
    js["one_way_us"] = {{"note", "valid only when master and slave share CLOCK_MONOTONIC (one host)"},
                        {"forward_median", json_number(us(percentile(leg_forward_, 0.5)))},
                        {"backward_median", json_number(us(percentile(leg_backward_, 0.5)))}};
    js["feedback_samples"] = {{"arrived", link_.feedback().count()}, {"taken", feedback_samples_}};
    js["commands_sent"] = seq_;
    js["send_failures"] = send_failures_;
    js["feedback_dropped_by_emulation"] = lost_;
    js["slave_finished"] = finished_;
    js["goal_reached"] = goal_;
    js["feedback_checked"] = dds::reject_json(link_.feedback_check().counts());
    js["state_checked"] = dds::reject_json(link_.state_check().counts());
    js["feedback_watchdog"] = {{"timeout_s", json_number(watchdog_.timeout())},
                               {"trip_count", watchdog_.trip_count()},
                               {"trips", watchdog_.trips_json(false)}};
  }
  bool finish_stream() { return stream_.finish(); }
  bool lost_slave() const { return lost_slave_; }
  double rtt_control_median() const { return percentile(rtt_control_, 0.5); }
  double rtt_link_median() const { return percentile(rtt_link_, 0.5); }

 private:
  Link& link_;
  sim::MasterStation& master_;
  const LoopTimer& timer_;  ///< its start_time() is the loop clock's zero
  Channel<Arrived> backward_;
  LinkWatchdog watchdog_;
  std::vector<HapticRow> rows_;
  RowStreamer stream_;
  std::vector<float> rtt_control_, rtt_link_;
  std::vector<float> leg_forward_, leg_backward_;  // one-way: meaningful on one host only
  dds::RejectWarner rejected_fb_{"imavm_master", "feedback samples"};
  dds::RejectWarner rejected_st_{"imavm_master", "state samples"};
  imavm_msgs_EnvironmentFeedback fb_in_{};
  imavm_msgs_FormationState state_{};
  Vec2<double> last_v_s_ = Vec2<double>::Zero();
  sim::Feedback fb_;
  std::uint64_t seq_ = 0, last_fb_seq_ = ~0ull, last_arrived_seq_ = ~0ull, lost_ = 0, send_failures_ = 0;
  std::uint64_t feedback_samples_ = 0;
  bool finished_ = false, goal_ = false, lost_slave_ = false, heard_ = false, fresh_ = false;
  double last_heard_ = 0;
};

}  // namespace

int main(int argc, char** argv) {
  SessionOptions o;
  sim::Scenario sc;
  if (const int rc = begin_session(
          argc, argv, "imavm_master", kAbout, true, nullptr,
          // the 1 kHz log: a row of at most 18 fields of 14 bytes per haptic tick, for the
          // duration and its 30 s of margin
          [](const sim::Scenario& s) { return (s.duration + 30.0) * s.physics_rate * 18 * 14; }, o, sc);
      rc >= 0)
    return rc;
  try {
    sim::SimParams sp = sc.params;
    sp.finalize();
    const double dt = 1.0 / sc.physics_rate;
    std::unique_ptr<sim::HapticDevice> device;
#ifdef IMAVM_WITH_CONSOLE
    // the operator's console (docs/console.md); with --device web its keyboard or gamepad is the
    // hand: an intent older than 0.5 s counts as zero (dead man)
    std::unique_ptr<console::ConsoleServer> page;
    std::unique_ptr<console::MasterView> view;
    std::function<sim::V2(double)> web_intent;
    if (o.console) {
      console::ConsoleOptions copt;
      copt.port = o.console_port;
      copt.bind = o.console_bind;
      copt.token = o.console_token;
      copt.web_root = console::web_dir();
      copt.drivable = o.device == "web";
      try {
        page = std::make_unique<console::ConsoleServer>(copt);
      } catch (const console::ConsoleError& e) {
        std::fprintf(stderr, "imavm_master: error: %s\n", e.what());
        return exit_bad_input;
      }
      page->set_scene(console::scene_json(sc, sim::RobotModel{}));  // the URDF's come with the first state
      view = std::make_unique<console::MasterView>(*page, sc);
      web_intent = [p = page.get()](double) {
        const auto v = p->held_intent();
        return sim::V2(v[0], v[1]);
      };
      std::printf("imavm_master: console at %s (%s)\n", page->url().c_str(),
                  copt.drivable ? "drive from the page" : "view only");
      std::fflush(stdout);
    }
#else
    if (o.console) {
      std::fprintf(stderr,
                   "imavm_master: error: --console: this build has no console (libcivetweb-dev, npm)\n");
      return exit_bad_input;
    }
#endif
    if (o.device == "virtual") {
      device = std::make_unique<sim::VirtualDevice>(sc, sp);
#ifdef IMAVM_WITH_CONSOLE
    } else if (o.device == "web") {
      device = std::make_unique<sim::VirtualDevice>(sc, sp, &web_intent);
#endif
    } else {
      JoystickParams jp;
      if (o.device.size() > 3 && o.device[2] == ':') jp.path = o.device.substr(3);
      try {
        device = std::make_unique<JoystickDevice>(jp, sp.master.max_displacement);
      } catch (const std::runtime_error& e) {
        std::fprintf(stderr, "imavm_master: error: %s\n", e.what());
        return exit_bad_input;
      }
    }
    const auto link_ptr = open_link(Role::master, o, 80, "imavm_master");
    Link& link = *link_ptr;
    if (!o.quiet)
      std::fprintf(stderr, "imavm_master: %s device, domain %u, waiting for the slave...\n", device->name(),
                   o.domain);
    // wait for the slave to be ready and matched
    const double w0 = monotonic_now();
    imavm_msgs_Heartbeat hb{};
    bool ready = false;
    while (!g_stop && monotonic_now() - w0 < o.wait_s) {
      link.heartbeat(false);
      if (link.peer().take(hb) && hb.ready && link.matched_readers() > 0) {
        ready = true;
        break;
      }
      struct timespec ts {
        0, 20000000
      };
      nanosleep(&ts, nullptr);
    }
    if (g_stop) return exit_interrupted;
    if (!ready) {
      std::fprintf(stderr, "imavm_master: error: no imavm_slave on DDS domain %u after %.0f s\n", o.domain,
                   o.wait_s);
      return exit_link;
    }

    sim::MasterStation master(sim::master_station_params(sp), *device, dt,
                              sc.forward_delay + sc.backward_delay);
    const std::size_t cap = std::size_t((sc.duration + 30) * sc.physics_rate);
    LoopTimer timer(dt, cap);
    timer.set_spin(std::min(o.spin_s, 0.9 * dt));
    // the files exist from the start: the stats say "partial" until the run ends
    std::error_code ec;
    std::filesystem::create_directories(o.out, ec);
    write_file_atomic(o.out + "/master_stats.json",
                      sim::json_text({{"partial", true},
                                      {"note",
                                       "the master has not finished (or was killed): "
                                       "master_signals.csv is valid up to its last complete line"}}));
    DdsMasterTransport transport(link, master, sc, o, timer, cap);
#ifdef IMAVM_WITH_CONSOLE
    transport.set_view(view.get());
#endif
    timer.start();
    TeleopClock clock(timer, false);
    imavm::run_teleop(
        imavm::TeleopStations<imavm::RobotStation<double>, sim::MasterStation>{nullptr, &master}, transport,
        clock, std::numeric_limits<long>::max());
    transport.send_bye();

    const LoopStats ls = timer.stats();
    auto us = [](double s) { return 1e6 * s; };
    using sim::json_number;
    sim::Json js;
    js["partial"] = false;
    js["device"] = device->name();
    js["haptic_loop"] = ls.json();
    transport.write_stats(js);
    js["min_passivity_margin_j"] = json_number(master.min_passivity_margin());
    js["force_feedback_gain_at_stop"] = json_number(master.feedback_gain());
    js["env_force_at_stop_n"] = json_number(master.rendered_force().norm());
    if (!transport.finish_stream())
      throw std::runtime_error("writing " + o.out + "/master_signals.csv failed");
    write_file_atomic(o.out + "/master_stats.json", sim::json_text(js));
    if (!o.quiet)
      std::printf(
          "imavm_master: %ld ticks, period %.1f us mean, jitter p99 %.1f us max %.1f us, %ld missed; "
          "RTT control median %.2f ms, link median %.1f us -> %s/master_stats.json\n",
          ls.iterations, us(ls.period_mean_s), us(ls.jitter_p99_s), us(ls.jitter_max_s), ls.missed,
          1e3 * transport.rtt_control_median(), us(transport.rtt_link_median()), o.out.c_str());
    if (g_stop) return exit_interrupted;
    if (transport.lost_slave()) {
      std::fprintf(stderr, "imavm_master: error: the slave went silent for 5 s; stopped\n");
      return exit_link;
    }
    return exit_ok;
  } catch (const LinkError& e) {
    std::fprintf(stderr, "imavm_master: error: %s\n", e.what());
    return exit_link;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "imavm_master: internal failure: %s\n", e.what());
    return exit_internal;
  }
}
