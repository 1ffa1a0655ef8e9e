#!/usr/bin/env bash
# Real-time figures of the DDS pair on this machine (docs/performance.md), with Cyclone's own
# ddsperf ping/pong measured in the same invocation as the floor of any round trip:
#   - haptic loop (imavm_master, 1 kHz): period jitter median/p99/max, missed deadlines
#   - formation loop (imavm_slave, 20 Hz): period jitter
#   - command -> feedback RTT: as the Smith predictor sees it (control RTT, includes waiting for
#     the 20 Hz control step), and the link part alone (the slave's hold time removed), with its
#     two one-way legs (valid here: both processes share CLOCK_MONOTONIC)
#   - ddsperf ping/pong round trip at 1 kHz just before and just after the pair (under the same DDS
#     Security when --security is given: an identity for ddsperf from DIR's CA; the command and
#     the feedback both stream at 1 kHz), and at 20 Hz (what a control-rate stream would pay)
#   - the RTT ratio from one machine state: a second, 30 s run of the pair with ddsperf at 1 kHz
#     beside it (SCHED_FIFO 90, as the pair's DDS threads): link RTT / ddsperf's, target <= 1.5x
#
# The measured configuration (each part an option of the executables, see docs/performance.md):
# both loops busy-wait the last 700 us of each 1 ms period (--spin: an idle vCPU wakes late; 900 us
# crossed Linux's 95 % real-time budget per CPU with DDS Security, docs/performance.md);
# on a machine with 2+ CPUs, the master's loop on CPU 0 with its DDS threads on CPU 1 and the
# slave the other way round (--cpu, --dds-cpu: every arrival is handled on the CPU that sent it);
# the slave sends the feedback every physics tick (--feedback-every 1, its default).
#
#   bench/dds_bench.sh [--duration S] [--slave-spin US] [--master-spin US] [--no-pin]
#                      [--feedback-every N] [--build DIR] [--security DIR]
#                      (defaults: 60 s, 700, 700, pinned, 1, build/release, no DDS Security;
#                      --security makes DIR with scripts/make_security.sh when it does not exist)
set -euo pipefail
here="$(cd "$(dirname "$0")/.." && pwd)"
duration=60 build="$here/build/release" slave_spin=700 master_spin=700 pin=1 fb_every=1 security=""
while [ $# -gt 0 ]; do
  case "$1" in
    --duration) duration="$2"; shift 2 ;;
    --build) build="$2"; shift 2 ;;
    --slave-spin) slave_spin="$2"; shift 2 ;;
    --master-spin) master_spin="$2"; shift 2 ;;
    --no-pin) pin=0; shift ;;
    --feedback-every) fb_every="$2"; shift 2 ;;
    --security) security="$2"; shift 2 ;;
    -h|--help) sed -n '2,23p' "$0" | sed 's/^# \{0,1\}//'; exit 0 ;;
    *) echo "dds_bench: unknown option '$1'" >&2; exit 2 ;;
  esac
done
export CYCLONEDDS_URI='<General><Interfaces><NetworkInterface address="127.0.0.1"/></Interfaces><AllowMulticast>false</AllowMulticast></General><Discovery><ParticipantIndex>auto</ParticipantIndex><MaxAutoParticipantIndex>32</MaxAutoParticipantIndex><Peers><Peer address="127.0.0.1"/></Peers></Discovery>'
out="$(mktemp -d)"
trap 'rm -rf "$out"' EXIT

