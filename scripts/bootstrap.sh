#!/usr/bin/env bash
# Installs the Debian 12 packages imavm's build needs. Idempotent: when every package is already
# present it makes no apt call. Works as root or through sudo.
#
#   scripts/bootstrap.sh [COMPONENT...]     COMPONENT: core tests bench sim apps web plots fuzz all
#                                           (default: all, which leaves out fuzz)
#
# Exit codes: 0 all present or installed, 1 installation failed, 2 bad usage.
set -euo pipefail

declare -A pkgs=(
  [core]="build-essential cmake ninja-build pkg-config libeigen3-dev"
  [tests]="libgtest-dev libgmock-dev parallel slurmctld slurmd slurm-client munge openssh-server openssh-client"
  [bench]="libbenchmark-dev"
  [sim]="libode-dev libfcl-dev liburdfdom-dev libyaml-cpp-dev libosmesa6-dev libpng-dev libcli11-dev nlohmann-json3-dev"
  [apps]="cyclonedds-dev cyclonedds-tools libyaml-cpp-dev openssl"
  [web]="libcivetweb-dev chromium"
  [plots]="python3-matplotlib python3-numpy python3-yaml ffmpeg"
  [fuzz]="clang-14 libclang-rt-14-dev"
)
order="core tests bench sim apps web plots"

usage() { sed -n '2,8p' "$0" | sed 's/^# \{0,1\}//'; }

components=()
for arg in "$@"; do
  case "$arg" in
    -h|--help) usage; exit 0 ;;
    all) read -r -a components <<<"$order" ;;
    core|tests|bench|sim|apps|web|plots|fuzz) components+=("$arg") ;;
    *) echo "bootstrap: unknown component '$arg' (allowed: $order all)" >&2; exit 2 ;;
  esac
done
[ ${#components[@]} -gt 0 ] || read -r -a components <<<"$order"

wanted=()
for c in "${components[@]}"; do
  for p in ${pkgs[$c]}; do wanted+=("$p"); done
  # the console's front end is built with node and npm: Debian's unless a Node.js is installed
  if [ "$c" = web ] && ! { command -v node && command -v npm; } >/dev/null 2>&1; then wanted+=(nodejs npm); fi
done

missing=()
for p in $(printf '%s\n' "${wanted[@]}" | sort -u); do
  if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q 'install ok installed'; then
    missing+=("$p")
  fi
done

if [ ${#missing[@]} -eq 0 ]; then
  echo "bootstrap: all ${#wanted[@]} packages for [${components[*]}] are installed"
  exit 0
fi

if [ "$(id -u)" -eq 0 ]; then
  sudo_cmd=()
elif command -v sudo >/dev/null 2>&1; then
  sudo_cmd=(sudo)
else
  echo "bootstrap: missing packages (${missing[*]}) and neither root nor sudo is available" >&2
  exit 1
fi

echo "bootstrap: installing ${missing[*]}"
export DEBIAN_FRONTEND=noninteractive
"${sudo_cmd[@]}" apt-get update -qq
"${sudo_cmd[@]}" env DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends "${missing[@]}"
echo "bootstrap: done"
