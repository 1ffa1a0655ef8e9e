# Large formations: 200 seeded random worlds of sixteen followers in a 4 x 4 grid (Eq. (16) slots,
# above formation.trail_max_followers), through clutter, past walls across the way and at U-traps,
# with the standard campaign's operator, channel and disturbances. What the standard campaign's
# twenty sixteen-follower worlds (clutter only) do not press: many robots squeezed between a wall
# and each other. Each run lasts until the formation has arrived, not only the leader.
#
#   imavm_campaign config/campaigns/large_formations.yaml --out out/large                  # tuning seeds
#   imavm_campaign config/campaigns/large_formations.yaml --out out/large_held_out --seed 2000000
#
# The seed below is the tuning range (docs/campaigns.md, "Tuning and reporting"); report on another.
name: large_formations
seed: 600000
defaults:
  followers: 16
  shapes: [grid]
  spacing: [1.0, 1.3]
  goal_distance: [15, 25]
  goal_lateral: [-2, 2]
  obstacles: [2, 6]
  obstacle_size: [0.3, 2.0]
  cylinder_fraction: 0.5
  band: 14
  speed: 0.5
  reaction_time: [0.2, 0.5]
  noise: [0.01, 0.04]
  force_yield: [0.2, 0.4]
  delay: [0.02, 0.08]
  high_delay_fraction: 0.25
  high_delay: [0.15, 0.3]
  jitter: [0.0, 0.02]
  loss: [0.0, 0.05]
  disturbance_force: [0.0, 1.0]
  disturbance_torque: [0.0, 0.1]
  # the run lasts until the formation has arrived too (every follower within 0.5 m of its slot and
  # in sight of the leader), then 2 s, within the duration: what the rear rows do after the leader's
  # goal is measured, not cut off
  formation_tolerance: 0.5
families:
  - {name: clutter, kind: clutter, count: 100}
  - {name: wall, kind: wall, count: 60, wall_length: [3, 10], obstacles: [0, 6]}
  - {name: u_trap, kind: u_trap, count: 40, mouth: [2.4, 4.0], depth: [1.5, 3.0], arch_fraction: 0.3,
     gap_offset: [-0.5, 0.5], obstacles: [0, 6]}
