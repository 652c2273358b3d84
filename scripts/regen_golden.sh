#!/bin/sh
# Regenerates data/golden/settle_small.json (the golden regression reference,
# see data/golden/README.md). Run it only when a change of the results is
# intended and understood, and say why in the commit.
#   usage: scripts/regen_golden.sh [BUILD_DIR]   (default: build)
# The file is written by tests/tools/regen_golden, never by a test run (the
# test fails when SHEARLAB_REGEN_GOLDEN is set). The script first shows how the
# current build compares with the file in the tree, then generates twice and
# requires the two to be identical (a reference that is not reproducible is
# no reference), and only then replaces the file.
set -eu
root=$(cd "$(dirname "$0")/.." && pwd)
build=${1:-"$root/build"}
golden="$root/data/golden/settle_small.json"
cmake -S "$root" -B "$build" -DCMAKE_BUILD_TYPE=Release >/dev/null
cmake --build "$build" --target test_regression regen_golden -j2
echo "--- the current build against the reference in the tree:"
"$build/tests/test_regression" --gtest_filter='Golden.SettleSmallMatchesReference' || true
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
# one thread: the result does not depend on it (tests/unit/test_threads.cpp),
# this only avoids a pointless dependence on the machine
OMP_NUM_THREADS=1 "$build/tests/regen_golden" "$tmp/a.json"
OMP_NUM_THREADS=2 "$build/tests/regen_golden" "$tmp/b.json"
cmp "$tmp/a.json" "$tmp/b.json" || { echo "regen_golden: two runs differ; the reference is not reproducible" >&2; exit 1; }
mv "$tmp/a.json" "$golden"
"$build/tests/test_regression" --gtest_filter='Golden.*'
git -C "$root" diff --stat -- data/golden/ || true
