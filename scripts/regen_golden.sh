#!/bin/sh
# Regenerates golden regression references in data/golden/ (see
# data/golden/README.md). Run it only when a change of the results is intended
# and understood, and say why in the commit.
#   usage: scripts/regen_golden.sh [BUILD_DIR [CASE...]]   (default: build, every case)
#   cases: settle_small bonded_block linear_settle servo_lid shear_curve
#          (tests/tools/regen_golden --list)
# The files are written by tests/tools/regen_golden, never by a test run (the
# test fails when SHEARLAB_REGEN_GOLDEN is set). The script first shows how the
# current build compares with the files in the tree, then generates every
# case asked for twice (1 and 2 threads) and requires the two to be identical
# (a reference that is not reproducible is no reference), and only then
# replaces the files.
set -eu
root=$(cd "$(dirname "$0")/.." && pwd)
build=${1:-"$root/build"}
[ $# -gt 0 ] && shift
cmake -S "$root" -B "$build" -DCMAKE_BUILD_TYPE=Release >/dev/null
cmake --build "$build" --target test_regression regen_golden -j2
cases="$*"
[ -n "$cases" ] || cases=$("$build/tests/regen_golden" --list)
echo "--- the current build against the references in the tree:"
"$build/tests/test_regression" --gtest_filter='Golden.*' || true
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
mkdir "$tmp/a" "$tmp/b"
# the results do not depend on the thread count (tests/unit/test_threads.cpp);
# two counts check that for the references themselves
OMP_NUM_THREADS=1 "$build/tests/regen_golden" "$tmp/a" $cases
OMP_NUM_THREADS=2 "$build/tests/regen_golden" "$tmp/b" $cases
for c in $cases; do
    cmp "$tmp/a/$c.json" "$tmp/b/$c.json" ||
        { echo "regen_golden: two runs of $c differ; the reference is not reproducible" >&2; exit 1; }
done
for c in $cases; do mv "$tmp/a/$c.json" "$root/data/golden/$c.json"; done
"$build/tests/test_regression" --gtest_filter='Golden.*'
git -C "$root" diff --stat -- data/golden/ || true
