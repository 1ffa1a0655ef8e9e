#!/usr/bin/env bash
# The browser console's latency: the 51-robot scenario live in Debian's chromium (headless,
# playwright-core) for 20 s; prints the rate of rows received and frames drawn, and the latency from
# a row's arrival in the page to the end of the frame that drew it (target: one control period,
# 50 ms). Needs the release build (scripts/test.sh or cmake --build --preset release).
#
#   bench/console_bench.sh
set -euo pipefail
cd "$(dirname "$0")/.."
exec node tests/web/console_test.mjs bench --bin build/release --src . --tmp "${TMPDIR:-/tmp}"
