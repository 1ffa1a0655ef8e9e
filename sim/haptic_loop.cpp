#include "imavm_sim/haptic_loop.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include "imavm/haptics/teleop_mapping.hpp"
#include "imavm/teleop/loop.hpp"
#include "imavm_sim/master_station.hpp"
#include "imavm_sim/scenario.hpp"

namespace imavm::sim {

namespace {
V2 held(const std::vector<V2>& v, double dt, double t) {
  if (v.empty()) return V2::Zero();
  const auto k = static_cast<std::size_t>(std::max(0.0, std::floor(t / dt + 1e-9)));
  return v[std::min(k, v.size() - 1)];
}
}  // namespace

V2 ForceStream::at(double t) const { return held(F, dt, t); }
V2 ForceStream::target_at(double t) const { return held(F_target, dt, t); }

ForceStream record_stream(const std::string& scenario, double seconds,
                          const std::vector<std::string>& overrides) {
  const std::string dir = data_dir();
  std::vector<std::string> set = overrides;
  set.push_back("duration=" + format_number(seconds));
  Scenario sc = load_scenario(scenario, set, dir + "/config/params/default.yaml");
  ForceStream s;
  s.name = sc.name;
  s.dt = 1.0 / sc.physics_rate;
  const auto n = static_cast<std::size_t>(seconds * sc.physics_rate) + 1;
  s.F.reserve(n);
  s.f_h.reserve(n);
  s.F_recv.reserve(n);
  s.F_target.reserve(n);
  s.F_target_recv.reserve(n);
  s.since.reserve(n);
  s.rtt.reserve(n);
  s.mode.reserve(n);
  RunOptions opt;
  opt.write = false;
  opt.haptic_trace = [&s](const HapticTraceSample& h) {
    s.F.push_back(h.F_slave);
    s.f_h.push_back(h.f_h);
    s.F_recv.push_back(h.F_recv);
    s.F_target.push_back(h.F_target_slave);
    s.F_target_recv.push_back(h.F_target_recv);
    s.since.push_back(h.since);
    s.rtt.push_back(h.rtt);
    s.mode.push_back(h.mode);
  };
  run_scenario(sc, opt);
  return s;
}

V2 HapticEnvironment::force(double t, const V2& x_s) const {
  switch (kind) {
    case Kind::wall:
      return x_s.x() > wall_x ? V2(-stiffness * (x_s.x() - wall_x), 0.0) : V2::Zero();
    case Kind::spring:
      return -stiffness * x_s;
    case Kind::stream:
      return stream ? stream->at(t) : V2::Zero();
  }
  return V2::Zero();
}

SmithReplay replay_smith(const ForceStream& st, const ForceLeadParams<double>& lead,
                         const SmithPredictorParams<double>& smith) {
  const SmithPredictorParams<double> paper = SmithPredictorParams<double>::paper();
  const MasterDeviceParams<double> m = SimParams{}.master;
  SmithPredictor<double> p1(paper, m, st.dt), p2(smith, m, st.dt);
  ForceLead<double> fl(lead);
  double e_recv = 0, e_paper = 0, e_pred = 0;
  for (std::size_t k = 0; k < st.F.size(); ++k) {
    if (st.since[k] == 0.0) fl.arrive(st.F_target_recv[k]);  // the sample the master holds arrived now
    e_recv += (st.F_recv[k] - st.F[k]).squaredNorm();
    e_paper += (p1.step(st.f_h[k], st.F_recv[k], st.mode[k], st.rtt[k]) - st.F[k]).squaredNorm();
    const V2 led = fl.step(st.F_recv[k], st.rtt[k], st.since[k]);
    e_pred += (p2.step(st.f_h[k], led, st.mode[k], st.rtt[k]) - st.F[k]).squaredNorm();
  }
  const double n = double(std::max<std::size_t>(1, st.F.size()));
  return {std::sqrt(e_recv / n), std::sqrt(e_paper / n), std::sqrt(e_pred / n)};
}

V2 HapticEnvironment::target(double t) const {
  if (kind == Kind::stream && stream) return stream->target_at(t);
  return V2::Constant(std::numeric_limits<double>::quiet_NaN());
}

V2 HandModel::target(double t) const {
  // a moving hand means to push with a force, -0.6 to 1.8 N forward and back every 6.7 s (a push
  // into the environment and a pull out of it) and +-0.5 N sideways; a holding hand keeps pushing
  // forward with `push`, as a scripted operator holds its command. The target is where that force
  // holds the handle at rest, so every hand asks for the same forces.
  if (holding) return V2(push / stiffness, 0.0);
  const V2 f(0.6 + 1.2 * std::sin(2 * pi<double>() * 0.15 * t), 0.5 * std::sin(2 * pi<double>() * 0.23 * t));
  return f / stiffness;
}

namespace {

/// The hand model holding the simulated device of Eq. (10).
class HandDevice final : public HapticDevice {
 public:
  HandDevice(const HandModel& hand, const MasterDeviceParams<double>& m) : hand_(hand), dev_(m) {}
  const char* name() const override { return "hand model"; }
  DeviceSample read(double t) override {
    DeviceSample s;
    s.x = dev_.x();
    s.xdot = dev_.xdot();
    f_h_ = hand_.stiffness * (hand_.target(t) - dev_.x()) - hand_.damping * dev_.xdot();
    s.f_h = f_h_;
    return s;
  }
  void command(const V2& F, const V2& b, double dt) override { dev_.step(f_h_, F, b, dt); }
  V2 position() const override { return dev_.x(); }
  V2 velocity() const override { return dev_.xdot(); }
  V2 force() const override { return dev_.f_m(); }
  const V2& f_h() const { return f_h_; }

