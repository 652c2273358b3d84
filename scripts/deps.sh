#!/bin/sh
# Installs the Debian packages shearlab needs, only those that are missing.
# Run as root on Debian 12 (bookworm) or later.
set -eu
PKGS="cmake g++ make pkg-config libeigen3-dev nlohmann-json3-dev libfftw3-dev libgtest-dev libbenchmark-dev libnlopt-dev python3 python3-matplotlib python3-numpy python3-vtk9"
missing=""
for p in $PKGS; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing="$missing $p"
done
if [ -n "$missing" ]; then
  echo "deps.sh: installing$missing" >&2
  export DEBIAN_FRONTEND=noninteractive
  apt-get update -qq || echo "deps.sh: apt-get update failed; trying the cached package lists" >&2
  apt-get install -y -qq --no-install-recommends $missing
fi
