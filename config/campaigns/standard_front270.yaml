# The standard campaign's worlds (config/campaigns/standard.yaml, the same families and draws) with
# every robot's sensors as one 270 deg scanner on the top plate at the front edge (its blind sector the rear quarter) instead of one 360 deg LiDAR at the centre.
#
#   imavm_campaign config/campaigns/standard_front270.yaml --out out/held_out_front270 --seed 2000000
#
# Keys: docs/campaigns.md (extends, overrides, sensors); the layouts: docs/scenarios.md.
name: standard_front270
extends: standard.yaml
overrides:
  sensors: front270
