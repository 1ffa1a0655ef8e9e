# A deep U-shaped trap wider than the formation's pocket width (Section 5.2, Fig. 6): the formation
# enters, stalls at the back wall, and the deadlock detector hands control to the escape along the
# maximum free-flux heading (the leader retreats towards the mouth). The operator, guided out, then
# backs out of the mouth and steers around the trap.
name: u_trap_escape
duration: 90.0
seed: 7
formation:
  leader: {pose: [0.0, 0.0, 0.0]}
  followers:
    - {offset: [-1.0, 0.8]}
    - {offset: [-1.0, -0.8]}
world:
  obstacles:
    - {type: wall, points: [[3.0, 1.7], [6.0, 1.7], [6.0, -1.7], [3.0, -1.7]], thickness: 0.15}
operator:
  type: script
  commands:
    - {t: 0.0, v: [0.5, 0.0]}
    - {t: 20.0, v: [-0.5, 0.0]}
    - {t: 25.0, v: [0.0, 0.5]}
    - {t: 30.0, v: [0.5, 0.0]}
# the region past the trap, on either side: the trap is symmetric and the second escape (the
# script drives back into the mouth on the trap's axis) may leave it above or below
goal: {position: [10.0, 0.0], radius: 3.5}
controller: imavm
