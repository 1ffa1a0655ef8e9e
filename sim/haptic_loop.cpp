#include "imavm_sim/haptic_loop.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include "imavm/haptics/teleop_mapping.hpp"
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
  const double dt_c = double(ratio) * dt;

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
  Channel<Command> forward(cp, dt, spec.seed * 2 + 1);
  Channel<Feedback> backward(cp, dt_c, spec.seed * 2 + 2);
  // the loss-free constant-delay slave the drift is measured against
  DelayLine<V2> ideal_cmd(static_cast<std::size_t>(cp.delay / dt) + 16);
  const double F_max = sp.leader.haptic.F_max;

  V2 x_s = V2::Zero(), x_ideal = V2::Zero(), F_env = V2::Zero();
  HighPass hp_x(2.0, dt), hp_y(2.0, dt);
  HapticRunResult r;
  double energy = 0, sum_e2 = 0, sum_F2 = 0, sum_osc2 = 0;
  long changed = 0;
  const long steps = std::lround(spec.duration / dt);
  for (long k = 0; k < steps; ++k) {
    const double t = double(k) * dt;
    // a feedback sample enters the master once, when it arrives (as in imavm_sim and imavm_master)
    const Feedback& fb = backward.receive(t);
    const Feedback* arrived = backward.fresh() ? &fb : nullptr;
    const V2 v_s = master.step(t, arrived);
    Command cmd;
    cmd.v_s = v_s;
    cmd.stamp = t;
    forward.send(t, cmd);
    // the ideal slave integrates the same commands through a constant delay, without loss
    ideal_cmd.push(t, v_s);
    if (k % ratio == 0) {
      const Command& c = forward.receive(t);
      if (forward.has_sample()) x_s += c.v_s * dt_c;
      x_ideal += ideal_cmd.read(t, cp.delay) * dt_c;
      F_env = saturate_norm(spec.env.force(t, x_s), F_max);
      Feedback out;
      out.F = F_env;
      out.F_target = spec.env.target(t);
      out.echo_stamp = forward.has_sample() ? c.stamp : -1.0;
      backward.send(t, out);
    }
    // what the hand felt over this tick against the environment's force now
    const V2 xdot = hand.velocity();
    energy += hand.f_h().dot(xdot) * dt;
    r.min_energy_j = std::min(r.min_energy_j, energy);
    const double e = (hand.force() - F_env).norm();
    sum_e2 += e * e;
    sum_F2 += F_env.squaredNorm();
    r.peak_error_n = std::max(r.peak_error_n, e);
    r.max_drift_m = std::max(r.max_drift_m, (x_s - x_ideal).norm());
    const double ox = hp_x.step(xdot.x()), oy = hp_y.step(xdot.y());
    sum_osc2 += ox * ox + oy * oy;
    // changed: the rendered force differs from F* or the damping from Eq. (47)'s B_inj
    const double b_inj =
        std::min(injected_damping(sp.damping, master.telemetry().rtt, master.predicted_force().norm()),
                 sp.damping.b_max);
    if ((master.rendered_force() - master.predicted_force()).norm() > 1e-12 ||
        ((master.rendered_damping().array() - b_inj).abs() > 1e-12).any())
      ++changed;
  }
  const double n = double(std::max(1L, steps));
  r.rms_error_n = std::sqrt(sum_e2 / n);
  r.rms_env_force_n = std::sqrt(sum_F2 / n);
  r.oscillation_mps = std::sqrt(sum_osc2 / n);
  r.changed_fraction = double(changed) / n;
  r.hand_energy_j = energy;
  return r;
}

}  // namespace imavm::sim
