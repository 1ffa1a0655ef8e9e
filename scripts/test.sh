#!/usr/bin/env bash
# The README's test command: install what the build needs, build the release preset, run ctest.
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/bootstrap.sh
cmake --preset release
cmake --build --preset release
ctest --preset release
