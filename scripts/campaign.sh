#!/usr/bin/env bash
# The campaign figures of docs/results.md: installs what it needs, builds imavm_campaign, runs the
# standard campaign (config/campaigns/standard.yaml) and the sites campaign (config/campaigns/
# sites.yaml, worlds on the shipped site maps), every registered controller, all CPUs, on the
# held-out seeds (2 x 10^6 and up: no parameter was chosen on them and no failure was looked at on
# them to choose a change) and writes their sections of docs/results.md. About 20 minutes on 2 cores.
#
#   scripts/campaign.sh [OUT_DIR] [imavm_campaign options...]     (default: out/campaign_held_out;
#                                                                  the sites campaign: OUT_DIR_sites)
set -euo pipefail
cd "$(dirname "$0")/.."
out="${1:-out/campaign_held_out}"
[ $# -gt 0 ] && shift
scripts/bootstrap.sh core sim apps plots
cmake --preset release >/dev/null
cmake --build --preset release --target imavm_campaign
worst=0
for c in standard sites; do
  dir=$out
  [ "$c" = standard ] || dir=${out}_$c
  set +e
  build/release/apps/imavm_campaign "config/campaigns/$c.yaml" --seed 2000000 --out "$dir" "$@"
  code=$?
  set -e
  # runs that did not complete are rows of the report too (exit 100 + n); anything else stops here
  if [ "$code" -ne 0 ] && [ "$code" -lt 100 ]; then exit "$code"; fi
  [ "$code" -gt "$worst" ] && worst=$code
  /usr/bin/python3 scripts/campaign_results.py "$dir" docs
  echo "campaign: $dir/report.md, $dir/results.csv, $dir/plots/; docs/results.md updated"
done
exit "$worst"
