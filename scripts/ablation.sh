#!/usr/bin/env bash
# The ablation of docs/stages.md: installs what it needs, builds imavm_campaign, runs the standard
# and the large-formation campaigns with `paper`, `imavm`, `imavm` with each stage left out and the
# baselines, side by side on the same worlds, and writes the table of docs/stages.md (figures per
# controller, and each left-out stage paired against `imavm`: worlds lost and won).
#
#   scripts/ablation.sh [OUT_DIR] [--seed S] [--shard K/N] [--large-shard K/N] [--no-docs]
#
# Defaults: out/ablation, the held-out seed 2000000 (no parameter and no stage was chosen on it),
# a third of each campaign (--shard 1/3: 340 standard worlds, 67 of sixteen followers); --shard
# 1/1 runs them whole. About an hour on 2 cores with the defaults. --seed 0 runs the tuning
# seeds instead (and, like --no-docs, leaves docs/stages.md alone).
set -euo pipefail
cd "$(dirname "$0")/.."
out=out/ablation; seed=2000000; shard=1/3; large_shard=1/3; docs=1
if [ $# -gt 0 ] && [ "${1#-}" = "$1" ]; then out="$1"; shift; fi
while [ $# -gt 0 ]; do
  case "$1" in
    --seed) seed="$2"; shift 2 ;;
    --shard) shard="$2"; shift 2 ;;
    --large-shard) large_shard="$2"; shift 2 ;;
    --no-docs) docs=0; shift ;;
    -h|--help) sed -n '2,12p' "$0" | sed 's/^# \{0,1\}//'; exit 0 ;;
    *) echo "ablation: unknown option '$1' (try --help)" >&2; exit 2 ;;
  esac
done
[ "$seed" = 2000000 ] || docs=0
scripts/bootstrap.sh core sim apps plots
cmake --preset release >/dev/null
cmake --build --preset release --target imavm_campaign imavm_sim imavm_bench_haptic
bin=build/release/apps
stages=$("$bin/imavm_sim" --stages | awk -F'\t' '$1 == "stage" {print $2}')
# the large campaign leaves out the stages of the followers and their torque loops; not the trail,
# which acts only in formations of at most formation.trail_max_followers (its 16 keep Eq. (16))
follower_stages=$("$bin/imavm_sim" --stages |
  awk -F'\t' '$1 == "stage" && $3 ~ /followers|every robot|torque loops/ && $2 != "trail" {print $2}')
list="paper,imavm"
for s in $stages; do list="$list,imavm-$s"; done
list="$list,modulation,apf,cbf"
large="paper,imavm"
for s in $follower_stages; do large="$large,imavm-$s"; done
mkdir -p "$out"
run() {  # a campaign's non-zero exit for failed runs (100 + n) is a row of the table, not an error
  set +e
  "$bin/imavm_campaign" "$@"
  local code=$?
  set -e
  if [ "$code" -ne 0 ] && [ "$code" -lt 100 ]; then exit "$code"; fi
}
run config/campaigns/standard.yaml --seed "$seed" --shard "$shard" --controllers "$list" --worst 0 \
  --out "$out/standard"
run config/campaigns/large_formations.yaml --seed "$seed" --shard "$large_shard" --controllers "$large" \
  --worst 0 --out "$out/large"
# the master's chain of paper and of imavm with each master stage left out, on the held-out grid
layers="default;controller paper"
for s in $("$bin/imavm_sim" --stages | awk -F'\t' '$1 == "stage" && $3 == "master" {print $2}'); do
  layers="$layers;controller imavm-$s"
done
build/release/bench/imavm_bench_haptic --grid held_out --layers "$layers" --out "$out/haptic" >"$out/haptic.txt"
if [ "$docs" = 1 ]; then
  /usr/bin/python3 scripts/ablation_report.py "$out" docs/stages.md
else
  /usr/bin/python3 scripts/ablation_report.py "$out"
fi
