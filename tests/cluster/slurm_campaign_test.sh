#!/usr/bin/env bash
# A single-node Slurm cluster (munged, slurmctld and slurmd, all private to a scratch directory and
# to ports of their own) runs the smoke campaign through scripts/campaign_slurm.sh as a 3-task array
# job, merged by a dependent job; the merged results.csv must equal the one-process run's byte for
# byte. Needs root (slurmd starts jobs as their user) and the Debian packages slurmctld, slurmd,
# slurm-client and munge (scripts/bootstrap.sh tests). Exits 77 (skipped) only when a service
# cannot start here, and says why.
#
#   IMAVM_CAMPAIGN=build/release/apps/imavm_campaign IMAVM_SOURCE=. tests/cluster/slurm_campaign_test.sh
source "$(dirname "$0")/common.sh"

for tool in munged slurmctld slurmd sbatch scontrol sinfo; do
  command -v "$tool" >/dev/null || PATH=$PATH:/usr/sbin
  command -v "$tool" >/dev/null || skip "$tool is not installed (scripts/bootstrap.sh tests installs it)"
done
[ "$(id -u)" -eq 0 ] || skip "slurmd must run as root to start jobs; run this test as root"

node=$(hostname -s)
export SLURM_CONF=$work/slurm.conf
stop() {
  scontrol shutdown >/dev/null 2>&1 || true
  sleep 1
  for p in slurmd slurmctld; do [ -f "$work/$p.pid" ] && kill "$(cat "$work/$p.pid")" 2>/dev/null || true; done
  munged -s --socket="$work/munge.sock" >/dev/null 2>&1 || true
  rm -rf "$work"
}
trap stop EXIT

# munge with a throwaway key, on a socket of its own
head -c 1024 /dev/urandom >"$work/munge.key"
chmod 600 "$work/munge.key"
munged -f --socket="$work/munge.sock" --key-file="$work/munge.key" --log-file="$work/munged.log" \
  --pid-file="$work/munged.pid" --seed-file="$work/munged.seed" ||
  skip "munged cannot start here: $(tail -n 3 "$work/munged.log" 2>/dev/null)"

mkdir -p "$work/state" "$work/spool"
cat >"$SLURM_CONF" <<CONF
ClusterName=imavmtest
SlurmctldHost=$node(127.0.0.1)
SlurmctldPort=$(free_port)
SlurmdPort=$(free_port)
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
AuthInfo=socket=$work/munge.sock
CredType=cred/munge
StateSaveLocation=$work/state
SlurmdSpoolDir=$work/spool
SlurmctldPidFile=$work/slurmctld.pid
SlurmdPidFile=$work/slurmd.pid
SlurmctldLogFile=$work/slurmctld.log
SlurmdLogFile=$work/slurmd.log
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
SelectType=select/cons_tres
SelectTypeParameters=CR_CPU
MpiDefault=none
ReturnToService=2
SchedulerType=sched/backfill
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
SwitchType=switch/none
NodeName=$node NodeAddr=127.0.0.1 CPUs=$(nproc) State=UNKNOWN
PartitionName=imavm Nodes=ALL Default=YES MaxTime=INFINITE State=UP
CONF
slurmctld -f "$SLURM_CONF" || skip "slurmctld cannot start here: $(tail -n 3 "$work/slurmctld.log" 2>/dev/null)"
slurmd -f "$SLURM_CONF" || skip "slurmd cannot start here: $(tail -n 3 "$work/slurmd.log" 2>/dev/null)"
for _ in $(seq 60); do
  sinfo -h -N -o %t 2>/dev/null | grep -qx idle && break
  sleep 0.5
done
sinfo -h -N -o %t 2>/dev/null | grep -qx idle ||
  skip "the Slurm node did not come up: $(tail -n 3 "$work/slurmd.log" "$work/slurmctld.log" 2>/dev/null)"
echo "slurm: node $node is up ($(sinfo -h -N -o '%c CPUs'))"

reference

# the README's two commands: the array job, then the merge once every task has ended
out=$work/slurm
mkdir -p "$out"
jid=$(cd "$out" && sbatch --parsable --array=1-3 --cpus-per-task=1 \
  "$IMAVM_SOURCE/scripts/campaign_slurm.sh" "$campaign" "$out" "${campaign_opts[@]}") ||
  fail "sbatch of the array job failed"
echo "slurm: array job $jid submitted"
(cd "$out" && timeout 900 sbatch --parsable --wait --dependency="afterany:$jid" \
  --wrap "\"$IMAVM_CAMPAIGN\" merge $out/shard_1 $out/shard_2 $out/shard_3 -q --worst 0 --out $out/merged" >/dev/null) ||
  { cat "$out"/slurm-*.out >&2 2>/dev/null; fail "the merge job failed"; }
for k in 1 2 3; do
  [ -f "$out/shard_$k/results.csv" ] || { cat "$out"/slurm-*.out >&2; fail "array task $k wrote no results"; }
done
compare "$out/merged"
