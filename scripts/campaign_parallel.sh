#!/usr/bin/env bash
# Runs a campaign as N shards with GNU parallel (on this host, or on several over ssh), then merges
# them: OUT/shard_K/ per shard, OUT/merged/ with results.csv, report.md and plots/.
#
#   scripts/campaign_parallel.sh CAMPAIGN.yaml OUT N [imavm_campaign options...]
#
# Environment:
#   IMAVM_CAMPAIGN   the imavm_campaign executable (default: build/release/apps/imavm_campaign, else PATH)
#   HOSTS            GNU parallel --sshlogin list, e.g. "8/node1,8/node2" (default: this host only).
#                    Each entry may be a whole ssh command, e.g. "2/ssh -p 2222 -i KEY user@node1".
#                    Every host needs imavm installed at the same path and OUT on a shared file system.
#   JOBS             shards run at once per host (default: one per CPU); each shard runs one process.
# Exit code: that of the merge (0, or 100 + n when n runs failed to complete; 2 bad input).
set -euo pipefail
if [ $# -lt 3 ] || [ "$1" = "-h" ] || [ "$1" = "--help" ]; then
  sed -n '2,13p' "$0" | sed 's/^# \{0,1\}//'
  [ $# -ge 1 ] && { [ "$1" = "-h" ] || [ "$1" = "--help" ]; } && exit 0
  exit 2
fi
# absolute paths: a remote host runs each shard in its login directory
campaign=$(realpath -m "$1") out=$(realpath -m "$2") n=$3
shift 3
here=$(cd "$(dirname "$0")/.." && pwd)
bin=${IMAVM_CAMPAIGN:-}
if [ -z "$bin" ]; then
  if [ -x "$here/build/release/apps/imavm_campaign" ]; then bin=$here/build/release/apps/imavm_campaign
  else bin=$(command -v imavm_campaign || true); fi
fi
[ -n "$bin" ] || { echo "campaign_parallel: imavm_campaign not found (set IMAVM_CAMPAIGN)" >&2; exit 2; }
command -v parallel >/dev/null || { echo "campaign_parallel: GNU parallel is missing (apt-get install parallel)" >&2; exit 2; }
[[ "$n" =~ ^[1-9][0-9]*$ ]] || { echo "campaign_parallel: N must be a positive integer, got '$n'" >&2; exit 2; }
mkdir -p "$out"
login=()
[ -n "${HOSTS:-}" ] && login=(--sshlogin "$HOSTS")
# every shard runs even when another fails; the merge then reports what is missing
seq 1 "$n" | parallel --will-cite --halt never --jobs "${JOBS:-100%}" "${login[@]}" \
  "$bin" "$campaign" --shard "{}/$n" --out "$out/shard_{}" -j 1 -q --worst 0 "$@" || true
shards=()
for k in $(seq 1 "$n"); do shards+=("$out/shard_$k"); done
# the merge reruns the worst worlds for the report (the shards' --set come from their campaign.json)
merge_opts=()
while [ $# -gt 0 ]; do
  case "$1" in
    --params|--worst) merge_opts+=("$1" "${2:-}"); shift; [ $# -gt 0 ] && shift ;;
    *) shift ;;
  esac
done
"$bin" merge "${shards[@]}" --out "$out/merged" -q "${merge_opts[@]}"
