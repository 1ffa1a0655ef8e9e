#!/usr/bin/env bash
# The campaign figures of docs/results.md: installs what it needs, builds imavm_campaign, runs the
# standard campaign (config/campaigns/standard.yaml, every registered controller, all CPUs) on the
# held-out seeds (2 x 10^6 and up: no parameter was chosen on them, and unlike 10^6, no failure was
# looked at on them to choose the next change) and writes the campaign section of docs/results.md.
# About 35 minutes on 2 cores.
#
#   scripts/campaign.sh [OUT_DIR] [imavm_campaign options...]     (default: out/campaign_held_out)
set -euo pipefail
cd "$(dirname "$0")/.."
out="${1:-out/campaign_held_out}"
[ $# -gt 0 ] && shift
scripts/bootstrap.sh core sim apps plots
cmake --preset release >/dev/null
cmake --build --preset release --target imavm_campaign
set +e
build/release/apps/imavm_campaign config/campaigns/standard.yaml --seed 2000000 --out "$out" "$@"
code=$?
set -e
# runs that did not complete are rows of the report too (exit 100 + n); anything else stops here
if [ "$code" -ne 0 ] && [ "$code" -lt 100 ]; then exit "$code"; fi
/usr/bin/python3 scripts/campaign_results.py "$out" docs
echo "campaign: $out/report.md, $out/results.csv, $out/plots/; docs/results.md updated"
exit "$code"
