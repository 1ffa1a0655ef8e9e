# A corridor (1.85 m between the wall faces) narrower than the formation's nominal footprint (2.0 m:
# w_nom = 1.6 m plus a 0.4 m chassis), Section 5.3: the formation compresses
# (sigma < 1) inside and recovers after.
name: corridor
duration: 60.0
seed: 3
formation:
  leader: {pose: [0.0, 0.0, 0.0]}
  followers:
    - {offset: [-1.0, 0.8]}
    - {offset: [-1.0, -0.8]}
world:
  obstacles:
    - {type: wall, points: [[4.0, 2.5], [5.0, 1.0], [10.0, 1.0], [11.0, 2.5]], thickness: 0.15}
    - {type: wall, points: [[4.0, -2.5], [5.0, -1.0], [10.0, -1.0], [11.0, -2.5]], thickness: 0.15}
operator:
  type: script
  commands:
    - {t: 0.0, v: [0.5, 0.0]}
goal: {position: [15.0, 0.0], radius: 0.6}
controller: imavm
