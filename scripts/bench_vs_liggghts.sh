#!/bin/bash
# Side-by-side speed benchmark: shearlab vs LIGGGHTS 3.8.0 on the "shearbox settle" beds.
#
#   scripts/bench_vs_liggghts.sh [--cases "small 20k 100k"] [--reps N] [--shearlab PATH]
#                                [--out DIR] [--workers "1 2"] [--packings DIR]
#
# Both codes start from the same settled packing (all particles at rest, no tangential
# history): LIGGGHTS via a data file made by scripts/liggghts/make_data.py, shearlab via
#   $SHEARLAB bench --case CASE --packing FILE --steps S --threads T --json
# (prints one JSON line with particles, steps, threads, particle_steps_per_s,
# contacts_per_particle).  The 100k case is the 20k bed replicated 5 x 1 x 1 in x
# (shearlab is given the 20k packing and replicates it itself).
#
# For every repetition, case and worker count T (1, 2) it runs LIGGGHTS on T MPI ranks
# and shearlab on T threads, interleaved (the order of the two codes alternates between
# repetitions), so slow drifts of the machine speed hit both alike.
# Placement: LIGGGHTS ranks are bound to cores 0, 1 (mpirun --bind-to core); shearlab on
# 1 thread is pinned to core 0 (taskset) and on 2 threads binds its threads the same way.
# Figure of merit: particle-steps/s = N * steps / time; for LIGGGHTS the time is the
# "Loop time" of the timed run (set-up and the final coordination-number pass excluded).
#
# Timed steps: small 20000, 20k 5000, 100k 1000; multiply all by env STEPS_SCALE (e.g. 0.1).
# Other env: LIGGGHTS (binary, default liggghts), MPIRUN (default
#   "mpirun --allow-run-as-root --oversubscribe --bind-to core"), LIGGGHTS_NRELAX (untimed
#   LIGGGHTS steps before the timed run, default 0 = start from the identical state as
#   shearlab), RUN_TIMEOUT_S (per run, default 7200).
# CSV kinetic energies: ke_start_J / ke_end_J = total (translational + rotational) kinetic
#   energy at the start / end of the timed run (shearlab: its kinetic_energy_*_J keys),
#   ke_rot_end_J = rotational part (LIGGGHTS only).
# Output (all under --out, default build/bench): bench_results.csv (one row per run),
#   shearlab_raw.jsonl, summary.md (the table), logs/, data/ (LIGGGHTS data files).
set -u

ROOT=$(cd "$(dirname "$0")/.." && pwd)
LIGDIR="$ROOT/scripts/liggghts"
CASES="small 20k 100k"
REPS=3
WORKERS="1 2"
SHEARLAB="${SHEARLAB:-$ROOT/build/shearlab}"
OUT="$ROOT/build/bench"
PACKINGS="${PACKINGS:-/work/shared/peers/liggghts}"
STEPS_SCALE="${STEPS_SCALE:-1}"
LIGGGHTS="${LIGGGHTS:-liggghts}"
MPIRUN="${MPIRUN:-mpirun --allow-run-as-root --oversubscribe --bind-to core}"
LIGGGHTS_NRELAX="${LIGGGHTS_NRELAX:-0}"
RUN_TIMEOUT_S="${RUN_TIMEOUT_S:-7200}"

usage() { sed -n '2,31p' "$0" | sed 's/^# \{0,1\}//'; exit "${1:-0}"; }
while [ $# -gt 0 ]; do
  case "$1" in
    --cases)    CASES="$2"; shift 2 ;;
    --reps)     REPS="$2"; shift 2 ;;
    --shearlab) SHEARLAB="$2"; shift 2 ;;
    --out)      OUT="$2"; shift 2 ;;
    --workers)  WORKERS="$2"; shift 2 ;;
    --packings) PACKINGS="$2"; shift 2 ;;
    -h|--help)  usage 0 ;;
    *) echo "unknown argument: $1" >&2; usage 2 ;;
  esac
