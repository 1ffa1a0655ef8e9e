# imavm parameters: the built-in defaults (the paper's Tables 1-2 where it gives values).
# A scenario's `params:` overrides any of these keys, e.g. params: {field: {eta: 1.5}}.
# Each key: its meaning (and the stage that uses it, where one does) above it; its unit and
# allowed values after it. docs/parameters.md has the same as tables.
# Generated: imavm_sim --print-params > config/params/default.yaml

# the anisotropic distance field, Eqs. (13) and (15)
field:
  # eta, repulsion gain of Eq. (15) per reference_length of boundary (Table 1)
  eta: 2  # N m^2, (0, inf)
  # rho_0, influence radius of Eqs. (15) and (21) (Table 1)
  rho_0: 1.2  # m, (0, inf)
  # longitudinal sensitivity scaling of Eq. (13a)
  lambda_long: 1.5  # (0, inf); lambda_long >= lambda_lat
  # lateral sensitivity scaling of Eq. (13a)
  lambda_lat: 1  # (0, inf)
  # smallest D_i used in Eq. (15): bounds the force
  d_floor: 0.05  # m, (0, inf); d_floor < rho_0
  # boundary length that weighs as one point of Eq. (15)
  reference_length: 1  # m, (0, inf)
  # largest neighbour spacing counted as one surface
  spacing_cap: 0.1  # m, (0, inf)

# virtual linking, Eq. (14), and pocket closing
linking:
  # W_safe of Eq. (14): gaps narrower than this are closed
  w_safe: 0.8  # m, (0, inf)
  # delta_res of Eq. (14): spacing of the virtual points
  delta_res: 0.05  # m, (0, inf); delta_res <= w_safe
  # returns closer than this to the previous point are merged
  min_spacing: 0  # m, [0, inf); min_spacing <= delta_res
  # (pocket_closing) pockets with a mouth narrower than this are closed
  pocket_width: 2.6  # m, [0, inf)
  # (pocket_closing) range jump that opens a pocket
  pocket_depth: 0.3  # m, (0, inf)
  # (pocket_closing) points scanned for a pocket's far side
  max_lookahead: 200  # integer in [1, 1e+06]

# the modulation, Eqs. (19)-(22)
modulation:
  # safety radius: the boundary dS is D_min = r_safe
  r_safe: 0.4  # m, [0, inf); r_safe < field.rho_0
  # tangential gain: lambda_t = 1 + kappa_t on the boundary (Eq. (21))
  kappa_t: 0.6  # [0, inf)
  # chiral tilt on the boundary (Eq. (20))
  phi_max: 0.7854  # rad, [0, 1.4]
  # delta_hyst of Eq. (19) on the normalised command (Table 1)
  delta_hyst: 0.15  # [0, 1)
  # k_chi before the operator first leans to a side
  initial_k_chi: 1  # integer in [-1, 1]; initial_k_chi = -1 or 1
  # (early_intent) a lean given with no obstacle in range picks the side of the next one met within this long
  intent_memory: 5  # s, [0, inf)
  # damp the normal component also when moving away (Eq. (22) without the tail rule)
  tail_effect: false  # true | false
  # clearance beyond r_safe within which a second wall in range constrains the velocity (Theorem 2 at corners)
  corner_band: 0.1  # m, (0, inf)

# the deadlock indices and trigger, Eqs. (23)-(32)
deadlock:
  # R_max of Eq. (23): obstacles beyond it do not count
  r_max: 2.5  # m, (0, inf)
  # perception window of Eq. (23) about the intended direction
  omega_window: 3.14159265358979  # rad, (0, 6.28319]
  # sigma(.) of Eq. (23) reaches 1 at (R_max - d) / R_max = this
  omega_saturation: 0.5  # (0, 1]
  # T_w of Eq. (24)
  t_w: 1  # s, (0, inf)
  # epsilon of Eq. (24)
  epsilon: 0.01  # m, (0, inf)
  # k_s of Eq. (25): lambda_stag = exp(-k_s eta_motion)
  k_s: 5  # (0, inf)
  # commanded speed below which the operator is not asking: no conflict, no stagnation
  min_intent: 0.05  # m/s, [0, inf)
  # D_th of Eq. (32) (Table 1)
  d_th: 0.5  # (0, 1)
  # T_trig of Eq. (32) (Table 1)
  t_trig: 1.5  # s, [0, inf)
  # leave ESCAPE only once D_lock < d_exit ...
  d_exit: 0.25  # [0, 1]; d_exit <= d_th
  # ... held for this long ...
  t_exit_hold: 0.5  # s, [0, inf)
  # ... and this far from the entry point (Fig. 6's retreat)
  exit_distance: 0.5  # m, [0, inf)
  # ESCAPE ends after this long in any case
  t_escape_max: 8  # s, (0, inf)
  # (progress) window of the net-progress index
  t_progress: 5  # s, (0, inf)
  # (progress) commanded path over the window below which the progress index is 0
  min_progress_path: 1  # m, (0, inf)
  # (progress) the progress index counts only while a return lies this far ahead along the intent (0: always)
  open_way_length: 1  # m, [0, inf)
  # (progress) ... within half the width + safety.d_safe + this of its line
  open_way_margin: 0.05  # m, [0, inf)
  # (progress) ... while lambda_stag of Eq. (25) is at or below this (1: moving or not)
  open_way_max_stagnation: 0.7  # (0, 1]

