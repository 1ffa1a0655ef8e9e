# imavm parameters: the built-in defaults (the paper's Tables 1-2 where it gives values).
# A scenario's `params:` overrides any of these keys, e.g. params: {field: {eta: 1.5}}.
# Regenerate with: imavm_sim --print-params > config/params/default.yaml
field:
  eta: 2
  rho_0: 1.2  # m
  lambda_long: 1.5
  lambda_lat: 1
  d_floor: 0.05  # m
  reference_length: 1  # m
  spacing_cap: 0.1  # m
linking:
  w_safe: 0.8  # m
  delta_res: 0.05  # m
  min_spacing: 0  # m
  pocket_width: 2.6  # m
  pocket_depth: 0.3  # m
modulation:
  r_safe: 0.4  # m
  kappa_t: 0.6
  phi_max: 0.7854  # rad
  delta_hyst: 0.15
  intent_memory: 5  # s
  corner_band: 0.1  # m
deadlock:
  r_max: 2.5  # m
  omega_window: 3.141592654  # rad
  omega_saturation: 0.5
  t_w: 1  # s
  epsilon: 0.01  # m
  k_s: 5
  min_intent: 0.05  # m/s
  d_th: 0.5
  t_trig: 1.5  # s
  d_exit: 0.25
  t_exit_hold: 0.5  # s
  exit_distance: 0.5  # m
  t_escape_max: 8  # s
  t_progress: 5  # s
  min_progress_path: 1  # m
  open_way_length: 1  # m
  open_way_margin: 0.05  # m
  open_way_max_stagnation: 0.7
escape:
  window: 0.7  # rad
  r_view: 3  # m
  v_base: 0.5  # m/s
  eta_boost: 1.5
  follow_distance: 0.6  # m
  clear_range: 3  # m
  clear_window: 0.6  # rad
  t_follow_max: 30  # s
  side_hold: 4  # s
  pass_distance: 1  # m
arbitration:
  w1: 0.3
  w2: 0.3
  w3: 0.4
  tau_alpha: 0.4  # s
  k_alpha: 0.5
haptic:
  K_h: 1  # N
  k_guide: 0.25  # N
  lambda: 0.3
  F_max: 2  # N
formation:
  k_p: 1.5  # 1/s
  lambda_c: 2  # 1/N
  d_off: 0.8  # m
  w_nom: 1.6  # m
  sigma_min: 0.35
  beta: 0.3
  max_speed: 1.2  # m/s
  trail_max_followers: 8
  trail_spacing: 0.2  # m
  trail_erase: 0.3  # m
  trail_chord: 0.5  # m
  trail_lookahead: 1  # m
  column_spacing: 1  # m
  trail_clearance: 0.3  # m
  ahead_distance: 2  # m
  give_way_range: 2  # m
  give_way_width: 0.8  # m
  give_way_ramp: 0.2  # m
  accel_max: 4  # m/s^2
  team_margin: 0.1  # m
memory:
  time: 30  # s
  cell: 0.1  # m
safety:
  d_safe: 0.1  # m
  gamma: 2  # 1/s
leader:
  k_apf: 0.05  # m/s
anftsmc:
  c1: 2  # 1/s
  c2: 1
  mu: 1.5
  Phi: 0.05
  eta: 0.5  # N
  delta_max: 50  # N
  integral_max: 0.1  # m/s; unbounded without the bounded_integral stage
td:
  r: 40  # m/s^2
  h0: 0.01  # s
tracker:
  k_yaw: 2  # 1/s
teleop:
  gamma_x: 10  # 1/s
  gamma_y: 10  # 1/s
  dead_zone_waist: 0.02  # rad
  dead_zone_shoulder: 0.02  # rad
  max_speed: 1  # m/s
master:
  m_x: 0.1  # kg
  m_y: 0.1  # kg
  b_x: 0.5  # N s/m
  b_y: 0.5  # N s/m
lead:
  share: 1  # 0 without the force_lead stage
  target_smoothing: 0.6
  noise_weight: 1
  noise_smoothing: 0.1
smith:
  k_assist: 1  # N s/m; 0 with the force_lead stage
  k_escape: 0.25  # N s/m; 0 with the force_lead stage
damping:
  b_base: 1  # N s/m
  gamma_T: 5  # 1/s
  force_scale: 2  # N; 0 without the force_scaled_damping stage
  b_max: 20  # N s/m
  passivity_control: 1  # 0 off, 1 energy tank, 2 TDPA; 0 without the passivity_layer stage
operator_hand:
  stiffness: 150  # N/m
  damping: 2  # N s/m
