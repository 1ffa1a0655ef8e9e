# An office floor from a ROS map_server map (config/maps/office.yaml, made by scripts/make_maps.py):
# the formation drives the 2.4 m corridor past ten doors to its far end, the operator steering for
# the goal; the map's occupied cells are the walls for the physics, the LiDARs and the metrics.
name: office
duration: 120.0
seed: 11
formation:
  leader: {pose: [2.0, 10.0, 0.0]}
  followers:
    - {offset: [-1.0, 0.7]}
    - {offset: [-1.0, -0.7]}
world:
  map: ../maps/office.yaml
operator: {type: goal, goal: [27.5, 10.0], speed: 0.5}
goal: {position: [27.5, 10.0], radius: 0.8}
controller: imavm
