# The standard campaign: 1020 seeded random worlds over the families below, three robots (a leader
# and two followers) unless a family says otherwise, a goal-seeking operator (heads for the goal,
# re-decides every 0.2-0.5 s, noisy, yields to the force it feels), a quarter of the worlds with
# 150-300 ms delay each way, jitter, up to 5 % loss and random disturbances.
#
#   imavm_campaign config/campaigns/standard.yaml --out out/campaign               # tuning seeds
#   imavm_campaign config/campaigns/standard.yaml --out out/held_out --seed 1000000  # report seeds
#
# World I is drawn from seed + I alone. Keys and ranges: docs/campaigns.md.
name: standard
seed: 0
defaults:
  followers: 2
  shapes: [wedge, line]
  spacing: [0.9, 1.3]
  goal_distance: [15, 25]
  goal_lateral: [-2, 2]
  obstacles: [4, 12]
  obstacle_size: [0.3, 2.0]
  cylinder_fraction: 0.5
  band: 10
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
families:
  - {name: clutter, kind: clutter, count: 300}
  - {name: dense, kind: clutter, count: 100, obstacles: [15, 30], obstacle_size: [0.2, 0.7], band: 8}
  - {name: wall, kind: wall, count: 150, wall_length: [3, 10], obstacles: [0, 6]}
  - {name: u_trap, kind: u_trap, count: 150, mouth: [2.4, 4.0], depth: [1.5, 3.0], arch_fraction: 0.3,
     gap_offset: [-0.5, 0.5], obstacles: [0, 6]}
  - {name: gap, kind: gap, count: 150, gap: [0.8, 1.6], behind_fraction: 0.5, wall_length: [4, 12],
     obstacles: [0, 4]}
  - {name: corridor, kind: corridor, count: 150, corridor_width: [1.4, 3.0], corridor_length: [4, 10],
     obstacles: [0, 6]}
  - {name: sixteen, kind: clutter, count: 20, followers: 16, shapes: [grid], spacing: [1.0, 1.3],
     obstacles: [2, 6], band: 14}
