#!/bin/sh
# Regenerates data/golden/settle_small.json (the golden regression reference,
# see data/golden/README.md). Run it only when a change of the results is
# intended and understood, and say why in the commit.
#   usage: scripts/regen_golden.sh [BUILD_DIR]   (default: build)
set -eu
root=$(cd "$(dirname "$0")/.." && pwd)
build=${1:-"$root/build"}
cmake -S "$root" -B "$build" -DCMAKE_BUILD_TYPE=Release >/dev/null
cmake --build "$build" --target test_regression -j2
# one thread: the result does not depend on it (tests/unit/test_threads.cpp),
# this only avoids a pointless dependence on the machine
OMP_NUM_THREADS=1 SHEARLAB_REGEN_GOLDEN=1 "$build/tests/test_regression" --gtest_filter='Golden.SettleSmallMatchesReference'
# the fresh file must pass its own comparison
"$build/tests/test_regression" --gtest_filter='Golden.*'
git -C "$root" diff --stat -- data/golden/ || true