# the free-flux escape, Eqs. (33)-(36), and boundary following
escape:
  # angular width of the window 1_W of Eq. (33)
  window: 0.7  # rad, (0, 6.28319]
  # R_view of Eq. (33)
  r_view: 3  # m, (0, inf)
  # v_base of Eq. (36)
  v_base: 0.5  # m/s, (0, inf)
  # eta_boost of Eq. (36)
  eta_boost: 1.5  # [1, 10]
  # (boundary_follow) after the retreat, the boundary is followed at this D_min ...
  follow_distance: 0.6  # m, (0, inf)
  # (boundary_follow) ... until every beam within clear_window of the operator's direction reaches this far ...
  clear_range: 3  # m, (0, inf)
  # (boundary_follow) ... (that window) ...
  clear_window: 0.6  # rad, (0, 3.14159]
  # (boundary_follow) ... and the robot is this far past its entry point along the operator's direction ...
  pass_distance: 1  # m, [0, inf)
  # (boundary_follow) ... or this long
  t_follow_max: 30  # s, (0, inf)
  # (boundary_follow) after it the detour side is held this long
  side_hold: 4  # s, [0, inf)

# the authority blend, Eqs. (37)-(39)
arbitration:
  # weight of Omega in Eq. (38)
  w1: 0.3  # [0, inf)
  # weight of lambda_stagnation in Eq. (38)
  w2: 0.3  # [0, inf)
  # weight of lambda_conflict in Eq. (38)
  w3: 0.4  # [0, inf); w1 + w2 + w3 = 1 (the weights of Eq. (38) sum to one)
  # time constant of S_smooth, the first-order filter of Eq. (38)
  tau_alpha: 0.4  # s, [0, inf)
  # k_alpha of Eq. (39): at alpha = 1 the operator keeps 1 - k_alpha of the vortex velocity
  k_alpha: 0.5  # [0, 1)

# the haptic cues, Eqs. (40)-(44)
haptic:
  # K_h of Eq. (41) (Table 1)
  K_h: 1  # N, [0, inf)
  # k_guide of Eq. (42) (Table 1)
  k_guide: 0.25  # N, [0, inf)
  # lambda of Eq. (43) per control step
  lambda: 0.3  # (0, 1]
  # F_max of Eq. (44)
  F_max: 2  # N, (0, inf)

# the formation, Eqs. (16)-(18) and (48)-(53), and the followers' stages
formation:
  # k_p of Eq. (18) (Table 2)
  k_p: 1.5  # 1/s, (0, inf)
  # lambda_c of Eq. (51)
  lambda_c: 2  # 1/N, [0, inf)
  # d_off of Eq. (49): twice r_safe, so a compressed slot stays outside the safety boundary
  d_off: 0.8  # m, [0, inf)
  # w_nom of Eq. (49) (Table 2)
  w_nom: 1.6  # m, (0, inf)
  # sigma_min of Eq. (49)
  sigma_min: 0.35  # (0, 1]
  # beta of Eq. (50) per formation step
  beta: 0.3  # (0, 1]
  # centre of the left sector of Eq. (48); the right one is its mirror
  sector_center: 1.5707963267948966  # rad, (0, 3.14159)
  # half width of each lateral sector of Eq. (48)
  sector_half_width: 0.5236  # rad, (0, 1.5708]
  # every robot's speed limit: |v_L| and v_raw
  max_speed: 1.2  # m/s, (0, inf)
  # (trail) formations of more followers keep Eq. (16)'s slots
  trail_max_followers: 8  # integer in [0, 1024]
  # (trail) a trail point is kept every this much of the leader's travel
  trail_spacing: 0.2  # m, (0, inf)
  # (trail) the leader back within this of its trail cuts the loop
  trail_erase: 0.3  # m, (0, inf)
  # (trail) half chord of the trail's tangent: smooths the leader's chatter
  trail_chord: 0.5  # m, (0, inf)
  # (trail) a follower compresses for what the trail meets this far ahead of its slot
  trail_lookahead: 1  # m, [0, inf)
  # (trail) arc length between robots in single file
  column_spacing: 1  # m, (0, inf)
  # (trail) a slot is laid off the trail only as far as this clears the obstacle points
  trail_clearance: 0.3  # m, (0, inf)
  # the passage ahead of the leader is measured this far along its nominal motion (0: not at all)
  ahead_distance: 2  # m, [0, inf)
  # (give_way) a follower this far or nearer ahead of the leader's nominal motion ...
  give_way_range: 2  # m, (0, inf)
  # (give_way) ... and this near its line gives way
  give_way_width: 0.8  # m, (0, inf)
  # (give_way) beyond the give-way zone's edges the rule fades out over this
  give_way_ramp: 0.2  # m, (0, inf)
  # (slew_limit) a follower's command changes by at most this before its safety filter
  accel_max: 4  # m/s^2, (0, inf)
  # (team_filter) returns this near a teammate's footprint are its own, not an obstacle's
  team_margin: 0.1  # m, [0, inf)

