#!/usr/bin/env bash
# Runs the teleoperation pair on this machine: imavm_slave (the simulated formation, paced to the
# wall clock) and imavm_master (the operator's 1 kHz loop) over Cyclone DDS confined to loopback.
#
#   scripts/teleop.sh SCENARIO.yaml [--out DIR] [--domain N] [--device virtual|js|js:PATH]
#                     [--watchdog S] [--slave-spin US] [--master-spin US] [--pin]
#                     [--set KEY=VALUE]... [--build DIR] [--security DIR]
#
# --security DIR: DDS Security for both (authenticated, access-controlled, encrypted); DIR is made
# by scripts/make_security.sh DIR when it does not exist yet.
# --watchdog S goes to both: the slave brakes after S s without a command, the master fades the
# force feedback out after S s without feedback (default 0.2 s each).
# --pin (2+ CPUs): the master's loop on CPU 0 with its DDS threads on CPU 1, the slave the other
# way round, so every arrival is handled on the CPU that sent it (bench/dds_bench.sh's setting,
# with --slave-spin 700 --master-spin 700; docs/performance.md).
#
# Builds the two executables first (release preset) unless --build names an existing build dir.
# Output: DIR/NAME/{signals.csv, summary.json, scenario.yaml, slave_stats.json} from the slave and
# DIR/NAME/{master_stats.json, master_signals.csv} from the master.
# Exit code: the slave's (0 completed), or the master's if it failed.
set -euo pipefail
here="$(cd "$(dirname "$0")/.." && pwd)"
scenario="" out="out/teleop" domain=0 build="" common=() master_only=() slave_only=()
while [ $# -gt 0 ]; do
  case "$1" in
    -h|--help) sed -n '2,21p' "$0" | sed 's/^# \{0,1\}//'; exit 0 ;;
    --out) out="$2"; shift 2 ;;
    --domain) domain="$2"; shift 2 ;;
    --build) build="$2"; shift 2 ;;
    --device) master_only+=(--device "$2"); shift 2 ;;
    --watchdog) common+=(--watchdog "$2"); shift 2 ;;
    --slave-spin) slave_only+=(--spin "$2"); shift 2 ;;
    --master-spin) master_only+=(--spin "$2"); shift 2 ;;
    --pin)
      if [ "$(nproc)" -ge 2 ]; then
        master_only+=(--cpu 0 --dds-cpu 1) slave_only+=(--cpu 1 --dds-cpu 0)
      else
        echo "teleop: --pin needs 2 CPUs (this machine has $(nproc)); running unpinned" >&2
      fi
      shift ;;
    --set) common+=(--set "$2"); shift 2 ;;
    --security)
      [ -d "$2" ] || "$here/scripts/make_security.sh" "$2"
      common+=(--security "$2"); shift 2 ;;
    -*) echo "teleop: unknown option '$1'" >&2; exit 2 ;;
    *) scenario="$1"; shift ;;
  esac
done
[ -n "$scenario" ] || { echo "teleop: no scenario given (try --help)" >&2; exit 2; }
if [ -z "$build" ]; then
  bash "$here/scripts/bootstrap.sh" >/dev/null  # all: the release preset configures every part
  cmake --preset release -S "$here" >/dev/null
  cmake --build "$here/build/release" --target imavm_master imavm_slave
  build="$here/build/release"
fi
# loopback only, no multicast (unless the caller configured Cyclone DDS already)
export CYCLONEDDS_URI="${CYCLONEDDS_URI:-<General><Interfaces><NetworkInterface address=\"127.0.0.1\"/></Interfaces><AllowMulticast>false</AllowMulticast></General><Discovery><ParticipantIndex>auto</ParticipantIndex><MaxAutoParticipantIndex>32</MaxAutoParticipantIndex><Peers><Peer address=\"127.0.0.1\"/></Peers></Discovery>}"
name="$(basename "$scenario" .yaml)"
"$build/apps/imavm_slave" "$scenario" --out "$out" --domain "$domain" "${common[@]}" "${slave_only[@]}" &
slave=$!
trap 'kill $slave 2>/dev/null || true' INT TERM
master_rc=0
"$build/apps/imavm_master" "$scenario" --out "$out/$name.master" --domain "$domain" "${common[@]}" \
  "${master_only[@]}" || master_rc=$?
slave_rc=0
wait $slave || slave_rc=$?
if [ -f "$out/$name.master/master_stats.json" ] && [ -d "$out/$name" ]; then
  for f in master_stats.json master_signals.csv; do
    [ -f "$out/$name.master/$f" ] && mv "$out/$name.master/$f" "$out/$name/$f"
  done
  rmdir "$out/$name.master"
fi
[ $slave_rc -ne 0 ] && exit $slave_rc
exit $master_rc