done

die() { echo "bench_vs_liggghts: $*" >&2; exit 1; }
command -v python3 >/dev/null || die "python3 not found"
mkdir -p "$OUT" || die "cannot create $OUT"
OUT=$(cd "$OUT" && pwd)
LOGS="$OUT/logs"; DATA="$OUT/data"
mkdir -p "$LOGS" "$DATA"
CSV="$OUT/bench_results.csv"
JSONL="$OUT/shearlab_raw.jsonl"
BENCHLOG="$LOGS/bench.txt"

for c in $CASES; do
  case "$c" in small|20k|100k) ;; *) die "unknown case '$c' (small, 20k, 100k)";; esac
done
[[ "$REPS" =~ ^[0-9]+$ ]] && [ "$REPS" -ge 1 ] || die "--reps must be a positive integer"

# ---- which codes can run ------------------------------------------------------------
HAVE_LIG=1
if ! command -v "$LIGGGHTS" >/dev/null; then
  echo "bench_vs_liggghts: LIGGGHTS binary '$LIGGGHTS' not found: LIGGGHTS runs skipped" >&2; HAVE_LIG=0
fi
HAVE_SL=1
if [ ! -x "$SHEARLAB" ] || [ -d "$SHEARLAB" ]; then
  if command -v "$SHEARLAB" >/dev/null 2>&1 && [ ! -d "$SHEARLAB" ]; then
    SHEARLAB=$(command -v "$SHEARLAB")
  else
    echo "bench_vs_liggghts: shearlab binary '$SHEARLAB' not found or not executable:" \
         "shearlab runs skipped, LIGGGHTS numbers only (use --shearlab PATH)" >&2
    HAVE_SL=0
  fi
fi
[ $HAVE_LIG = 1 ] || [ $HAVE_SL = 1 ] || die "neither LIGGGHTS nor shearlab can run"
TIMEOUT=""; command -v timeout >/dev/null && TIMEOUT="timeout $RUN_TIMEOUT_S"

base_steps() { case "$1" in small) echo 20000;; 20k) echo 5000;; 100k) echo 1000;; esac; }
steps_for() {
  awk -v b="$(base_steps "$1")" -v s="$STEPS_SCALE" \
      'BEGIN{ n=int(b*s+0.5); if (n<1) n=1; print n }'
}
packing_for() { case "$1" in small) echo "$PACKINGS/packing_small.txt";; *) echo "$PACKINGS/packing_20k.txt";; esac; }
input_for()   { case "$1" in small) echo "$LIGDIR/in.bench_small";; *) echo "$LIGDIR/in.bench_periodic";; esac; }
replicate_for() { case "$1" in 100k) echo "5 1 1";; *) echo "1 1 1";; esac; }

# ---- LIGGGHTS data files ------------------------------------------------------------
for c in $CASES; do
  p=$(packing_for "$c"); [ -r "$p" ] || die "packing file $p not readable (use --packings DIR)"
  if [ $HAVE_LIG = 1 ]; then
    d="$DATA/$c.data"
    if [ ! -s "$d" ] || [ "$p" -nt "$d" ] || [ "$LIGDIR/make_data.py" -nt "$d" ]; then
      python3 "$LIGDIR/make_data.py" "$p" "$d" --replicate $(replicate_for "$c") --density 1800 \
        || die "make_data.py failed for $c"
    fi
  fi
done