 private:
  HandModel hand_;
  MasterDevice<double> dev_;
  V2 f_h_ = V2::Zero();
};

/// Second-order Butterworth high-pass (bilinear transform), one channel.
class HighPass {
 public:
  HighPass(double fc, double dt) {
    const double k = std::tan(pi<double>() * fc * dt), q = std::sqrt(2.0);
    const double n = 1.0 / (1.0 + q * k + k * k);
    b0_ = n;
    b1_ = -2.0 * n;
    b2_ = n;
    a1_ = 2.0 * (k * k - 1.0) * n;
    a2_ = (1.0 - q * k + k * k) * n;
  }
  double step(double x) {
    const double y = b0_ * x + b1_ * x1_ + b2_ * x2_ - a1_ * y1_ - a2_ * y2_;
    x2_ = x1_;
    x1_ = x;
    y2_ = y1_;
    y1_ = y;
    return y;
  }

 private:
  double b0_, b1_, b2_, a1_, a2_, x1_ = 0, x2_ = 0, y1_ = 0, y2_ = 0;
};

/// The master's two channels of Eq. (12) as run_teleop's transport, and the loss-free
/// constant-delay line of the ideal slave the drift is measured against.
class HapticTransport {
 public:
  HapticTransport(const ChannelParams<double>& cp, double dt, double dt_c, std::uint64_t seed)
      : forward_(cp, dt, seed * 2 + 1),
        backward_(cp, dt_c, seed * 2 + 2),
        ideal_(static_cast<std::size_t>(cp.delay / dt) + 16) {}
  bool poll(long, double) { return true; }
  /// A feedback sample enters the master once, when it arrives (as in imavm_sim and imavm_master).
  const Feedback* feedback(double t) {
    const Feedback& fb = backward_.receive(t);
    return backward_.fresh() ? &fb : nullptr;
  }
  void send_command(long, double t, const Command& c) {
    forward_.send(t, c);
    ideal_.push(t, c.v_s);
  }
  const Command* command(double t) {
    const Command& c = forward_.receive(t);
    return forward_.has_sample() ? &c : nullptr;
  }
  void send_feedback(long, double t, const Feedback& f) { backward_.send(t, f); }
  void idle(long, double) {}
  /// The ideal slave's command at t: the master's, through the constant delay and no loss.
  V2 ideal_command(double t, double delay) { return ideal_.read(t, delay); }

