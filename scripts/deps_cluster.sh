#!/bin/sh
# The Debian packages of the cluster tests (tests/cluster/): Slurm's
# controller, node daemon and client commands (slurm-wlm) and its
# authentication service (munge). Not part of scripts/deps.sh: only the
# cluster test harness (tests/cluster/slurm_harness.sh) needs them, and it
# calls this script itself. Exit 0 when the packages are there (installing
# them as root when missing), non-zero when they cannot be installed.
set -eu
pkgs="slurm-wlm munge"
missing=""
for p in $pkgs; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing="$missing $p"
done
[ -z "$missing" ] && exit 0
if [ "$(id -u)" != 0 ]; then
  echo "deps_cluster.sh: missing Debian packages:$missing (run as root to install them)" >&2
  exit 1
fi
export DEBIAN_FRONTEND=noninteractive
apt-get update -qq >/dev/null
# shellcheck disable=SC2086
apt-get install -y -qq --no-install-recommends $missing >/dev/null
