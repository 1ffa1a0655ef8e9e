#include "imavm_sim/master_station.hpp"

#include <algorithm>

namespace imavm::sim {

OperatorModel::OperatorModel(const OperatorSpec& spec, std::uint64_t seed)
    : spec_(spec), rng_(seed ^ 0x9E3779B97F4A7C15ull) {}

V2 OperatorModel::intent(double t, const Pose2<double>& leader, const V2& felt_B) {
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
    v += spec_.force_yield * (felt_B - felt_B.dot(dir) * dir);
    std::normal_distribution<double> n(0.0, spec_.noise);
    v += V2(n(rng_), n(rng_));
    held_ = saturate_norm(v, 2.0 * spec_.speed);
  }
  return held_;
}

VirtualDevice::VirtualDevice(const Scenario& sc, const SimParams& sp, const std::function<V2(double)>* intent)
    : sp_(sp),
      op_(sc.op, sc.seed),
      mapping_(sp.teleop),
      device_(sp.master),
      leader_seen_(sc.leader_pose),
      intent_(intent && *intent ? intent : nullptr) {}

void VirtualDevice::observe(const Feedback& fb) { leader_seen_ = fb.leader; }

DeviceSample VirtualDevice::read(double t) {
  DeviceSample s;
  s.intent = intent_ ? (*intent_)(t) : op_.intent(t, leader_seen_, device_.f_m());
  const V2 target = saturate_norm(mapping_.displacement_for(s.intent), sp_.master.max_displacement);
  f_h_ = sp_.hand.stiffness * (target - device_.x()) - sp_.hand.damping * device_.xdot();
  s.x = device_.x();
  s.xdot = device_.xdot();
  s.f_h = f_h_;
  return s;
}

void VirtualDevice::command(const V2& F, const V2& b, double dt) { device_.step(f_h_, F, b, dt); }

MasterStationParams<double> master_station_params(const SimParams& sp, double fade_s) {
  MasterStationParams<double> p;
  p.teleop = sp.teleop;
  p.device = sp.master;
  p.smith = sp.smith;
  // the lead's model of the slave's output filter is the slave's own (“The master leads the received force”)
  p.lead = sp.lead;
  p.lead.lambda = sp.leader.haptic.lambda;
  p.lead.period = sp.leader.dt;
  p.lead.F_max = sp.leader.haptic.F_max;
  p.damping = sp.damping;
  p.fade_s = fade_s;
  return p;
}

}  // namespace imavm::sim