 private:
  Channel<Command> forward_;
  Channel<Feedback> backward_;
  DelayLine<V2> ideal_;
};

/// The slave of the benchmark: a point that integrates the commands at the control rate in the
/// environment's force field, beside the ideal slave; its physics() measures the tick.
class EnvironmentSlave {
 public:
  EnvironmentSlave(const HapticRunSpec& spec, const SimParams& sp, HapticTransport& tr, HandDevice& hand,
                   const MasterStation& master, double dt, int ratio, double delay)
      : spec_(spec),
        sp_(sp),
        tr_(tr),
        hand_(hand),
        master_(master),
        dt_(dt),
        ratio_(ratio),
        delay_(delay),
        hp_x_(2.0, dt),
        hp_y_(2.0, dt) {}
  int control_ratio() const { return ratio_; }
  double dt() const { return dt_; }
  bool done(double) const { return false; }
  void sense() {}
  Feedback control(double t, const V2& v_s, double stamp, const MasterTelemetry&) {
    const double dt_c = double(ratio_) * dt_;
    x_s_ += v_s * dt_c;
    x_ideal_ += tr_.ideal_command(t, delay_) * dt_c;
    F_env_ = saturate_norm(spec_.env.force(t, x_s_), sp_.leader.haptic.F_max);
    Feedback out;
    out.F = F_env_;
    out.F_target = spec_.env.target(t);
    out.echo_stamp = stamp;
    return out;
  }
  /// What the hand felt over this tick against the environment's force now.
  void physics(double) {
    const V2 xdot = hand_.velocity();
    energy_ += hand_.f_h().dot(xdot) * dt_;
    r_.min_energy_j = std::min(r_.min_energy_j, energy_);
    const double e = (hand_.force() - F_env_).norm();
    sum_e2_ += e * e;
    sum_F2_ += F_env_.squaredNorm();
    r_.peak_error_n = std::max(r_.peak_error_n, e);
    r_.max_drift_m = std::max(r_.max_drift_m, (x_s_ - x_ideal_).norm());
    const double ox = hp_x_.step(xdot.x()), oy = hp_y_.step(xdot.y());
    sum_osc2_ += ox * ox + oy * oy;
    // changed: the rendered force differs from F* or the damping from Eq. (47)'s B_inj
    const double b_inj =
        std::min(injected_damping(sp_.damping, master_.telemetry().rtt, master_.predicted_force().norm()),
                 sp_.damping.b_max);
    if ((master_.rendered_force() - master_.predicted_force()).norm() > 1e-12 ||
        ((master_.rendered_damping().array() - b_inj).abs() > 1e-12).any())
      ++changed_;
  }
  HapticRunResult result(long ticks) const {
    HapticRunResult r = r_;
    const double n = double(std::max(1L, ticks));
    r.rms_error_n = std::sqrt(sum_e2_ / n);
    r.rms_env_force_n = std::sqrt(sum_F2_ / n);
    r.oscillation_mps = std::sqrt(sum_osc2_ / n);
    r.changed_fraction = double(changed_) / n;
    r.hand_energy_j = energy_;
    return r;
  }

 private:
  const HapticRunSpec& spec_;
  const SimParams& sp_;
  HapticTransport& tr_;
  HandDevice& hand_;
  const MasterStation& master_;
  double dt_;
  int ratio_;
  double delay_;
  V2 x_s_ = V2::Zero(), x_ideal_ = V2::Zero(), F_env_ = V2::Zero();
  HighPass hp_x_, hp_y_;
  HapticRunResult r_;
  double energy_ = 0, sum_e2_ = 0, sum_F2_ = 0, sum_osc2_ = 0;
  long changed_ = 0;
};

}  // namespace

HapticRunResult run_haptic(const HapticRunSpec& spec, const SimParams& params) {
  SimParams sp = params;
  sp.damping = spec.layer.damping;
  sp.smith = spec.layer.smith;
  sp.lead = spec.layer.lead;
  check_positive("HapticRunSpec", "haptic_rate", spec.haptic_rate, "Hz");
  check_positive("HapticRunSpec", "control_rate", spec.control_rate, "Hz");
  check_non_negative("HapticRunSpec", "rtt", spec.rtt, "s");
  const double dt = 1.0 / spec.haptic_rate;
  const long ratio = std::max(1L, std::lround(spec.haptic_rate / spec.control_rate));

  MasterDeviceParams<double> real = sp.master;
  real.b_x *= spec.device_damping_scale;
  real.b_y *= spec.device_damping_scale;
  real.m_x *= spec.device_mass_scale;
  real.m_y *= spec.device_mass_scale;
  HandDevice hand(spec.hand, real);
  MasterStation master(master_station_params(sp), hand, dt, spec.rtt);
  ChannelParams<double> cp;
  cp.delay = 0.5 * spec.rtt;
  cp.amplitude = spec.variation * cp.delay;
  cp.period = 5.0;
  cp.jitter = spec.jitter;
  cp.loss = spec.loss;
  HapticTransport transport(cp, dt, double(ratio) * dt, spec.seed);
  EnvironmentSlave slave(spec, sp, transport, hand, master, dt, int(ratio), cp.delay);
  SimulatedClock clock{dt};
  const long steps = std::lround(spec.duration / dt);
  const TeleopRecord rec =
      run_teleop(TeleopStations<EnvironmentSlave, MasterStation>{&slave, &master}, transport, clock, steps);
  return slave.result(rec.ticks);
}

}  // namespace imavm::sim
