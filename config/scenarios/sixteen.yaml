# Scalability beyond the paper: sixteen followers in a 4 x 4 grid behind the leader, driven straight
# through an open field past a post on the centre line, a second one and a box: followers go round
# the obstacles with the formation and never touch them or each other.
name: sixteen
duration: 100.0
seed: 7
formation:
  leader: {pose: [0.0, 0.0, 0.0]}
  followers:
    - {offset: [-1.20, -1.80]}
    - {offset: [-1.20, -0.60]}
    - {offset: [-1.20, 0.60]}
    - {offset: [-1.20, 1.80]}
    - {offset: [-2.40, -1.80]}
    - {offset: [-2.40, -0.60]}
    - {offset: [-2.40, 0.60]}
    - {offset: [-2.40, 1.80]}
    - {offset: [-3.60, -1.80]}
    - {offset: [-3.60, -0.60]}
    - {offset: [-3.60, 0.60]}
    - {offset: [-3.60, 1.80]}
    - {offset: [-4.80, -1.80]}
    - {offset: [-4.80, -0.60]}
    - {offset: [-4.80, 0.60]}
    - {offset: [-4.80, 1.80]}
world:
  obstacles:
    - {type: cylinder, center: [9.0, 0.4], radius: 0.4}
    - {type: cylinder, center: [16.0, -2.5], radius: 0.5}
    - {type: box, center: [21.0, 3.5], size: [1.0, 1.0], yaw: 0.3}
operator:
  type: script
  commands:
    - {t: 0.0, v: [0.4, 0.0]}
goal: {position: [30.0, 0.0], radius: 3.0}
controller: imavm
channel: {forward_delay: 0.05, backward_delay: 0.05, jitter: 0.0, loss: 0.0}
disturbance: {force: 0.5, torque: 0.05}
sensors: {lidar: {beams: 360, range: 5.0, noise: 0.01, rate: 20}}
