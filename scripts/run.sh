#!/usr/bin/env bash
# The README's main job: install what is needed, build, run the demo scenarios (a three-robot
# formation meeting a U-shaped trap, and a narrow corridor) with IM-AVM and with the APF baseline,
# plot the runs and render top-down and 3-D snapshots of the U-trap run.
#   scripts/run.sh [OUT_DIR]          (default: out/)
set -euo pipefail
cd "$(dirname "$0")/.."
out="${1:-out}"
scripts/bootstrap.sh
cmake --preset release >/dev/null
cmake --build --preset release --target imavm_sim_app imavm_render_app
sim=build/release/apps/imavm_sim
"$sim" config/scenarios/u_trap.yaml config/scenarios/corridor.yaml --out "$out/imavm"
"$sim" config/scenarios/u_trap.yaml config/scenarios/corridor.yaml --out "$out/apf" --controller apf
/usr/bin/python3 scripts/plot_run.py "$out"/imavm/* "$out"/apf/* >/dev/null
build/release/apps/imavm_render "$out/imavm/u_trap" --t 10 --t 20 >/dev/null
echo
echo "results:"
for d in "$out"/imavm/* "$out"/apf/*; do
  echo "  $d/summary.json, $d/signals.csv, $d/plots/*.png"
done
echo "  snapshots (top-down and 3-D): $out/imavm/u_trap/snapshots/*.png"
