#!/usr/bin/env bash
# Real-time figures of the DDS pair on this machine (docs/performance.md), with Cyclone's own
# ddsperf ping/pong measured in the same run as the floor of any round trip:
#   - haptic loop (imavm_master, 1 kHz): period jitter median/p99/max, missed deadlines
#   - formation loop (imavm_slave, 20 Hz): period jitter
#   - command -> feedback RTT: as the Smith predictor sees it (control RTT, includes waiting for
#     the 20 Hz control step), and the link part alone (the slave's hold time removed)
#   - ddsperf ping/pong round trip at 1 kHz (the command stream's rate) and at 20 Hz (the feedback's)
#
# The slave busy-waits the last --slave-spin microseconds of each 1 ms physics period (default 900;
# 0 = sleep, imavm_slave's own default): an idle vCPU takes tens of microseconds to wake for a
# command arrival, which is most of the forward leg otherwise.
#
# --master-spin US sets the master's (default 300, imavm_master's own default).
#
#   bench/dds_bench.sh [--duration S] [--slave-spin US] [--master-spin US] [--build DIR]
#                      (defaults: 60 s, 900, 300, build/release)
set -euo pipefail
here="$(cd "$(dirname "$0")/.." && pwd)"
duration=60 build="$here/build/release" slave_spin=900 master_spin=300
while [ $# -gt 0 ]; do
  case "$1" in
    --duration) duration="$2"; shift 2 ;;
    --build) build="$2"; shift 2 ;;
    --slave-spin) slave_spin="$2"; shift 2 ;;
    --master-spin) master_spin="$2"; shift 2 ;;
    -h|--help) sed -n '2,17p' "$0" | sed 's/^# \{0,1\}//'; exit 0 ;;
    *) echo "dds_bench: unknown option '$1'" >&2; exit 2 ;;
  esac
done
export CYCLONEDDS_URI='<General><Interfaces><NetworkInterface address="127.0.0.1"/></Interfaces><AllowMulticast>false</AllowMulticast></General><Discovery><ParticipantIndex>auto</ParticipantIndex><MaxAutoParticipantIndex>32</MaxAutoParticipantIndex><Peers><Peer address="127.0.0.1"/></Peers></Discovery>'
out="$(mktemp -d)"
trap 'rm -rf "$out"' EXIT

ddsperf_median() {  # rate seconds domain -> median of the per-second round-trip medians [us]
  local rate=$1 secs=$2 dom=$3
  timeout $((secs + 4)) ddsperf -i "$dom" -D $((secs + 2)) pong listener >/dev/null 2>&1 &
  local pong=$!
  sleep 0.5
  timeout $((secs + 2)) ddsperf -i "$dom" -D "$secs" ping "$rate" listener 2>/dev/null | grep -o ' 50% [0-9.]*us' \
    | sed 's/ 50% //; s/us//' | sort -n | awk '{v[NR]=$1} END {if (NR) print v[int((NR+1)/2)]; else print "nan"}'
  wait $pong 2>/dev/null || true
}
echo "dds_bench: ddsperf ping/pong at 1000 Hz and 20 Hz (10 s each)..." >&2
perf_1k=$(ddsperf_median 1000Hz 10 41)
perf_20=$(ddsperf_median 20Hz 10 41)

echo "dds_bench: imavm_slave (--spin $slave_spin) + imavm_master (--spin $master_spin), mapping scenario, ${duration} s, no emulated delay..." >&2
sets=(--set "duration=$duration" --set channel.forward_delay=0 --set channel.backward_delay=0)
"$build/apps/imavm_slave" "$here/config/scenarios/mapping.yaml" --out "$out" --domain 42 --quiet --spin "$slave_spin" "${sets[@]}" &
slave=$!
# ddsperf at the feedback's rate once more, while the pair runs (the same load on the machine)
ddsperf_median 20Hz "$((duration > 14 ? duration - 4 : 10))" 43 >"$out/perf_during" &
perf=$!
"$build/apps/imavm_master" "$here/config/scenarios/mapping.yaml" --out "$out/m" --domain 42 --quiet --spin "$master_spin" "${sets[@]}"
wait $slave
wait $perf || true
perf_during=$(cat "$out/perf_during")

/usr/bin/python3 - "$out/m/master_stats.json" "$out/mapping/slave_stats.json" "$perf_1k" "$perf_20" "$perf_during" <<'PY'
import json, sys
m = json.load(open(sys.argv[1])); s = json.load(open(sys.argv[2]))
p1k, p20, pdur = float(sys.argv[3]), float(sys.argv[4]), float(sys.argv[5])
h, c = m["haptic_loop"], s["control_loop"]
floor = 0.5 * (p1k + p20)  # one leg at the command's rate, one at the feedback's
link = m["rtt_link_us"]["median"]
rows = [
    ("haptic loop period mean [us]", "%.1f" % h["period_mean_us"], "1000"),
    ("haptic loop jitter median / p99 / max [us]", "%.1f / %.1f / %.0f" % (h["jitter_median_us"], h["jitter_p99_us"], h["jitter_max_us"]), "p99 <= 100"),
    ("haptic loop missed deadlines", "%d of %d (%.3f %%)" % (h["missed_deadlines"], h["iterations"], 100 * h["missed_fraction"]), "<= 0.1 %"),
    ("formation loop period mean [us]", "%.1f" % c["period_mean_us"], "50000"),
    ("formation loop jitter median / p99 / max [us]", "%.1f / %.1f / %.0f" % (c["jitter_median_us"], c["jitter_p99_us"], c["jitter_max_us"]), ""),
    ("slave control step median / p99 [us]", "%.0f / %.0f" % (s["control_step_us"]["median"], s["control_step_us"]["p99"]), ""),
    ("RTT as the Smith predictor sees it, median / p99 [ms]", "%.3f / %.3f" % (m["rtt_control_ms"]["median"], m["rtt_control_ms"]["p99"]), ""),
    ("RTT of the link (slave hold removed), median / p99 [us]", "%.1f / %.1f" % (link, m["rtt_link_us"]["p99"]), ""),
    ("ddsperf ping/pong RTT median at 1 kHz / 20 Hz [us]", "%.1f / %.1f" % (p1k, p20), ""),
    ("ddsperf at 20 Hz while the pair runs [us]", "%.1f" % pdur, ""),
    ("link RTT / ddsperf floor (mean of the two rates)", "%.2fx" % (link / floor if floor > 0 else float("nan")), "<= 1.5x"),
]
w = max(len(r[0]) for r in rows)
print("%-*s  %-28s %s" % (w, "figure", "measured", "target"))
for r in rows:
    print("%-*s  %-28s %s" % (w, r[0], r[1], r[2]))
PY
