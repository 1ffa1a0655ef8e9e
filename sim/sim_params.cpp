#include "imavm_sim/sim_params.hpp"

#include <cstdio>
#include <sstream>

namespace imavm::sim {

void SimParams::finalize() {
  // one knob per paper symbol: rho_0 of Eqs. (15) and (21) is the field's
  leader.modulation.rho_0 = leader.field.rho_0;
  if (passivity_control != 0.0 && passivity_control != 1.0 && passivity_control != 2.0)
    throw Error("SimParams.damping.passivity_control = " + std::to_string(passivity_control) +
                " is out of range: allowed 0 (off), 1 (energy tank) or 2 (TDPA)");
  damping.passivity_control = static_cast<PassivityControl>(int(passivity_control));
  // the master's stages: the lead replaces the internal model of Eq. (45); without the passivity
  // layer the port has the paper's damping injection (46)-(47) alone
  if (leader.strategy.has(Stage::force_lead)) {
    smith.k_assist = smith.k_escape = 0.0;
  } else {
    lead.share = 0.0;
  }
  if (!leader.strategy.has(Stage::passivity_layer)) damping.passivity_control = PassivityControl::off;
  if (!leader.strategy.has(Stage::force_scaled_damping)) damping.force_scale = 0.0;  // Eq. (47) as printed
  // every robot runs the leader's shared blocks (strategy, field, linking, modulation, formation,
  // safety filter, period, APF gain, capacities), in one assignment
  static_cast<SharedControlParams<double>&>(follower) = leader;
  follower.tracker = tracker;
  leader.validate();
  tracker.validate();
  teleop.validate();
  master.validate();
  lead.validate();
  smith.validate();
  damping.validate();
  check_positive("SimParams", "hand_stiffness", hand_stiffness, "N/m");
  check_non_negative("SimParams", "hand_damping", hand_damping, "N s/m");
}

const std::vector<ParamBinding>& param_bindings() {
#define IMAVM_P(key, unit, expr)                            \
  ParamBinding {                                            \
    key, unit, [](SimParams& s) -> double& { return expr; } \
  }
  static const std::vector<ParamBinding> b = {
      IMAVM_P("field.eta", "", s.leader.field.eta),
      IMAVM_P("field.rho_0", "m", s.leader.field.rho_0),
      IMAVM_P("field.lambda_long", "", s.leader.field.lambda_long),
      IMAVM_P("field.lambda_lat", "", s.leader.field.lambda_lat),
      IMAVM_P("field.d_floor", "m", s.leader.field.d_floor),
      IMAVM_P("field.reference_length", "m", s.leader.field.reference_length),
      IMAVM_P("field.spacing_cap", "m", s.leader.field.spacing_cap),
      IMAVM_P("linking.w_safe", "m", s.leader.linking.w_safe),
      IMAVM_P("linking.delta_res", "m", s.leader.linking.delta_res),
      IMAVM_P("linking.min_spacing", "m", s.leader.linking.min_spacing),
      IMAVM_P("linking.pocket_width", "m", s.leader.linking.pocket_width),
      IMAVM_P("linking.pocket_depth", "m", s.leader.linking.pocket_depth),
      IMAVM_P("modulation.r_safe", "m", s.leader.modulation.r_safe),
      IMAVM_P("modulation.kappa_t", "", s.leader.modulation.kappa_t),
      IMAVM_P("modulation.phi_max", "rad", s.leader.modulation.phi_max),
      IMAVM_P("modulation.delta_hyst", "", s.leader.modulation.delta_hyst),
      IMAVM_P("modulation.intent_memory", "s", s.leader.modulation.intent_memory),
      IMAVM_P("modulation.corner_band", "m", s.leader.modulation.corner_band),
      IMAVM_P("deadlock.r_max", "m", s.leader.deadlock.r_max),
      IMAVM_P("deadlock.omega_window", "rad", s.leader.deadlock.omega_window),
      IMAVM_P("deadlock.omega_saturation", "", s.leader.deadlock.omega_saturation),
      IMAVM_P("deadlock.t_w", "s", s.leader.deadlock.t_w),
      IMAVM_P("deadlock.epsilon", "m", s.leader.deadlock.epsilon),
      IMAVM_P("deadlock.k_s", "", s.leader.deadlock.k_s),
      IMAVM_P("deadlock.min_intent", "m/s", s.leader.deadlock.min_intent),
      IMAVM_P("deadlock.d_th", "", s.leader.deadlock.d_th),
      IMAVM_P("deadlock.t_trig", "s", s.leader.deadlock.t_trig),
      IMAVM_P("deadlock.d_exit", "", s.leader.deadlock.d_exit),
      IMAVM_P("deadlock.t_exit_hold", "s", s.leader.deadlock.t_exit_hold),
      IMAVM_P("deadlock.exit_distance", "m", s.leader.deadlock.exit_distance),
      IMAVM_P("deadlock.t_escape_max", "s", s.leader.deadlock.t_escape_max),
      IMAVM_P("deadlock.t_progress", "s", s.leader.deadlock.t_progress),
      IMAVM_P("deadlock.min_progress_path", "m", s.leader.deadlock.min_progress_path),
      IMAVM_P("deadlock.open_way_length", "m", s.leader.deadlock.open_way_length),
      IMAVM_P("deadlock.open_way_margin", "m", s.leader.deadlock.open_way_margin),
      IMAVM_P("deadlock.open_way_max_stagnation", "", s.leader.deadlock.open_way_max_stagnation),
      IMAVM_P("escape.window", "rad", s.leader.escape.window),
      IMAVM_P("escape.r_view", "m", s.leader.escape.r_view),
      IMAVM_P("escape.v_base", "m/s", s.leader.escape.v_base),
      IMAVM_P("escape.eta_boost", "", s.leader.escape.eta_boost),
      IMAVM_P("escape.follow_distance", "m", s.leader.escape.follow_distance),
      IMAVM_P("escape.clear_range", "m", s.leader.escape.clear_range),
      IMAVM_P("escape.clear_window", "rad", s.leader.escape.clear_window),
      IMAVM_P("escape.t_follow_max", "s", s.leader.escape.t_follow_max),
      IMAVM_P("escape.side_hold", "s", s.leader.escape.side_hold),
      IMAVM_P("escape.pass_distance", "m", s.leader.escape.pass_distance),
      IMAVM_P("arbitration.w1", "", s.leader.arbitration.w1),
      IMAVM_P("arbitration.w2", "", s.leader.arbitration.w2),
      IMAVM_P("arbitration.w3", "", s.leader.arbitration.w3),
      IMAVM_P("arbitration.tau_alpha", "s", s.leader.arbitration.tau_alpha),
      IMAVM_P("arbitration.k_alpha", "", s.leader.arbitration.k_alpha),
      IMAVM_P("haptic.K_h", "N", s.leader.haptic.K_h),
      IMAVM_P("haptic.k_guide", "N", s.leader.haptic.k_guide),
      IMAVM_P("haptic.lambda", "", s.leader.haptic.lambda),
      IMAVM_P("haptic.F_max", "N", s.leader.haptic.F_max),
      IMAVM_P("formation.k_p", "1/s", s.leader.formation.k_p),
      IMAVM_P("formation.lambda_c", "1/N", s.leader.formation.lambda_c),
      IMAVM_P("formation.d_off", "m", s.leader.formation.d_off),
      IMAVM_P("formation.w_nom", "m", s.leader.formation.w_nom),
      IMAVM_P("formation.sigma_min", "", s.leader.formation.sigma_min),
      IMAVM_P("formation.beta", "", s.leader.formation.beta),
      IMAVM_P("formation.max_speed", "m/s", s.leader.formation.max_speed),
      IMAVM_P("formation.trail_max_followers", "", s.leader.formation.trail_max_followers),
      IMAVM_P("formation.trail_spacing", "m", s.leader.formation.trail_spacing),
      IMAVM_P("formation.trail_erase", "m", s.leader.formation.trail_erase),
      IMAVM_P("formation.trail_chord", "m", s.leader.formation.trail_chord),
      IMAVM_P("formation.trail_lookahead", "m", s.leader.formation.trail_lookahead),
      IMAVM_P("formation.column_spacing", "m", s.leader.formation.column_spacing),
      IMAVM_P("formation.trail_clearance", "m", s.leader.formation.trail_clearance),
      IMAVM_P("formation.ahead_distance", "m", s.leader.formation.ahead_distance),
      IMAVM_P("formation.give_way_range", "m", s.leader.formation.give_way_range),
      IMAVM_P("formation.give_way_width", "m", s.leader.formation.give_way_width),
      IMAVM_P("formation.give_way_ramp", "m", s.leader.formation.give_way_ramp),
      IMAVM_P("formation.accel_max", "m/s^2", s.leader.formation.accel_max),
      IMAVM_P("formation.team_margin", "m", s.leader.formation.team_margin),
      IMAVM_P("memory.time", "s", s.follower.memory.time),
      IMAVM_P("memory.cell", "m", s.follower.memory.cell),
      IMAVM_P("safety.d_safe", "m", s.leader.safety.d_safe),
      IMAVM_P("safety.gamma", "1/s", s.leader.safety.gamma),
      IMAVM_P("leader.k_apf", "m/s", s.leader.k_apf),
      IMAVM_P("anftsmc.c1", "1/s", s.tracker.anftsmc.c1),
      IMAVM_P("anftsmc.c2", "", s.tracker.anftsmc.c2),
      IMAVM_P("anftsmc.mu", "", s.tracker.anftsmc.mu),
      IMAVM_P("anftsmc.Phi", "", s.tracker.anftsmc.Phi),
      IMAVM_P("anftsmc.eta", "N", s.tracker.anftsmc.eta),
      IMAVM_P("anftsmc.delta_max", "N", s.tracker.anftsmc.delta_max),
      IMAVM_P("anftsmc.integral_max", "m/s; unbounded without the bounded_integral stage",
              s.tracker.anftsmc.integral_max),
      IMAVM_P("td.r", "m/s^2", s.tracker.td.r),
      IMAVM_P("td.h0", "s", s.tracker.td.h0),
      IMAVM_P("tracker.k_yaw", "1/s", s.tracker.k_yaw),
      IMAVM_P("teleop.gamma_x", "1/s", s.teleop.gamma_x),
      IMAVM_P("teleop.gamma_y", "1/s", s.teleop.gamma_y),
      IMAVM_P("teleop.dead_zone_waist", "rad", s.teleop.dead_zone_waist),
      IMAVM_P("teleop.dead_zone_shoulder", "rad", s.teleop.dead_zone_shoulder),
      IMAVM_P("teleop.max_speed", "m/s", s.teleop.max_speed),
      IMAVM_P("master.m_x", "kg", s.master.m_x),
      IMAVM_P("master.m_y", "kg", s.master.m_y),
      IMAVM_P("master.b_x", "N s/m", s.master.b_x),
      IMAVM_P("master.b_y", "N s/m", s.master.b_y),
      IMAVM_P("lead.share", "0 without the force_lead stage", s.lead.share),
      IMAVM_P("lead.target_smoothing", "", s.lead.target_smoothing),
      IMAVM_P("lead.noise_weight", "", s.lead.noise_weight),
      IMAVM_P("lead.noise_smoothing", "", s.lead.noise_smoothing),
      IMAVM_P("smith.k_assist", "N s/m; 0 with the force_lead stage", s.smith.k_assist),
      IMAVM_P("smith.k_escape", "N s/m; 0 with the force_lead stage", s.smith.k_escape),
      IMAVM_P("damping.b_base", "N s/m", s.damping.b_base),
      IMAVM_P("damping.gamma_T", "1/s", s.damping.gamma_T),
      IMAVM_P("damping.force_scale", "N; 0 without the force_scaled_damping stage", s.damping.force_scale),
      IMAVM_P("damping.b_max", "N s/m", s.damping.b_max),
      IMAVM_P("damping.passivity_control",
              "0 off, 1 energy tank, 2 TDPA; 0 without the passivity_layer stage", s.passivity_control),
      IMAVM_P("operator_hand.stiffness", "N/m", s.hand_stiffness),
      IMAVM_P("operator_hand.damping", "N s/m", s.hand_damping),
  };
#undef IMAVM_P
  return b;
}

std::string default_params_yaml() {
  SimParams s;
  std::ostringstream o;
  o << "# imavm parameters: the built-in defaults (the paper's Tables 1-2 where it gives values).\n"
       "# A scenario's `params:` overrides any of these keys, e.g. params: {field: {eta: 1.5}}.\n"
       "# Regenerate with: imavm_sim --print-params > config/params/default.yaml\n";
  std::string group;
  for (const auto& b : param_bindings()) {
    const auto dot = b.key.find('.');
    const std::string g = b.key.substr(0, dot), k = b.key.substr(dot + 1);
    if (g != group) {
      o << g << ":\n";
      group = g;
    }
    char v[32];
    std::snprintf(v, sizeof v, "%.10g", b.ref(s));
    o << "  " << k << ": " << v;
    if (!b.unit.empty()) o << "  # " << b.unit;
    o << "\n";
  }
  return o.str();
}

}  // namespace imavm::sim
