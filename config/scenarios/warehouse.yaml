# A warehouse from a ROS map_server map (config/maps/warehouse.yaml, made by scripts/make_maps.py):
# from the west cross aisle the formation takes a 2.6 m aisle between rack rows, crosses to the
# next aisle through the cut in the middle of the racks and leaves by the east cross aisle; the
# operator steers for the goal.
name: warehouse
duration: 180.0
seed: 12
formation:
  leader: {pose: [2.5, 8.9, 0.0]}
  followers:
    - {offset: [-1.0, 0.6]}
    - {offset: [-1.0, -0.6]}
world:
  map: ../maps/warehouse.yaml
operator: {type: goal, goal: [37.5, 12.8], speed: 0.5}
goal: {position: [37.5, 12.8], radius: 0.8}
controller: imavm
