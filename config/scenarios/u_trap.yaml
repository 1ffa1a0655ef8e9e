# A symmetric U-shaped trap straight ahead of a three-robot formation (Section 5.2). The operator
# pushes forward at 0.5 m/s and gives one transient lateral intent, as in Fig. 5c; the goal is the
# region past the trap (a forward-pushing operator does not steer back to the centre line).
name: u_trap
duration: 90.0
seed: 7
formation:
  leader: {pose: [0.0, 0.0, 0.0]}
  followers:
    - {offset: [-1.0, 0.8]}
    - {offset: [-1.0, -0.8]}
world:
  obstacles:
    - {type: wall, points: [[4.0, 1.2], [6.0, 1.2], [6.0, -1.2], [4.0, -1.2]], thickness: 0.15}
operator:
  type: script
  commands:
    - {t: 0.0, v: [0.5, 0.0]}
    - {t: 5.0, v: [0.5, 0.25]}
    - {t: 5.5, v: [0.5, 0.0]}
goal: {position: [10.0, 0.0], radius: 3.0}   # the region past the trap, the detour lane round an arm included
controller: imavm
channel: {forward_delay: 0.05, backward_delay: 0.05, jitter: 0.0, loss: 0.0}
disturbance: {force: 0.5, torque: 0.05}
sensors: {lidar: {beams: 360, range: 5.0, noise: 0.01, rate: 20}}
