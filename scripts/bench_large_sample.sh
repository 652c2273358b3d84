#!/bin/bash
# The larger-sample benchmark of docs/performance.md: the calibrated case with
# finer spheres (0.65-1.46 mm, about 5,000 spheres and 14,500 bonds) sheared
# to 3 mm, on 1 and 2 threads, for one or two builds, interleaved repetitions.
# Each build settles its packing once into OUT/cache_<k> (the cache key holds
# the binary), then every repetition runs build 1 on 1 and 2 threads, build 2
# on 1 and 2 threads, ... The stage times come from the runs' own progress
# lines ("[load] done in ..."); OUT/times.csv collects them.
#
#   scripts/bench_large_sample.sh --out DIR [--reps N] BIN [BIN2]
set -euo pipefail
out="" reps=3 bins=()
while [ $# -gt 0 ]; do
    case "$1" in
        --out) out="$2"; shift 2 ;;
        --reps) reps="$2"; shift 2 ;;
        -h|--help) sed -n 2,11p "$0"; exit 0 ;;
        *) bins+=("$1"); shift ;;
    esac
done
if [ -z "$out" ] || [ ${#bins[@]} -lt 1 ]; then
    echo "bench_large_sample.sh: usage: --out DIR [--reps N] BIN [BIN2]" >&2; exit 2
fi
case "$reps" in ''|*[!0-9]*) echo "bench_large_sample.sh: --reps: expected a whole number, got '$reps'" >&2; exit 2 ;; esac
here="$(cd "$(dirname "$0")/.." && pwd)"
mkdir -p "$out"
run() {  # k T tag
    local k="$1" T="$2" tag="$3" bin="${bins[$1]}"
    "$bin" shear "$here/data/cases/calibrated.json" --set sample.radius.min=0.65e-3 --set sample.radius.max=1.46e-3 \
        --set bond.radius=0.45e-3 --set protocol.max_displacement=0.003 --threads "$T" \
        --cache "$out/cache_$k" --out "$out/run_${k}_${T}_$tag" 2> "$out/log_${k}_${T}_$tag" > /dev/null
}
stage() { grep -E "^\[$1\] done in" "$2" | sed -E 's/.*done in ([0-9.]+) s.*/\1/'; }
for k in "${!bins[@]}"; do run "$k" 1 warm; done
echo "build,threads,repetition,load_s,shear_s" > "$out/times.csv"
for r in $(seq 1 "$reps"); do
    for k in "${!bins[@]}"; do
        for T in 1 2; do
            run "$k" "$T" "r$r"
            log="$out/log_${k}_${T}_r$r"
            echo "$k,$T,$r,$(stage load "$log"),$(stage shear "$log")" | tee -a "$out/times.csv"
        done
    done
done
