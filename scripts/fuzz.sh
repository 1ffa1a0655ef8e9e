#!/usr/bin/env bash
# Builds the libFuzzer harnesses of tests/fuzz/ (clang 14, ASan + UBSan: the fuzz preset) and runs
# both side by side for SECONDS each (default 60): the scenario loader from its seed corpus
# (tests/fuzz/corpus/scenario/ and the shipped scenarios and campaigns), the link's sample checks
# from scratch. An input that crashes, trips a sanitizer, takes over 10 s or over 2 GB stops the
# run with the input saved as build/fuzz/{crash,timeout,oom}-*; exit 0: none found in that time.
#
#   scripts/fuzz.sh [SECONDS]
set -euo pipefail
cd "$(dirname "$0")/.."
secs="${1:-60}"
scripts/bootstrap.sh core sim apps fuzz >/dev/null
cmake --preset fuzz >/dev/null
cmake --build --preset fuzz --target imavm_fuzz_scenario imavm_fuzz_sample_check
root=$PWD
cd build/fuzz
rm -f crash-* timeout-* oom-* leak-*
mkdir -p corpus/scenario corpus/sample_check
cp "$root"/tests/fuzz/corpus/scenario/* "$root"/config/scenarios/*.yaml corpus/scenario/
# the campaigns under a prefix of their own: a campaign may share a scenario's name (walkers.yaml)
for f in "$root"/config/campaigns/*.yaml; do cp "$f" "corpus/scenario/campaign_$(basename "$f")"; done
pids=()
for t in scenario sample_check; do
  ./tests/fuzz/imavm_fuzz_$t -max_total_time="$secs" -timeout=10 -rss_limit_mb=2048 -print_final_stats=1 \
    "corpus/$t" > "fuzz_$t.log" 2>&1 &
  pids+=($!)
done
status=0
for p in "${pids[@]}"; do wait "$p" || status=1; done
for t in scenario sample_check; do
  runs=$(sed -n 's/^stat::number_of_executed_units: *//p' "fuzz_$t.log")
  rss=$(sed -n 's/^stat::peak_rss_mb: *//p' "fuzz_$t.log")
  echo "fuzz: imavm_fuzz_$t: ${runs:-?} inputs in $secs s, peak RSS ${rss:-?} MB"
done
if [ $status -ne 0 ] || ls crash-* timeout-* oom-* leak-* >/dev/null 2>&1; then
  echo "fuzz: failing input(s): $(ls crash-* timeout-* oom-* leak-* 2>/dev/null | tr '\n' ' ')" >&2
  grep -h -A12 "ERROR\|runtime error" fuzz_*.log | head -40 >&2 || true
  exit 1
fi