ddsperf_median() {  # rate seconds domain [prefix...] -> median of the per-second round-trip medians [us]
  local rate=$1 secs=$2 dom=$3
  shift 3
  timeout $((secs + 4)) "$@" ddsperf -i "$dom" -D $((secs + 2)) pong listener >/dev/null 2>&1 &
  local pong=$!
  sleep 0.5
  timeout $((secs + 2)) "$@" ddsperf -i "$dom" -D "$secs" ping "$rate" listener 2>/dev/null | grep -o ' 50% [0-9.]*us' \
    | sed 's/ 50% //; s/us//' | sort -n | awk '{v[NR]=$1} END {if (NR) print v[int((NR+1)/2)]; else print "nan"}'
  wait $pong 2>/dev/null || true
}
# With --security the floor is ddsperf under the same security (authenticated, every topic
# encrypted): an identity for it from DIR's CA, allowed every topic, made in the scratch directory.
perf_env=()
secure_perf_env() {  # DIR -> the CYCLONEDDS_URI assignment for a secure ddsperf
  local dir="$1" d="$out/perf_sec" lib
  mkdir -p "$d"
  openssl ecparam -name prime256v1 -genkey -noout -out "$d/key.pem" 2>/dev/null
  openssl req -new -key "$d/key.pem" -subj "/CN=imavm_perf" -out "$d/req.csr" 2>/dev/null
  openssl x509 -req -in "$d/req.csr" -CA "$dir/ca_cert.pem" -CAkey "$dir/ca_key.pem" -CAcreateserial \
    -CAserial "$d/ca.srl" -days 1 -out "$d/cert.pem" 2>/dev/null
  local any='<topics><topic>*</topic></topics><partitions><partition>*</partition></partitions>'
  cat > "$d/permissions.xml" <<XML
<?xml version="1.0" encoding="UTF-8"?>
<dds><permissions><grant name="imavm_perf"><subject_name>CN=imavm_perf</subject_name>
<validity><not_before>$(date -u +%Y-%m-%dT%H:%M:%S)</not_before><not_after>$(date -u -d "+1 day" +%Y-%m-%dT%H:%M:%S)</not_after></validity>
<allow_rule><domains><id_range><min>0</min><max>230</max></id_range></domains><publish>${any}</publish><subscribe>${any}</subscribe></allow_rule>
<default>DENY</default></grant></permissions></dds>
XML
  openssl smime -sign -in "$d/permissions.xml" -text -out "$d/permissions.p7s" -signer "$dir/ca_cert.pem" \
    -inkey "$dir/ca_key.pem" 2>/dev/null
  lib=$(dirname "$(find /usr/lib -name libdds_security_auth.so 2>/dev/null | head -1)")
  plug() { echo "<Library path=\"$lib/libdds_security_$1.so\" initFunction=\"init_$2\" finalizeFunction=\"finalize_$2\"/>"; }
  echo "CYCLONEDDS_URI=$CYCLONEDDS_URI<Security><Authentication>$(plug auth authentication)<IdentityCA>file:$dir/ca_cert.pem</IdentityCA><IdentityCertificate>file:$d/cert.pem</IdentityCertificate><PrivateKey>file:$d/key.pem</PrivateKey></Authentication><Cryptographic>$(plug crypto crypto)</Cryptographic><AccessControl>$(plug ac access_control)<Governance>file:$dir/governance.p7s</Governance><PermissionsCA>file:$dir/ca_cert.pem</PermissionsCA><Permissions>file:$d/permissions.p7s</Permissions></AccessControl></Security>"
}
if [ -n "$security" ]; then
  [ -d "$security" ] || "$here/scripts/make_security.sh" "$security" >&2
  perf_env=(env "$(secure_perf_env "$security")")
fi
echo "dds_bench: ddsperf ping/pong at 1000 Hz and 20 Hz (10 s each)${security:+, under the same DDS Security}..." >&2
perf_1k=$(ddsperf_median 1000Hz 10 41 "${perf_env[@]}")
perf_20=$(ddsperf_median 20Hz 10 41 "${perf_env[@]}")

slave_opts=(--spin "$slave_spin" --feedback-every "$fb_every") master_opts=(--spin "$master_spin")
if [ -n "$security" ]; then
  slave_opts+=(--security "$security") master_opts+=(--security "$security")
fi
if [ "$pin" = 1 ] && [ "$(nproc)" -ge 2 ]; then
  slave_opts+=(--cpu 1 --dds-cpu 0) master_opts+=(--cpu 0 --dds-cpu 1)
