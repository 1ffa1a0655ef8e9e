#!/usr/bin/env bash
# The README's main job: installs what it needs, builds, runs every experiment of the paper's
# Section 5 (config/scenarios/: mapping, u_trap, u_trap_escape, corridor, comprehensive, four_robots)
# the two site maps (office, warehouse: config/maps/), the course with two corner scanners
# (two_scanners) and a hall with people and a cart moving (walkers) with imavm, with the paper as printed (--controller paper) and with the APF baseline, plots every run, renders snapshots of the comprehensive
# and walkers runs (top-down and 3-D) and an MP4 of the comprehensive run, and writes docs/results.md: the
# paper's claims beside the measured figures, with the figures embedded.
#
#   scripts/run.sh [OUT_DIR]      (default: out)
set -euo pipefail
cd "$(dirname "$0")/.."
out="${1:-out}"
scripts/bootstrap.sh   # every component: the release preset configures tests, benchmarks and the DDS pair too
cmake --preset release >/dev/null
cmake --build --preset release --target imavm_sim_app imavm_render_app
sim=build/release/apps/imavm_sim
render=build/release/apps/imavm_render
experiments=(mapping u_trap u_trap_escape corridor comprehensive four_robots office warehouse two_scanners walkers)
files=()
for e in "${experiments[@]}"; do files+=("config/scenarios/$e.yaml"); done
"$sim" "${files[@]}" --out "$out/imavm" --controller imavm
"$sim" "${files[@]}" --out "$out/paper" --controller paper
"$sim" "${files[@]}" --out "$out/apf" --controller apf
/usr/bin/python3 scripts/plot_run.py "$out"/imavm/* "$out"/paper/* "$out"/apf/* >/dev/null
"$render" "$out/imavm/comprehensive" --t 12 --t 40 --t 70 >/dev/null
"$render" "$out/imavm/u_trap" --t 10 --t 20 >/dev/null
"$render" "$out/imavm/walkers" --t 8 --t 16 >/dev/null
"$render" "$out/imavm/comprehensive" --view perspective --every 2 --fps 25 \
  --mp4 "$out/imavm/comprehensive/comprehensive.mp4" >/dev/null 2>&1 &&
  echo "  video: $out/imavm/comprehensive/comprehensive.mp4"
/usr/bin/python3 scripts/write_results.py "$out" docs >/dev/null
echo
echo "results:"
echo "  docs/results.md (paper's claims beside the measured figures, plots embedded)"
for d in "$out"/imavm/* "$out"/paper/* "$out"/apf/*; do
  echo "  $d/summary.json, $d/signals.csv, $d/plots/*.png"
done
echo "  snapshots (top-down and 3-D): $out/imavm/comprehensive/snapshots/*.png"
