#pragma once
/// @file master_view.hpp
/// What imavm_master's console shows: the remote site as the master receives it over DDS. The
/// formation state (every robot's pose and velocity, 20 Hz), the feedback (mode, the indices, α,
/// σ, F_avoid, F_guide) and the master's own telemetry (intent, the command it sent, F_master,
/// RTT, passivity margin) become one row in signals.csv's column names per formation state, so the
/// page reads it as it reads the slave's log. Columns the master does not receive (v_L, Ω, the
/// followers' errors, clearance, walkers) are absent; the page shows them as missing.

#include <string>

#include "console/console_server.hpp"
#include "console/scene_json.hpp"
#include "dds/codec.hpp"
#include "imavm_sim/number_format.hpp"

namespace imavm::console {

class MasterView {
 public:
  MasterView(ConsoleServer& server, const sim::Scenario& sc) : server_(server), sc_(sc) {
    row_.reserve(16384);
  }

  /// A new formation state arrived with `fb` the newest feedback, `tel` and `v_s` the master's
  /// latest telemetry and command. The scene and the header are set at the first state (the
  /// robots' geometry and count come with it: one allocation, once); every row after that is
  /// formatted into reserved memory and queued without waiting (ConsoleServer::publish).
  void on_state(const imavm_msgs_FormationState& st, const imavm_msgs_EnvironmentFeedback& fb,
                const MasterTelemetry<double>& tel, const Vec2<double>& v_s) {
    if (st.finished) {
      server_.publish_end(st.goal_reached ? "goal reached" : "run ended, goal not reached");
      return;
    }
    if (robots_ == 0) start(st);
    row_.clear();
    put(st.t);
    for (std::uint32_t i = 0; i < robots_; ++i) {
      const std::uint32_t k = i < st.robot_count ? i : 0;
      for (int c = 0; c < 3; ++c) put(st.robots[k].pose[c]);
      for (int c = 0; c < 3; ++c) put(st.robots[k].velocity[c]);
    }
    const double v[] = {
        tel.intent.x(),     tel.intent.y(), v_s.x(),     v_s.y(),     double(fb.mode), fb.lambda_stagnation,
        fb.lambda_conflict, fb.d_lock,      fb.alpha,    fb.sigma,    fb.F_avoid[0],   fb.F_avoid[1],
        fb.F_guide[0],      fb.F_guide[1],  tel.f_m.x(), tel.f_m.y(), tel.rtt,         tel.passivity_margin};
    for (double x : v) put(x);
    row_.pop_back();  // the last comma
    server_.publish(row_);
  }

 private:
  void start(const imavm_msgs_FormationState& st) {
    robots_ = st.robot_count;
    sim::RobotModel m;
    m.length = st.footprint[0];
    m.width = st.footprint[1];
    m.params.l_x = st.wheels[0];
    m.params.l_y = st.wheels[1];
    m.params.wheel_radius = st.wheels[2];
    server_.set_scene(scene_json(sc_, m));
    std::string h = "t";
    for (std::uint32_t i = 0; i < robots_; ++i) {
      const std::string r = i == 0 ? "leader" : "f" + std::to_string(i);
      for (const char* c : {"x", "y", "theta", "vx", "vy", "omega"}) h += "," + r + "_" + c;
    }
    h += ",intent_long,intent_lat,cmd_long,cmd_lat,mode,lambda_stagnation,lambda_conflict,D_lock,alpha,sigma,"
         "F_avoid_x,F_avoid_y,F_guide_x,F_guide_y,F_master_x,F_master_y,rtt,passivity_margin";
    server_.set_header(h);
  }
  void put(double x) {
    sim::append_number(row_, x);
    row_ += ',';
  }

  ConsoleServer& server_;
  const sim::Scenario& sc_;
  std::string row_;
  std::uint32_t robots_ = 0;
};

}  // namespace imavm::console
