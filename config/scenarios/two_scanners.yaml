# The comprehensive course of Section 5.4 (comprehensive.yaml) with the sensors of a common
# Mecanum platform instead of one ideal 360 deg LiDAR at the centre: two 270 deg scanners at bumper
# height on opposite corners, each facing out, 270 beams, 20 Hz (docs/scenarios.md, sensors.lidars).
# The controllers read their merged centre scan; the chassis hides a sector from each scanner, and
# the unseen_space stage remembers what the robot saw and treats the rest as occupied.
name: two_scanners
duration: 120.0
seed: 11
formation:
  leader: {pose: [0.0, 0.0, 0.0]}
  followers:
    - {offset: [-1.0, 0.8]}
    - {offset: [-1.0, -0.8]}
world:
  obstacles:
    - {type: wall, points: [[6.0, 1.2], [8.0, 1.2], [8.0, -1.2], [6.0, -1.2]], thickness: 0.15}
    - {type: wall, points: [[15.0, 4.6], [16.0, 3.3], [21.0, 3.3], [22.0, 4.6]], thickness: 0.15}
    - {type: wall, points: [[15.0, -0.4], [16.0, 0.9], [21.0, 0.9], [22.0, -0.4]], thickness: 0.15}
    - {type: wall, points: [[30.0, 1.3], [30.0, 7.0]], thickness: 0.15}
operator:
  type: script
  commands:
    - {t: 0.0, v: [0.5, 0.0]}
    - {t: 9.0, v: [0.5, 0.25]}
    - {t: 9.5, v: [0.5, 0.0]}
    - {t: 60.0, v: [0.5, -0.25]}
    - {t: 60.5, v: [0.5, 0.0]}
goal: {position: [38.0, 0.5], radius: 2.5}
controller: imavm
channel: {forward_delay: 0.05, backward_delay: 0.05, jitter: 0.0, loss: 0.0}
disturbance: {force: 0.5, torque: 0.05}
sensors:
  lidar: {range: 5.0, noise: 0.01, rate: 20}
  lidars:
    - {pose: [0.25, 0.2, 0.7854], fov: 4.7124, beams: 270}     # front-left corner, facing +45 deg
    - {pose: [-0.25, -0.2, -2.3562], fov: 4.7124, beams: 270}  # rear-right corner, facing -135 deg