# ---- parsers ------------------------------------------------------------------------
# LIGGGHTS log -> "particles,steps,loop_time_s,particle_steps_per_s,Z,ke_start,ke_end,kerot_end,atoms_start,atoms_end"
parse_liggghts() {
  python3 - "$1" "$2" <<'PY'
import re, sys
log, nsteps = sys.argv[1], int(sys.argv[2])
try:
    lines = open(log, errors="replace").read().splitlines()
except OSError:
    print(","*9); sys.exit(0)
loop = None; z = ""; rows = []; state = 0; cols = None
for ln in lines:
    if state == 0 and re.match(r"^BENCH timed run \d+ steps", ln):
        state = 1; continue
    if state == 1 and ln.split()[:1] == ["Step"]:
        cols = ln.split(); state = 2; continue
    if state == 2:
        f = ln.split()
        if f and re.match(r"^-?\d+$", f[0]) and len(f) == len(cols):
            rows.append(dict(zip(cols, f))); continue
        m = re.match(r"^Loop time of (\S+) on (\d+) procs for (\d+) steps with (\d+) atoms", ln)
        if m and int(m.group(3)) == nsteps:
            loop = (float(m.group(1)), int(m.group(2)), int(m.group(3)), int(m.group(4)))
            state = 3
        continue
    m = re.match(r"^BENCH Z (\S+)", ln)
    if m: z = m.group(1)
if loop is None:
    print(","*9); sys.exit(0)
t, procs, s, n = loop
psps = n * s / t if t > 0 else float("nan")
g = lambda r, k: r.get(k, "") if r else ""
first, last = (rows[0], rows[-1]) if rows else (None, None)
def ketot(r):  # translational + rotational kinetic energy, J
    try: return f"{float(r['KinEng']) + float(r['rke']):.6g}"
    except (TypeError, KeyError, ValueError): return ""
print(f"{n},{s},{t:.6g},{psps:.6g},{z},{ketot(first)},{ketot(last)},"
      f"{g(last,'rke')},{g(first,'Atoms')},{g(last,'Atoms')}")
PY
}
# shearlab stdout -> "particles,steps,particle_steps_per_s,Z,threads,seconds,ke_start,ke_end"
# (last JSON line; the last three are optional keys "seconds", "kinetic_energy_start_J",
# "kinetic_energy_end_J");
# also appends that JSON object (plus rep, run_case) to the raw JSONL file.
parse_shearlab() {
  python3 - "$@" <<'PY'
import json, sys
out, jsonl, rep, case = sys.argv[1:5]
obj = None
for ln in open(out, errors="replace"):
    ln = ln.strip()
    if ln.startswith("{"):
        try: obj = json.loads(ln)
        except ValueError: pass
if not isinstance(obj, dict):
    print(",,,,,,,"); sys.exit(0)
with open(jsonl, "a") as f:
    f.write(json.dumps(dict({"rep": int(rep), "run_case": case}, **obj)) + "\n")
g = lambda k: "" if obj.get(k) is None else str(obj.get(k))
print(",".join([g("particles"), g("steps"), g("particle_steps_per_s"), g("contacts_per_particle"), g("threads"),
                g("seconds"), g("kinetic_energy_start_J"), g("kinetic_energy_end_J")]))
PY
}

now() { date -u +%FT%TZ; }
# The same placement for both codes: mpirun --bind-to core puts rank r on core r, so
# shearlab on 1 thread runs on core 0 and on T threads binds thread t to core t (the
# two cores of the machines this ran on differ in speed by up to 20 % at times, so an
# unpinned run would be a coin toss against a pinned one).
pin_for() {
  if [ "$1" -eq 1 ]; then command -v taskset >/dev/null && echo "taskset -c 0"
  else echo "env OMP_PROC_BIND=true OMP_PLACES=cores"; fi
}
load() { cut -d' ' -f1-3 /proc/loadavg; }

echo "rep,case,code,workers,particles,steps,loop_time_s,wall_time_s,particle_steps_per_s,contacts_per_particle,ke_start_J,ke_end_J,ke_rot_end_J,atoms_start,atoms_end,status,log" > "$CSV"
: > "$JSONL"
echo "$(now) start cases='$CASES' reps=$REPS workers='$WORKERS' STEPS_SCALE=$STEPS_SCALE shearlab=$([ $HAVE_SL = 1 ] && echo "$SHEARLAB" || echo none)" | tee -a "$BENCHLOG"

