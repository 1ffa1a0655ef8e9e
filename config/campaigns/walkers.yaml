# People sharing the floor: 400 seeded random worlds in which walkers (cylinders of radius 0.25 m
# that do not avoid the robots) cross, meet, are overtaken by or crowd the formation's way
# (world.obstacles[].motion, docs/scenarios.md). Three robots unless a family says otherwise, the
# standard campaign's operator, channel and disturbances, a few obstacles at rest. The controllers
# know the walkers only from their scans. Each run counts its contacts with walkers apart
# (contacts_moving_obstacle) and those the robot drove into (contacts_moving_obstacle_at_fault).
#
#   imavm_campaign config/campaigns/walkers.yaml --out out/walkers                 # tuning seeds
#   imavm_campaign config/campaigns/walkers.yaml --out out/walkers --seed 2000000  # held-out seeds
#
# World I is drawn from seed + I alone. Keys and ranges: docs/campaigns.md.
name: walkers
seed: 0
defaults:
  followers: 2
  shapes: [wedge, line]
  spacing: [0.9, 1.3]
  goal_distance: [12, 20]
  goal_lateral: [-2, 2]
  obstacles: [0, 4]
  obstacle_size: [0.3, 1.5]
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
  - {name: crossing, kind: clutter, count: 100, walkers: [1, 3], walker_speed: [0.3, 1.2], walker_pattern: crossing}
  - {name: head_on, kind: clutter, count: 100, walkers: [1, 2], walker_speed: [0.3, 1.0], walker_pattern: head_on}
  - {name: overtaking, kind: clutter, count: 100, walkers: [1, 3], walker_speed: [0.15, 0.35], walker_pattern: overtaking}
  - {name: crowd, kind: clutter, count: 100, walkers: [5, 15], walker_speed: [0.3, 1.0], walker_pattern: crowd}
