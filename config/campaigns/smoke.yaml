# The smoke campaign: 30 short worlds, two of each family of standard.yaml plus a few extremes. CI
# runs it for determinism and for no crash, not for outcome thresholds.
#
#   imavm_campaign config/campaigns/smoke.yaml --out out/smoke
name: smoke
seed: 0
defaults:
  followers: 2
  shapes: [wedge, line, column]
  goal_distance: [8, 12]
  obstacles: [2, 6]
  delay: [0.02, 0.08]
  high_delay_fraction: 0.25
  loss: [0.0, 0.05]
  duration_factor: 1.5
  duration_extra: 5
families:
  - {name: clutter, kind: clutter, count: 6}
  - {name: dense, kind: clutter, count: 3, obstacles: [12, 20], obstacle_size: [0.2, 0.6], band: 6}
  - {name: wall, kind: wall, count: 4, wall_length: [3, 8], obstacles: [0, 3]}
  - {name: u_trap, kind: u_trap, count: 4, mouth: [2.4, 4.0], depth: [1.5, 2.5], arch_fraction: 0.5}
  - {name: gap, kind: gap, count: 4, gap: [0.8, 1.6], behind_fraction: 0.5}
  - {name: corridor, kind: corridor, count: 4, corridor_width: [1.4, 3.0], corridor_length: [3, 6]}
  - {name: push, kind: clutter, count: 3, push_fraction: 1.0, followers: [0, 4]}
  - {name: many, kind: clutter, count: 2, followers: 8, shapes: [grid], obstacles: [1, 3], band: 12}
