# People and a cart on the formation's floor (not in the paper): a hall 6 m wide, one person crossing
# the way to and fro, one walking head-on, a cart wandering at random near the goal, and two boxes at
# rest. The walkers do not avoid the robots, and the controllers know them only from the scans
# (docs/scenarios.md, world.obstacles[].motion); their contacts are counted apart in summary.json
# (contacts_moving_obstacle, contacts_moving_obstacle_at_fault).
name: walkers
duration: 80.0
seed: 11
formation:
  leader: {pose: [0.0, 0.0, 0.0]}
  followers:
    - {offset: [-1.0, 0.8]}
    - {offset: [-1.0, -0.8]}
world:
  obstacles:
    - {type: wall, points: [[-3.0, 3.0], [18.0, 3.0]], thickness: 0.15}
    - {type: wall, points: [[-3.0, -3.0], [18.0, -3.0]], thickness: 0.15}
    - {type: box, center: [3.0, 2.0], size: [1.0, 1.0]}
    - {type: box, center: [11.5, -1.8], size: [1.2, 0.8], yaw: 0.3}
    # a person crossing the hall at 0.8 m/s, to and fro
    - {type: cylinder, center: [5.0, -2.5], radius: 0.25, motion: {waypoints: [[5.0, 2.5]], speed: 0.8, loop: true}}
    # a person walking the other way along the hall, from 4 s on
    - {type: cylinder, center: [16.0, 0.6], radius: 0.25, motion: {waypoints: [[-2.0, 0.6]], speed: 0.6, start: 4.0}}
    # a cart wandering near the goal
    - {type: box, center: [9.0, 1.5], size: [0.6, 0.4], motion: {walk: [[8.0, -2.4], [10.5, 2.4]], speed: 0.4}}
operator: {type: goal, goal: [14.0, 0.0], speed: 0.5}
goal: {position: [14.0, 0.0], radius: 0.8}
controller: imavm
channel: {forward_delay: 0.05, backward_delay: 0.05, jitter: 0.0, loss: 0.0}
disturbance: {force: 0.5, torque: 0.05}
sensors: {lidar: {beams: 360, range: 5.0, noise: 0.01, rate: 20}}