# the followers' obstacle memory
memory:
  # (obstacle_memory) a point not seen again for this long is forgotten (0: no memory)
  time: 30  # s, [0, inf)
  # (obstacle_memory) one point is kept per square cell of this side
  cell: 0.1  # m, (0, inf)
  # (obstacle_memory) points held at most (further ones are not kept)
  capacity: 4096  # integer in [1, 1.07374e+09]

# the CBF safety filter
safety:
  # (safety_filter) margin kept between the footprint and every obstacle point
  d_safe: 0.1  # m, [0, inf)
  # (safety_filter) CBF rate, gamma dt <= 1
  gamma: 2  # 1/s, (0, inf)
  # (safety_filter) direction sectors, one constraint each
  sectors: 12  # integer in [4, 16]
  # (safety_filter) further constraints added after the check over all points
  max_extra: 8  # integer in [0, 12]
  # (moving_obstacles) a moving point's closing speed counted this many standard deviations above its estimate
  closing_sigmas: 2  # [0, 5]

# the unseen_space stage's memory of what the sensors saw
visibility:
  # (unseen_space) cell size of the visibility memory
  cell: 0.1  # m, [0.02, 0.5]
  # (unseen_space) how long a seen cell is remembered
  memory: 30  # s, [0, 3600]
  # (unseen_space) unseen cells within this distance of the footprint count as occupied
  horizon: 1  # m, [0.05, 10]
  # (unseen_space) half side of the remembered window around the robot
  extent: 6  # m, [1, 60]; extent >= horizon + 1 m
  # (unseen_space) in ESCAPE the leader turns until its retreat lies this far inside a covered sector
  look_margin: 0.35  # rad, [0, 1.5]
  # (unseen_space) in ESCAPE the leader turns to see unseen space its retreat would enter
  look: true  # true | false

# the moving_obstacles stage's tracker of the scans' clusters
movers:
  # (moving_obstacles) returns this close are one cluster ...
  cluster_gap: 0.2  # m, (0, inf)
  # (moving_obstacles) ... or as close as a surface at this angle to the beams puts them
  breakpoint_angle: 0.17  # rad, (0, 1.5)
  # (moving_obstacles) wider clusters are structure, not tracked
  max_extent: 1  # m, (0, inf)
  # (moving_obstacles) a cluster this near a track's prediction updates it
  gate: 0.6  # m, (0, inf)
  # (moving_obstacles) white-acceleration process noise
  accel_noise: 0.7  # m/s^2, (0, inf)
  # (moving_obstacles) std dev of a cluster's centroid
  measurement_noise: 0.03  # m, (0, inf)
  # (moving_obstacles) hits before a track is confirmed
  confirm: 3  # integer in [1, 1000]
  # (moving_obstacles) scans without a hit before a track is dropped
  max_missed: 5  # integer in [0, 1000]
  # (moving_obstacles) a confirmed track faster than this moves
  moving_speed: 0.2  # m/s, [0, inf)
  # (moving_obstacles) tracks held at most
  capacity: 32  # integer in [1, 4096]
  # (moving_obstacles) a mover's returns lay in space seen free this many scans back ...
  history: 8  # integer in [1, 64]
  # (moving_obstacles) ... by at least this much short of that scan's return
  free_margin: 0.1  # m, (0, inf)

# the orca baseline's velocity obstacles
orca:
  # ORCA's horizon for moving obstacles and teammates
  time_horizon: 2  # s, (0, inf)
  # ORCA's horizon for points at rest
  time_horizon_static: 1  # s, (0, inf)
  # added to every combined radius
  margin: 0.1  # m, [0, inf)
  # direction sectors, the nearest point of each
  sectors: 12  # integer in [4, 16]

# every robot's shared block
leader:
  # the apf baseline's velocity per unit repulsion
  k_apf: 0.05  # m/s, [0, inf)

