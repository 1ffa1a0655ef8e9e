#!/usr/bin/env bash
# scripts/campaign_parallel.sh with HOSTS over ssh: a private sshd on a loopback port of its own,
# with a throwaway host key and a throwaway client key, serves as a two-slot remote host; GNU
# parallel runs three shards of the smoke campaign there and the script merges them. The merged
# results.csv must equal the one-process run's byte for byte. Needs the Debian packages
# openssh-server, openssh-client and parallel (scripts/bootstrap.sh tests). Exits 77 (skipped)
# only when sshd cannot start or accept the key here, and says why.
#
#   IMAVM_CAMPAIGN=build/release/apps/imavm_campaign IMAVM_SOURCE=. tests/cluster/ssh_campaign_test.sh
source "$(dirname "$0")/common.sh"

sshd=$(command -v sshd || echo /usr/sbin/sshd)
[ -x "$sshd" ] || skip "sshd is not installed (scripts/bootstrap.sh tests installs openssh-server)"
for tool in ssh ssh-keygen parallel; do
  command -v "$tool" >/dev/null || skip "$tool is not installed (scripts/bootstrap.sh tests installs it)"
done

stop() {
  [ -f "$work/sshd.pid" ] && kill "$(cat "$work/sshd.pid")" 2>/dev/null || true
  rm -rf "$work"
}
trap stop EXIT

ssh-keygen -q -t ed25519 -N '' -f "$work/host_key"
ssh-keygen -q -t ed25519 -N '' -f "$work/id"
cp "$work/id.pub" "$work/authorized_keys"
chmod 600 "$work/authorized_keys"
# root's sshd separates privileges into /run/sshd (created at boot by the service, which is not running)
[ "$(id -u)" -ne 0 ] || mkdir -p /run/sshd
started=
for _ in 1 2 3; do
  port=$(free_port)
  cat >"$work/sshd_config" <<CONF
Port $port
ListenAddress 127.0.0.1
HostKey $work/host_key
AuthorizedKeysFile $work/authorized_keys
PidFile $work/sshd.pid
PasswordAuthentication no
KbdInteractiveAuthentication no
PermitRootLogin prohibit-password
StrictModes no
UsePAM no
CONF
  if "$sshd" -f "$work/sshd_config" -E "$work/sshd.log"; then started=1; break; fi
done
[ -n "$started" ] || skip "sshd cannot start here: $(tail -n 3 "$work/sshd.log" 2>/dev/null)"
ssh_cmd="ssh -p $port -i $work/id -o BatchMode=yes -o StrictHostKeyChecking=no -o UserKnownHostsFile=$work/known_hosts -o LogLevel=ERROR"
login="$(id -un)@127.0.0.1"
for _ in $(seq 20); do
  $ssh_cmd "$login" true 2>/dev/null && break
  sleep 0.25
done
$ssh_cmd "$login" true || skip "sshd on port $port does not accept the key: $(tail -n 3 "$work/sshd.log")"
echo "ssh: $login:$port accepts the throwaway key"

reference

# three shards on the "remote" host, two at a time; the script merges them into OUT/merged
HOSTS="2/$ssh_cmd $login" timeout 900 "$IMAVM_SOURCE/scripts/campaign_parallel.sh" \
  "$campaign" "$work/ssh" 3 "${campaign_opts[@]}" || fail "campaign_parallel.sh over ssh exited $?"
# the key check above logged in once; every shard logs in again
logins=$(grep -c "Accepted publickey" "$work/sshd.log")
[ "$logins" -ge 4 ] || fail "only $((logins - 1)) logins through sshd for 3 shards"
echo "ssh: $((logins - 1)) logins through sshd for the shards"
compare "$work/ssh/merged"
