# Shared by the cluster tests: a scratch directory, free ports, the one-process reference run and
# the comparison. Sourced, not run. Exit 77 is ctest's SKIP_RETURN_CODE for these tests.
set -euo pipefail

: "${IMAVM_CAMPAIGN:?the test sets IMAVM_CAMPAIGN to the imavm_campaign under test}"
: "${IMAVM_SOURCE:?the test sets IMAVM_SOURCE to the source tree}"
export IMAVM_CAMPAIGN

skip() { echo "SKIPPED: $*"; exit 77; }
fail() { echo "FAILED: $*" >&2; exit 1; }

work=$(mktemp -d "${TMPDIR:-/tmp}/imavm_cluster.XXXXXX")
chmod 700 "$work"

# A TCP port nothing listens on (the kernel's pick, released again: a small race, retried by the caller)
free_port() {
  python3 -c 'import socket; s = socket.socket(); s.bind(("127.0.0.1", 0)); print(s.getsockname()[1])'
}

# The campaign both ways are compared on: the smoke campaign, one controller, no report
campaign=$IMAVM_SOURCE/config/campaigns/smoke.yaml
campaign_opts=(--controllers imavm --worst 0)

# The reference: one process, the whole campaign
reference() {
  "$IMAVM_CAMPAIGN" "$campaign" -q -j 2 "${campaign_opts[@]}" --out "$work/one" ||
    fail "the one-process reference run exited $?"
}

# The merged results of the distributed run must be the reference's, byte for byte
compare() {
  local merged=$1
  [ -f "$merged/results.csv" ] || fail "no merged results.csv at $merged"
  local rows
  rows=$(($(wc -l <"$work/one/results.csv") - 1))
  cmp "$work/one/results.csv" "$merged/results.csv" ||
    fail "the merged results.csv differs from the one-process run's"
  echo "PASSED: $rows runs, merged results.csv byte-identical to the one-process run"
}
