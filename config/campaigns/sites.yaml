# The sites campaign: worlds drawn on the two shipped site maps (config/maps/, ROS map_server
# format), three robots, the standard campaign's operator, channel and disturbances. Each world puts
# the formation at a random free spot of the map facing a free goal 6-16 m away in a straight line,
# with a way between them (the generator's grid planner), and a few pieces of furniture in free
# cells near the straight line.
#
# The operator steers straight for the goal, as in every campaign: a naive model of a person. So a
# goal behind a long detour (another room of the office) measures the operator model more than the
# controller; `max_detour` bounds the way as a multiple of the straight distance. office and
# warehouse keep it at 1.3; office_far lets it go to 3 (room to room through the corridor).
#
#   imavm_campaign config/campaigns/sites.yaml --out out/sites --seed 2000000   # report seeds
#
# World I is drawn from seed + I alone. Keys and ranges: docs/campaigns.md.
name: sites
seed: 0
defaults:
  followers: 2
  shapes: [wedge, line, column]
  spacing: [0.9, 1.2]
  goal_distance: [6, 16]
  obstacles: [0, 4]
  obstacle_size: [0.3, 0.8]
  cylinder_fraction: 0.5
  band: 4
  max_detour: 1.3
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
  - {name: office, kind: map_patch, count: 80, map: ../maps/office.yaml}
  - {name: warehouse, kind: map_patch, count: 80, map: ../maps/warehouse.yaml}
  - {name: office_far, kind: map_patch, count: 40, map: ../maps/office.yaml, max_detour: 3.0}
