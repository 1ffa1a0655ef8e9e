#!/usr/bin/env bash
# The README's test command: install what the build needs, build the release preset, run ctest.
set -euo pipefail
cd "$(dirname "$0")/.."
start=$(date +%s)
scripts/bootstrap.sh
echo "test: dependencies in place at +$(( $(date +%s) - start )) s"
cmake --preset release
cmake --build --preset release
echo "test: built at +$(( $(date +%s) - start )) s"
ctest --preset release
echo "test: passed in $(( $(date +%s) - start )) s"