fi
run_pair() {  # seconds outdir
  local sets=(--set "duration=$1" --set channel.forward_delay=0 --set channel.backward_delay=0)
  "$build/apps/imavm_slave" "$here/config/scenarios/mapping.yaml" --out "$2" --domain 42 --quiet "${slave_opts[@]}" "${sets[@]}" &
  local slave=$!
  "$build/apps/imavm_master" "$here/config/scenarios/mapping.yaml" --out "$2/m" --domain 42 --quiet "${master_opts[@]}" "${sets[@]}"
  wait $slave
}
echo "dds_bench: imavm_slave ${slave_opts[*]} + imavm_master ${master_opts[*]}, mapping scenario, ${duration} s, no emulated delay..." >&2
run_pair "$duration" "$out/a"
echo "dds_bench: ddsperf ping/pong at 1000 Hz once more (10 s)..." >&2
perf_1k_after=$(ddsperf_median 1000Hz 10 41 "${perf_env[@]}")

# The ratio from one machine state: this VM's round trips drift by 2x between minutes, so the pair
# runs again for 30 s with ddsperf at 1 kHz beside it, at the SCHED_FIFO priority of the pair's DDS
# threads (90) when permitted, i.e. competing for the CPUs on the same terms. A separate run, so
# that ddsperf's wake-ups do not enter the loop figures above.
during=(); chrt -f 90 true 2>/dev/null && during=(chrt -f 90)
echo "dds_bench: the pair again for 30 s, ddsperf ping/pong at 1000 Hz beside it..." >&2
(sleep 4; ddsperf_median 1000Hz 22 43 "${during[@]}" "${perf_env[@]}" >"$out/perf_beside") &
perf=$!
run_pair 30 "$out/b"
wait $perf || true
perf_beside=$(cat "$out/perf_beside")

/usr/bin/python3 - "$out/a/m/master_stats.json" "$out/a/mapping/slave_stats.json" "$perf_1k" "$perf_20" "$perf_1k_after" "$fb_every" "$perf_beside" "$out/b/m/master_stats.json" <<'PY'
import json, sys
m = json.load(open(sys.argv[1])); s = json.load(open(sys.argv[2])); mb = json.load(open(sys.argv[8]))
p1k, p20, p1k_after, fb_every, p1k_beside = float(sys.argv[3]), float(sys.argv[4]), float(sys.argv[5]), int(sys.argv[6]), float(sys.argv[7])
link_beside = mb["rtt_link_us"]["median"]
h, c = m["haptic_loop"], s["control_loop"]
# the floor is ddsperf's round trip at the rates of the two legs: the command's (1 kHz) and the
# feedback's (1 kHz when it is sent every tick, else 20 Hz)
p1k_mean = 0.5 * (p1k + p1k_after)
floor = p1k_mean if fb_every == 1 else 0.5 * (p1k_mean + p20)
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
    ("  one way: command (1 kHz) / feedback median [us]", "%.1f / %.1f" % (m["one_way_us"]["forward_median"], m["one_way_us"]["backward_median"]), ""),
    ("feedback samples received (every %d physics tick%s)" % (fb_every, "" if fb_every == 1 else "s"), "%d arrived, %d taken by the loop" % (m["feedback_samples"]["arrived"], m["feedback_samples"]["taken"]), ""),
    ("ddsperf ping/pong RTT median at 1 kHz before / after [us]", "%.1f / %.1f" % (p1k, p1k_after), ""),
    ("ddsperf ping/pong RTT median at 20 Hz [us]", "%.1f" % p20, ""),
    ("link RTT / ddsperf floor before and after", "%.2fx" % (link / floor if floor > 0 else float("nan")), ""),
    ("second run (30 s): link RTT median [us]", "%.1f" % link_beside, ""),
    ("  ddsperf at 1 kHz beside it [us]", "%.1f" % p1k_beside, ""),
    ("  link RTT / ddsperf beside it" + ("" if fb_every == 1 else " (feedback not at 1 kHz: see above)"),
     "%.2fx" % (link_beside / p1k_beside if p1k_beside > 0 else float("nan")), "<= 1.5x" if fb_every == 1 else ""),
]
w = max(len(r[0]) for r in rows)
print("%-*s  %-28s %s" % (w, "figure", "measured", "target"))
for r in rows:
    print("%-*s  %-28s %s" % (w, r[0], r[1], r[2]))
PY
