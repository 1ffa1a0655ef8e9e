# Section 5.4: comprehensive long-distance navigation of a triangle formation past a U opening, a
# narrow corridor and a long wall (Figs. 14-18). The operator pushes forward at 0.5 m/s throughout
# and gives two brief lateral intents, as in Fig. 15c: +0.25 m/s before the U opening (the detour
# side) and -0.25 m/s before the long wall. The corridor is 2.25 m between wall faces (the
# formation is 2.1 m wide at sigma = 1 and keeps r_safe from each wall), so it must compress.
# Layout differs from the paper's (which is not given in numbers): the course runs along +x, U at
# x = 6-8, corridor x = 16-21, wall at x = 30. Outcomes here are sensitive to the corridor width at
# the 5 cm level: at 2.15 and 2.20 m a follower touches the entrance (see docs/results.md).
name: comprehensive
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
sensors: {lidar: {beams: 360, range: 5.0, noise: 0.01, rate: 20}}
