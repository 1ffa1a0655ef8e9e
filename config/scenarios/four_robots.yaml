# Section 5.5: scalability, a four-robot formation (n = 3 followers, a diamond) through the U-trap
# of Section 5.2 and past two pillars, with one transient lateral intent (Fig. 19).
name: four_robots
duration: 90.0
seed: 5
formation:
  leader: {pose: [0.0, 0.0, 0.0]}
  followers:
    - {offset: [-1.0, 0.8]}
    - {offset: [-1.0, -0.8]}
    - {offset: [-2.0, 0.0]}
world:
  obstacles:
    - {type: wall, points: [[5.0, 1.2], [7.0, 1.2], [7.0, -1.2], [5.0, -1.2]], thickness: 0.15}
    - {type: cylinder, center: [13.0, 3.5], radius: 0.3}
    - {type: cylinder, center: [16.0, 0.8], radius: 0.3}
operator:
  type: script
  commands:
    - {t: 0.0, v: [0.5, 0.0]}
    - {t: 7.0, v: [0.5, 0.25]}
    - {t: 7.5, v: [0.5, 0.0]}
goal: {position: [22.0, 2.0], radius: 2.5}
controller: imavm
channel: {forward_delay: 0.05, backward_delay: 0.05, jitter: 0.0, loss: 0.0}
disturbance: {force: 0.5, torque: 0.05}
sensors: {lidar: {beams: 360, range: 5.0, noise: 0.01, rate: 20}}
