#pragma once
/// @file codec.hpp
/// The one codec of the link's messages (imavm_link.idl): how the core's link types
/// (imavm/teleop/link.hpp) become samples and back, and, for every message, its payload fields
/// declared once with what bounds each. The sample checks (sample_check.hpp) read the
/// declarations; the transports of imavm_master and imavm_slave call the conversions.
///
/// A declaration calls v(name, values, count, kind) for each floating-point field (a scalar or an
/// array) and v.mode(name, value) for a mode; sequence numbers and flags are not bounded.

#include <algorithm>
#include <cstdint>

#include "imavm/control/leader_controller.hpp"
#include "imavm/teleop/link.hpp"
#include "imavm_link.h"

namespace imavm::dds {

/// What bounds a floating-point field (SampleLimits).
enum class Bound : std::uint8_t {
  stamp,       ///< a session time: 0 .. max_stamp [s]
  echo_stamp,  ///< a stamp echoed back: at most max_stamp; < 0 means none
  clock,       ///< a CLOCK_MONOTONIC reading or a difference of two: finite
  speed,       ///< a velocity: |v| <= max_speed
  force,       ///< a force: |F| <= max_force
  rtt,         ///< a delay: 0 .. max_rtt [s]
  any,         ///< an index, a margin or a pose: finite
};

template <class V>
void fields(const imavm_msgs_OperatorCommand& c, V& v) {
  v("stamp", &c.stamp, 1, Bound::stamp);
  v("sent", &c.sent, 1, Bound::clock);
  v("v_s", c.v_s, 2, Bound::speed);
  v("intent", c.intent, 2, Bound::speed);
  v("f_m", c.f_m, 2, Bound::force);
  v("rtt", &c.rtt, 1, Bound::rtt);
  v("passivity_margin", &c.passivity_margin, 1, Bound::any);
}

template <class V>
void fields(const imavm_msgs_EnvironmentFeedback& f, V& v) {
  v("stamp", &f.stamp, 1, Bound::stamp);
  v("echo_stamp", &f.echo_stamp, 1, Bound::echo_stamp);
  v("echo_sent", &f.echo_sent, 1, Bound::clock);
  v("hold", &f.hold, 1, Bound::clock);
  v("sent", &f.sent, 1, Bound::clock);
  v("forward_leg", &f.forward_leg, 1, Bound::clock);
  v("F_final", f.F_final, 2, Bound::force);
  v("F_avoid", f.F_avoid, 2, Bound::force);
  v("F_guide", f.F_guide, 2, Bound::force);
  v.mode("mode", f.mode);
  v("lambda_stagnation", &f.lambda_stagnation, 1, Bound::any);
  v("lambda_conflict", &f.lambda_conflict, 1, Bound::any);
  v("d_lock", &f.d_lock, 1, Bound::any);
  v("alpha", &f.alpha, 1, Bound::any);
  v("sigma", &f.sigma, 1, Bound::any);
  v("leader_pose", f.leader_pose, 3, Bound::any);
}

/// The formation state's fields before its robots (each robot: pose and velocity, finite).
template <class V>
void fields(const imavm_msgs_FormationState& s, V& v) {
  v("t", &s.t, 1, Bound::stamp);
  v("sigma", &s.sigma, 1, Bound::any);
  v.mode("mode", s.mode);
  v("footprint", s.footprint, 2, Bound::any);
  v("wheels", s.wheels, 3, Bound::any);
  for (std::uint32_t i = 0; i < s.robot_count && i < imavm_msgs_MAX_ROBOTS; ++i) {
    v("robots.pose", s.robots[i].pose, 3, Bound::any);
    v("robots.velocity", s.robots[i].velocity, 3, Bound::any);
  }
}

/// Master -> slave: the command of one haptic tick (seq and `sent` are the transport's).
inline imavm_msgs_OperatorCommand encode(const SlaveCommand<double>& cmd, std::uint64_t seq) {
  imavm_msgs_OperatorCommand c{};
  c.seq = seq;
  c.stamp = cmd.stamp;
  c.v_s[0] = cmd.v_s.x();
  c.v_s[1] = cmd.v_s.y();
  const MasterTelemetry<double>& tel = cmd.telemetry;
  c.intent[0] = tel.intent.x();
  c.intent[1] = tel.intent.y();
  c.f_m[0] = tel.f_m.x();
  c.f_m[1] = tel.f_m.y();
  c.rtt = tel.rtt;
  c.passivity_margin = tel.passivity_margin;
  return c;
}

inline SlaveCommand<double> decode(const imavm_msgs_OperatorCommand& c) {
  SlaveCommand<double> cmd;
  cmd.v_s = Vec2<double>(c.v_s[0], c.v_s[1]);
  cmd.stamp = c.stamp;
  cmd.telemetry.intent = Vec2<double>(c.intent[0], c.intent[1]);
  cmd.telemetry.f_m = Vec2<double>(c.f_m[0], c.f_m[1]);
  cmd.telemetry.rtt = c.rtt;
  cmd.telemetry.passivity_margin = c.passivity_margin;
  return cmd;
}

/// Slave -> master: one control step's feedback and the leader's output it came from (the forces
/// of Eqs. (41)-(42) and the indices, which the master shows and logs). The link stamps (echo_sent
/// .. forward_leg) are the transport's, set per sample.
inline imavm_msgs_EnvironmentFeedback encode(const MasterFeedback<double>& f, const LeaderOutput<double>& lo,
                                             std::uint64_t seq, double stamp) {
  imavm_msgs_EnvironmentFeedback m{};
  m.seq = seq;
  m.stamp = stamp;
  m.echo_stamp = f.echo_stamp;
  m.F_final[0] = f.F.x();
  m.F_final[1] = f.F.y();
  m.F_avoid[0] = lo.haptic.F_avoid_B.x();
  m.F_avoid[1] = lo.haptic.F_avoid_B.y();
  m.F_guide[0] = lo.haptic.F_guide_B.x();
  m.F_guide[1] = lo.haptic.F_guide_B.y();
  m.mode = int(f.mode);
  m.lambda_stagnation = lo.lambda_stagnation;
  m.lambda_conflict = lo.lambda_conflict;
  m.d_lock = lo.D_lock;
  m.alpha = lo.alpha;
  m.sigma = lo.sigma;
  m.leader_pose[0] = f.leader.p_W.x();
  m.leader_pose[1] = f.leader.p_W.y();
  m.leader_pose[2] = f.leader.theta;
  return m;
}

/// The feedback as the master station takes it. F_target, Eq. (43)'s input, is F_avoid + F_guide
/// (HapticOutput::F_target_B), which the predictor leads the received force towards.
inline MasterFeedback<double> decode(const imavm_msgs_EnvironmentFeedback& m) {
  MasterFeedback<double> f;
  f.F = Vec2<double>(m.F_final[0], m.F_final[1]);
  f.F_target = Vec2<double>(m.F_avoid[0] + m.F_guide[0], m.F_avoid[1] + m.F_guide[1]);
  f.mode = m.mode == 1 ? Mode::escape : Mode::assist;
  f.echo_stamp = m.echo_stamp;
  f.leader.p_W = Vec2<double>(m.leader_pose[0], m.leader_pose[1]);
  f.leader.theta = m.leader_pose[2];
  return f;
}

/// Slave -> any: the formation at a control step. `robot(i)` gives robot i's pose, velocity
/// (Vec3, world) and contact flag, leader first; at most MAX_ROBOTS are carried.
template <class Robot>
imavm_msgs_FormationState encode_state(std::uint64_t seq, double t, const LeaderOutput<double>& lo,
                                       bool braking, bool goal_reached, std::size_t robots, Robot robot) {
  imavm_msgs_FormationState st{};
  st.seq = seq;
  st.t = t;
  st.sigma = lo.sigma;
  st.mode = int(lo.mode);
  st.braking = braking;
  st.goal_reached = goal_reached;
  st.robot_count = std::uint32_t(std::min<std::size_t>(robots, imavm_msgs_MAX_ROBOTS));
  for (std::uint32_t i = 0; i < st.robot_count; ++i) {
    const auto r = robot(i);
    for (int c = 0; c < 3; ++c) {
      st.robots[i].pose[c] = r.pose(c);
      st.robots[i].velocity[c] = r.velocity(c);
    }
    st.robots[i].in_contact = r.in_contact;
  }
  return st;
}

}  // namespace imavm::dds
