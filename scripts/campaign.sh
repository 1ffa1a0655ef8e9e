#!/usr/bin/env bash
# The campaign figures of docs/results.md: installs what it needs, builds imavm_campaign, runs the
# standard campaign (config/campaigns/standard.yaml), the sites campaign (config/campaigns/
# sites.yaml, worlds on the shipped site maps), every registered controller, and the standard
# campaign's worlds with other sensors (standard_front270, standard_two270: every base and
# imavm-unseen_space) and the walkers campaign (config/campaigns/walkers.yaml: people crossing,
# meeting, overtaken, in a crowd; every base, imavm-moving_obstacles and cbf+moving_obstacles), all CPUs, on the held-out seeds (2 x 10^6 and up: no parameter was chosen on
# them and no failure was looked at on them to choose a change) and writes their sections of
# docs/results.md. About 90 minutes on 2 cores (20 without the sensor and walker campaigns: SENSORS=0
# WALKERS=0).
#
#   scripts/campaign.sh [OUT_DIR] [imavm_campaign options...]     (default: out/campaign_held_out;
#                                                                  the others: OUT_DIR_NAME)
set -euo pipefail
cd "$(dirname "$0")/.."
out="${1:-out/campaign_held_out}"
[ $# -gt 0 ] && shift
scripts/bootstrap.sh core sim apps plots
cmake --preset release >/dev/null
cmake --build --preset release --target imavm_campaign
worst=0
campaigns=(standard sites)
[ "${SENSORS:-1}" = 0 ] || campaigns+=(standard_front270 standard_two270)
[ "${WALKERS:-1}" = 0 ] || campaigns+=(walkers)
for c in "${campaigns[@]}"; do
  dir=$out
  [ "$c" = standard ] || dir=${out}_$c
  extra=()
  case "$c" in
    standard_*) extra=(--controllers imavm,paper,modulation,apf,cbf,imavm-unseen_space --worst 6) ;;
    walkers) extra=(--controllers imavm,paper,modulation,apf,cbf,orca,imavm-moving_obstacles,cbf+moving_obstacles --worst 6) ;;
  esac
  set +e
  build/release/apps/imavm_campaign "config/campaigns/$c.yaml" --seed 2000000 --out "$dir" "${extra[@]}" "$@"
  code=$?
  set -e
  # runs that did not complete are rows of the report too (exit 100 + n); anything else stops here
  if [ "$code" -ne 0 ] && [ "$code" -lt 100 ]; then exit "$code"; fi
  [ "$code" -gt "$worst" ] && worst=$code
  /usr/bin/python3 scripts/campaign_results.py "$dir" docs
  echo "campaign: $dir/report.md, $dir/results.csv, $dir/plots/; docs/results.md updated"
done
exit "$worst"
