# Scalability beyond the paper: fifty followers in a 5 x 10 grid (12 m deep) behind the leader,
# driven straight past a post on the centre line, a second one and a box; no contact, and the
# simulator's cost per robot (docs/performance.md).
name: fifty
duration: 130.0
seed: 7
formation:
  leader: {pose: [0.0, 0.0, 0.0]}
  followers:
    - {offset: [-1.20, -2.40]}
    - {offset: [-1.20, -1.20]}
    - {offset: [-1.20, 0.00]}
    - {offset: [-1.20, 1.20]}
    - {offset: [-1.20, 2.40]}
    - {offset: [-2.40, -2.40]}
    - {offset: [-2.40, -1.20]}
    - {offset: [-2.40, 0.00]}
    - {offset: [-2.40, 1.20]}
    - {offset: [-2.40, 2.40]}
    - {offset: [-3.60, -2.40]}
    - {offset: [-3.60, -1.20]}
    - {offset: [-3.60, 0.00]}
    - {offset: [-3.60, 1.20]}
    - {offset: [-3.60, 2.40]}
    - {offset: [-4.80, -2.40]}
    - {offset: [-4.80, -1.20]}
    - {offset: [-4.80, 0.00]}
    - {offset: [-4.80, 1.20]}
    - {offset: [-4.80, 2.40]}
    - {offset: [-6.00, -2.40]}
    - {offset: [-6.00, -1.20]}
    - {offset: [-6.00, 0.00]}
    - {offset: [-6.00, 1.20]}
    - {offset: [-6.00, 2.40]}
    - {offset: [-7.20, -2.40]}
    - {offset: [-7.20, -1.20]}
    - {offset: [-7.20, 0.00]}
    - {offset: [-7.20, 1.20]}
    - {offset: [-7.20, 2.40]}
    - {offset: [-8.40, -2.40]}
    - {offset: [-8.40, -1.20]}
    - {offset: [-8.40, 0.00]}
    - {offset: [-8.40, 1.20]}
    - {offset: [-8.40, 2.40]}
    - {offset: [-9.60, -2.40]}
    - {offset: [-9.60, -1.20]}
    - {offset: [-9.60, 0.00]}
    - {offset: [-9.60, 1.20]}
    - {offset: [-9.60, 2.40]}
    - {offset: [-10.80, -2.40]}
    - {offset: [-10.80, -1.20]}
    - {offset: [-10.80, 0.00]}
    - {offset: [-10.80, 1.20]}
    - {offset: [-10.80, 2.40]}
    - {offset: [-12.00, -2.40]}
    - {offset: [-12.00, -1.20]}
    - {offset: [-12.00, 0.00]}
    - {offset: [-12.00, 1.20]}
    - {offset: [-12.00, 2.40]}
world:
  obstacles:
    - {type: cylinder, center: [9.0, 0.4], radius: 0.4}
    - {type: cylinder, center: [20.0, -3.0], radius: 0.5}
    - {type: box, center: [28.0, 3.5], size: [1.0, 1.0], yaw: 0.3}
operator:
  type: script
  commands:
    - {t: 0.0, v: [0.4, 0.0]}
goal: {position: [36.0, 0.0], radius: 3.0}
controller: imavm
channel: {forward_delay: 0.05, backward_delay: 0.05, jitter: 0.0, loss: 0.0}
disturbance: {force: 0.5, torque: 0.05}
sensors: {lidar: {beams: 360, range: 5.0, noise: 0.01, rate: 20}}