# the ANFTSMC torque law, Eqs. (54)-(59)
anftsmc:
  # c1 (alpha of Eq. (56)) (Table 2)
  c1: 2  # 1/s, (0, inf)
  # c2 (beta of Eq. (56)) (Table 2)
  c2: 1  # (0, inf)
  # exponent numerator of Eq. (56)
  p: 5  # integer in [1, 99]; p < q (the finite-time condition of Eq. (84))
  # exponent denominator of Eq. (56)
  q: 6  # integer in [2, 100]
  # adaptation rate mu of Eq. (59) (Table 2)
  mu: 1.5  # [0, inf)
  # boundary layer Phi of Eq. (58) (Table 2)
  Phi: 0.05  # (0, inf)
  # switching gain eta of Eq. (58)
  eta: 0.5  # N, [0, inf)
  # upper bound of delta^ of Eq. (59)
  delta_max: 50  # N, [0, inf)
  # (bounded_integral) bound of each component of the integral of Eq. (56)
  integral_max: 0.1  # m/s, (0, inf)

# the tracking differentiator ahead of the ANFTSMC
td:
  # speed factor: the largest |d x2/dt| of the tracking differentiator
  r: 40  # m/s^2, (0, inf)
  # filter factor, >= the step; larger smooths more
  h0: 0.01  # s, (0, inf)

# the velocity tracker
tracker:
  # yaw hold gain: omega_ref = k_yaw wrap(theta_ref - theta)
  k_yaw: 2  # 1/s, [0, inf)

# the master's mapping, Eqs. (7), (8) and (11)
teleop:
  # waist lever arm of Eq. (8)
  l_1: 0.133  # m, (0, inf)
  # shoulder lever arm of Eq. (8)
  l_2: 0.133  # m, (0, inf)
  # delta_w of Eq. (7)
  dead_zone_waist: 0.02  # rad, [0, inf)
  # delta_s of Eq. (7)
  dead_zone_shoulder: 0.02  # rad, [0, inf)
  # Gamma of Eq. (11), x: stylus displacement to slave velocity
  gamma_x: 10  # 1/s, (0, inf)
  # Gamma of Eq. (11), y
  gamma_y: 10  # 1/s, (0, inf)
  # saturation of |v_s| (keeps the direction)
  max_speed: 1  # m/s, (0, inf)

# the master device, Eq. (10)
master:
  # equivalent inertia along x (Eq. (10))
  m_x: 0.1  # kg, (0, inf)
  # equivalent inertia along y (Eq. (10))
  m_y: 0.1  # kg, (0, inf)
  # physical damping along x (Eq. (10))
  b_x: 0.5  # N s/m, [0, inf)
  # physical damping along y (Eq. (10))
  b_y: 0.5  # N s/m, [0, inf)
  # workspace half-width: the stylus stops at the edge
  max_displacement: 0.1  # m, (0, inf)

# the force_lead stage
lead:
  # (force_lead) share of the sample's estimated age the force is led by (0: no lead)
  share: 1  # [0, 1]
  # (force_lead) beta: weight of a new target in u_bar
  target_smoothing: 0.6  # (0, 1]
  # (force_lead) c: weight of the target's noise against the gap (0: no shrink)
  noise_weight: 1  # [0, inf)
  # (force_lead) mu: weight of a new step in sigma^2
  noise_smoothing: 0.1  # (0, 1]

# the Smith predictor, Eq. (45)
smith:
  # K of Eq. (45) in ASSIST; 0 with the force_lead stage
  k_assist: 1  # N s/m, [0, inf)
  # K of Eq. (45) in ESCAPE; 0 with the force_lead stage
  k_escape: 0.25  # N s/m, [0, inf)
  # longest round trip the predictor's ring covers
  max_rtt: 1  # s, (0, inf)

# the damping injection, Eqs. (46)-(47), and the passivity layer
damping:
  # b_base of Eq. (47)
  b_base: 1  # N s/m, [0, inf)
  # gamma of Eq. (47): B_inj doubles at a 1/gamma_T round trip
  gamma_T: 5  # 1/s, [0, inf)
  # (passivity_layer) the passivity layer: off, the energy tank or Ryu and Hannaford's TDPA
  passivity_control: energy_tank  # off | energy_tank | tdpa
  # upper bound of the total injected damping (also the TDPA's alpha_max)
  b_max: 20  # N s/m, (0, inf)
  # (force_scaled_damping) the delay term of Eq. (47) in proportion to min(1, |F*| / force_scale) (0: as printed)
  force_scale: 2  # N, [0, inf)
  # (passivity_layer) the energy tank counts the device's own damping B_m as dissipation
  credit_device_damping: false  # true | false

# the simulated operator's hand
operator_hand:
  # the simulated hand's grip: force per metre between its target and the stylus
  stiffness: 150  # N/m, (0, inf)
  # the simulated hand's damping
  damping: 2  # N s/m, [0, inf)
