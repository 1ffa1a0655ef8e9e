# The standard campaign's worlds (config/campaigns/standard.yaml, the same families and draws) with
# every robot's sensors as two 270 deg scanners at bumper height on opposite corners, facing out instead of one 360 deg LiDAR at the centre.
#
#   imavm_campaign config/campaigns/standard_two270.yaml --out out/held_out_two270 --seed 2000000
#
# Keys: docs/campaigns.md (extends, overrides, sensors); the layouts: docs/scenarios.md.
name: standard_two270
extends: standard.yaml
overrides:
  sensors: two270
