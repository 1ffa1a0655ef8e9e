#!/usr/bin/env bash
# Builds the libFuzzer harnesses (clang 14, ASan + UBSan: the fuzz preset) and runs each for
# SECONDS (default 60), the scenario loader from the shipped scenarios as its seed corpus. A crash,
# a sanitizer report, a timeout (5 s per input) or more than 2 GB of memory stops it with the input
# saved as build/fuzz/crash-*; exit 0 means none was found in that time.
#
#   scripts/fuzz.sh [SECONDS]
set -euo pipefail
cd "$(dirname "$0")/.."
secs="${1:-60}"
scripts/bootstrap.sh core sim apps fuzz
cmake --preset fuzz >/dev/null
cmake --build --preset fuzz --target imavm_fuzz_scenario imavm_fuzz_sample_check
corpus=build/fuzz/corpus
mkdir -p "$corpus/scenario" "$corpus/sample_check"
cp config/scenarios/*.yaml config/campaigns/*.yaml "$corpus/scenario/"
cd build/fuzz
for t in scenario sample_check; do
  echo "== imavm_fuzz_$t, $secs s"
  ./fuzz/imavm_fuzz_$t -max_total_time="$secs" -timeout=5 -rss_limit_mb=2048 -print_final_stats=1 \
    "corpus/$t" 2>&1 | grep -E "^(#[0-9]+ +DONE|stat::number_of_executed_units|stat::peak_rss_mb|==[0-9]+==ERROR|SUMMARY)" || true
  if ls crash-* leak-* timeout-* oom-* >/dev/null 2>&1; then echo "fuzz: found a failing input: $(ls crash-* leak-* timeout-* oom-* 2>/dev/null)"; exit 1; fi
done