run_liggghts() {  # rep case np steps
  local r=$1 c=$2 np=$3 s=$4 tag log t0 t1 rc vals status
  tag="liggghts_${c}_np${np}_r${r}"; log="$LOGS/$tag.log"
  echo "$(now) $tag steps=$s load=$(load)" | tee -a "$BENCHLOG"
  t0=$(date +%s.%N)
  (cd "$LOGS" && $TIMEOUT $MPIRUN -np "$np" "$LIGGGHTS" -in "$(input_for "$c")" -var sdir "$LIGDIR" \
      -var datafile "$DATA/$c.data" -var nsteps "$s" -var nrelax "$LIGGGHTS_NRELAX" \
      -log "$log" -nocite -screen none) > "$LOGS/$tag.out" 2>&1
  rc=$?; t1=$(date +%s.%N)
  vals=$(parse_liggghts "$log" "$s")
  IFS=, read -r n ss lt psps z ke0 ke1 kr1 a0 a1 <<< "$vals"
  status=""
  [ $rc -ne 0 ] && status+="+failed_rc$rc"
  [ -z "$psps" ] && status+="+no_loop_time"
  if { [ -n "$a0" ] && [ -n "$a1" ] && [ "$a0" != "$a1" ]; } || grep -q "Lost atoms" "$log" 2>/dev/null; then
    status+="+lost_atoms"
  fi
  status=${status#+}; status=${status:-ok}
  echo "$r,$c,liggghts,$np,$n,$s,$lt,$(awk -v a="$t0" -v b="$t1" 'BEGIN{printf "%.3f", b-a}'),$psps,$z,$ke0,$ke1,$kr1,$a0,$a1,$status,$log" >> "$CSV"
  echo "    -> LIGGGHTS np=$np: N=$n steps=$ss loop=${lt}s particle_steps_per_s=$psps Z=$z KE ${ke0} -> ${ke1} J atoms ${a0}->${a1} [$status]"
}

run_shearlab() {  # rep case threads steps
  local r=$1 c=$2 th=$3 s=$4 tag out err t0 t1 rc vals status
  tag="shearlab_${c}_t${th}_r${r}"; out="$LOGS/$tag.json"; err="$LOGS/$tag.log"
  echo "$(now) $tag steps=$s load=$(load)" | tee -a "$BENCHLOG"
  t0=$(date +%s.%N)
  $TIMEOUT $(pin_for "$th") "$SHEARLAB" bench --case "$c" --packing "$(packing_for "$c")" --steps "$s" --threads "$th" \
      --json > "$out" 2> "$err"
  rc=$?; t1=$(date +%s.%N)
  vals=$(parse_shearlab "$out" "$JSONL" "$r" "$c")
  IFS=, read -r n ss psps z tj secs ke0 ke1 <<< "$vals"
  status=""
  [ $rc -ne 0 ] && status+="+failed_rc$rc"
  [ -z "$psps" ] && status+="+no_json"
  [ -n "$ss" ] && [ "$ss" != "$s" ] && status+="+steps_mismatch"
  [ -n "$tj" ] && [ "$tj" != "$th" ] && status+="+threads_mismatch"
  status=${status#+}; status=${status:-ok}
  local lt="$secs"
  [ -z "$lt" ] && [ -n "$psps" ] && [ -n "$n" ] && lt=$(awk -v n="$n" -v s="${ss:-$s}" -v p="$psps" 'BEGIN{ if (p>0) printf "%.6g", n*s/p }')
  echo "$r,$c,shearlab,$th,$n,${ss:-$s},$lt,$(awk -v a="$t0" -v b="$t1" 'BEGIN{printf "%.3f", b-a}'),$psps,$z,$ke0,$ke1,,,,$status,$err" >> "$CSV"
  echo "    -> shearlab T=$th: N=$n steps=${ss:-$s} time=${lt}s particle_steps_per_s=$psps Z=$z KE ${ke0} -> ${ke1} J [$status]"
  if [ $rc -ne 0 ]; then echo "       (stderr tail: $(tail -n 3 "$err" | tr '\n' ' '))"; fi
}

for r in $(seq 1 "$REPS"); do
  for c in $CASES; do
    s=$(steps_for "$c")
    for w in $WORKERS; do
      if [ $((r % 2)) -eq 1 ]; then
        [ $HAVE_LIG = 1 ] && run_liggghts "$r" "$c" "$w" "$s"
        [ $HAVE_SL = 1 ]  && run_shearlab "$r" "$c" "$w" "$s"
      else
        [ $HAVE_SL = 1 ]  && run_shearlab "$r" "$c" "$w" "$s"
        [ $HAVE_LIG = 1 ] && run_liggghts "$r" "$c" "$w" "$s"
      fi
    done
  done
done
echo "$(now) done" | tee -a "$BENCHLOG"

# ---- summary table (medians over repetitions; ratios of paired runs) ------------------
python3 - "$CSV" "$CASES" "$WORKERS" "$STEPS_SCALE" <<'PY' | tee "$OUT/summary.md"
import csv, statistics, sys
path, cases, workers, scale = sys.argv[1], sys.argv[2].split(), sys.argv[3].split(), sys.argv[4]
rows = list(csv.DictReader(open(path)))
def med(code, c, w, key="particle_steps_per_s"):
    v = [float(r[key]) for r in rows if r["code"] == code and r["case"] == c and r["workers"] == w
         and r["status"] == "ok" and r[key] not in ("", "nan")]
    return (statistics.median(v), len(v)) if v else (None, 0)
fmt = lambda x: "n/a" if x is None else f"{x:.3g}"
print()
print(f"Median particle-steps/s (STEPS_SCALE={scale}; n = successful repetitions)")
print()
# paired: the two codes' runs of one repetition follow each other, so their
# ratio cancels most of a slow drift of the machine's speed
def paired(c, w):
    by = {}
    for r in rows:
        if r["case"] == c and r["workers"] == w and r["status"] == "ok" and r["particle_steps_per_s"] not in ("", "nan"):
            by.setdefault(r["rep"], {})[r["code"]] = float(r["particle_steps_per_s"])
    return sorted(v["shearlab"] / v["liggghts"] for v in by.values() if "shearlab" in v and "liggghts" in v)
print("| case | threads/ranks | LIGGGHTS particle-steps/s (median) | shearlab particle-steps/s (median) | ratio shearlab/LIGGGHTS | paired ratios per repetition (median; min-max) |")
print("|---|---|---|---|---|---|")
for c in cases:
    for w in workers:
        (l, nl), (s, ns) = med("liggghts", c, w), med("shearlab", c, w)
        ratio = f"{s / l:.3g}" if (l and s) else "n/a"
        pr = paired(c, w)
        pcol = f"{statistics.median(pr):.3g}; {pr[0]:.3g}-{pr[-1]:.3g}" if pr else "n/a"
        print(f"| {c} | {w} | {fmt(l)} (n={nl}) | {fmt(s)} (n={ns}) | {ratio} | {pcol} |")
print()
print("| case | LIGGGHTS contacts/particle (median) | shearlab contacts/particle (median) |")
print("|---|---|---|")
for c in cases:
    zl = med("liggghts", c, workers[0], "contacts_per_particle")[0]
    zs = med("shearlab", c, workers[0], "contacts_per_particle")[0]
    print(f"| {c} | {fmt(zl)} | {fmt(zs)} |")
bad = [r for r in rows if r["status"] != "ok"]
if bad:
    print()
    print("Runs not ok: " + "; ".join(f"{r['code']} {r['case']} w={r['workers']} rep {r['rep']}: {r['status']}" for r in bad))
PY
echo
echo "raw numbers: $CSV"
echo "logs:        $LOGS"
