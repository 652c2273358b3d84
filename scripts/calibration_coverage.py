#!/usr/bin/env python3
"""Synthetic DEM calibrations with known answers: do the 90 % intervals hold the truth?

usage: scripts/calibration_coverage.py --out DIR [--shearlab build/shearlab] [--trials 20]
           [--seed 1] [--noise 0.02] [--points 16] [--jobs 1] [--replay TAG] [--quiet]

Each trial
  1. draws a true parameter point (friction uniform in [0.35, 0.85], shear modulus
     log-uniform in [4e7, 2e8] Pa: the inner part of the fitted bounds, so that an
     interval can fall on both sides of the truth);
  2. runs `shearlab shear` at the truth on a packing seed the fit never uses
     (1000 + trial) and adds Gaussian noise of --noise times the curve's largest
     force (a fixed random stream per trial);
  3. fits both parameters with `shearlab calibrate` (bounds friction [0.2, 1.0],
     shear modulus [2e7, 3e8] Pa on a log scale, a pool of 3 packing seeds);
  4. records the estimate, the 90 % interval and the identified flag.

The sample is the small fast one of the calibration tests (tests/slow/tiny_enschede.hpp):
the Enschede square box with about 150 spheres of 3-3.75 mm under 300 N, 4 mm of travel,
with a time step of 1e-5 s (0.33 of the Rayleigh step at the largest fitted modulus).

DIR/trials/<k>/ holds each trial's case, measured curve and calibration; a finished
trial (its calibration.json exists) is not run again, so an interrupted sweep resumes.
DIR/coverage.csv (one row per trial and parameter) and DIR/coverage.json (the tally)
are rewritten atomically after every trial. --replay TAG runs `shearlab calibrate` again
on every trial (it reuses the trial's runs, so only the fit is recomputed: another
version of the fit on the same evaluations) and writes DIR/coverage_TAG.{csv,json}. Progress goes to stderr; --quiet
silences it. Exit status 1 with a message on a failed run or bad arguments.
"""
import argparse
import csv
import json
import math
import os
import random
import subprocess
import sys
import time

from tiny_enschede import tiny_enschede_case

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)

TRUTH_RANGE = {"friction": (0.35, 0.85, "linear"), "shear_modulus": (4e7, 2e8, "log")}
FIT_PARAMETERS = [
    {"name": "friction", "path": "contact.friction", "min": 0.2, "max": 1.0},
    {"name": "shear_modulus", "path": "material.shear_modulus", "min": 2e7, "max": 3e8, "scale": "log",
     "unit": "Pa"},
]


def fail(msg):
    print(f"calibration_coverage.py: {msg}", file=sys.stderr)
    sys.exit(1)


def write_atomic(path, text):
    tmp = path + ".tmp"
    with open(tmp, "w") as f:
        f.write(text)
        f.flush()
        os.fsync(f.fileno())
    os.replace(tmp, path)


def tiny_case():
    """The sample of tests/slow/tiny_enschede.hpp (travel 4 mm, step 1e-5 s)."""
    return tiny_enschede_case(0.004, 1e-5)


def draw_truth(rng):
    t = {}
    for name, (lo, hi, scale) in TRUTH_RANGE.items():
        u = rng.random()
        t[name] = math.exp(math.log(lo) + u * (math.log(hi) - math.log(lo))) if scale == "log" else lo + u * (hi - lo)
    return t


def write_rows_csv(path, rows):
    """rows (dicts with the same keys, in order) as a CSV with a header, atomically."""
    cols = list(rows[0].keys())
    lines = [",".join(cols)] + [",".join(str(r[c]) for c in cols) for r in rows]
    write_atomic(path, "\n".join(lines) + "\n")


def check_common_args(args, fail):
    """--noise and --shearlab, as the sweep drivers share them."""
    if not (0.0 <= args.noise < 1.0):
        fail(f"--noise: expected a fraction of the largest force in [0, 1), got {args.noise}")
    if not os.access(args.shearlab, os.X_OK):
        fail(f"--shearlab: {args.shearlab} is not an executable (build it first)")


def run(cmd, log):
    with open(log, "w") as f:
        r = subprocess.run(cmd, stdout=f, stderr=subprocess.STDOUT)
    if r.returncode != 0:
        fail(f"{' '.join(cmd)} exited with {r.returncode}; see {log}")


def read_curve(path):
    with open(path) as f:
        rows = list(csv.DictReader(f))
    if not rows or "shear_displacement_mm" not in rows[0] or "shear_force_N" not in rows[0]:
        fail(f"{path}: expected the columns shear_displacement_mm and shear_force_N")
    return [(float(r["shear_displacement_mm"]), float(r["shear_force_N"])) for r in rows]


def trial(k, args, base_rng_seed):
    d = os.path.join(args.out, "trials", f"{k:03d}")
    os.makedirs(d, exist_ok=True)
    rng = random.Random(base_rng_seed * 100003 + k)
    truth = draw_truth(rng)
    cal_out = os.path.join(d, "calibration")
    result = os.path.join(cal_out, "calibration.json")
    if args.replay and os.path.exists(result):
        run([args.shearlab, "calibrate", os.path.join(d, "calibration_definition.json"), "--out", cal_out,
             "--jobs", str(args.jobs), "--quiet", "--cache", os.path.join(args.out, "cache")],
            os.path.join(d, f"calibrate_{args.replay}.log"))
    if not os.path.exists(result):
        case = tiny_case()
        write_atomic(os.path.join(d, "tiny.json"), json.dumps(case, indent=2))
        meas_case = json.loads(json.dumps(case))
        meas_case["contact"]["friction"] = truth["friction"]
        meas_case["material"]["shear_modulus"] = truth["shear_modulus"]
        meas_case["sample"]["seed"] = 1000 + k
        write_atomic(os.path.join(d, "truth_case.json"), json.dumps(meas_case, indent=2))
        sim = os.path.join(d, "truth_run")
        if not os.path.exists(os.path.join(sim, "summary.json")):
            run([args.shearlab, "shear", os.path.join(d, "truth_case.json"), "--out", sim, "--quiet",
                 "--cache", os.path.join(args.out, "cache")], os.path.join(d, "truth_run.log"))
        curve = read_curve(os.path.join(sim, "curve.csv"))
        fmax = max(abs(f) for _, f in curve)
        noise = random.Random(base_rng_seed * 7919 + k)
        lines = ["horizontal_displacement_mm,shear_force_N"]
        lines += [f"{x:.6g},{f + noise.gauss(0.0, args.noise * fmax):.6g}" for x, f in curve]
        write_atomic(os.path.join(d, "measured.csv"), "\n".join(lines) + "\n")
        cal = {
            "description": f"synthetic trial {k}: truth friction {truth['friction']:.4g}, "
                           f"shear modulus {truth['shear_modulus']:.4g} Pa, packing seed {1000 + k}",
            "base_case": "tiny.json",
            "tests": [{"name": "synthetic", "file": "measured.csv", "format": "csv", "normal_load": 300.0}],
            "preparation": {"zero_force_points": 0, "displacement_origin": False},
            "parameters": FIT_PARAMETERS,
            "seeds": {"first": 1, "pool": 3},
            "budget": {"points": args.points, "batch": 2, "replicates": 3},
        }
        write_atomic(os.path.join(d, "calibration_definition.json"), json.dumps(cal, indent=2))
        run([args.shearlab, "calibrate", os.path.join(d, "calibration_definition.json"), "--out", cal_out,
             "--jobs", str(args.jobs), "--quiet", "--cache", os.path.join(args.out, "cache")],
            os.path.join(d, "calibrate.log"))
    with open(result) as f:
        out = json.load(f)
    rows = []
    params = out.get("parameters")
    if not isinstance(params, list):
        fail(f"{result}: no 'parameters' list")
    for p in params:
        name = p["name"]
        lo, hi = p["interval_90"]
        rows.append({"trial": k, "parameter": name, "truth": truth[name], "estimate": p["value"],
                     "lower_90": lo, "upper_90": hi, "identified": bool(p.get("identified")),
                     "covered": lo <= truth[name] <= hi,
                     "relative_error_pct": 100.0 * (p["value"] - truth[name]) / truth[name],
                     "points_used": out.get("points_used"), "wall_time_s": out.get("wall_time_s")})
    return rows


def tally(rows):
    t = {}
    for name in TRUTH_RANGE:
        r = [x for x in rows if x["parameter"] == name]
        ident = [x for x in r if x["identified"]]
        t[name] = {"trials": len(r), "covered": sum(x["covered"] for x in r),
                   "identified": len(ident), "covered_when_identified": sum(x["covered"] for x in ident),
                   "median_abs_error_pct_identified":
                       (sorted(abs(x["relative_error_pct"]) for x in ident)[len(ident) // 2] if ident else None)}
    return t


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--out", required=True)
    ap.add_argument("--shearlab", default=os.path.join(ROOT, "build", "shearlab"))
    ap.add_argument("--trials", type=int, default=20)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--noise", type=float, default=0.02)
    ap.add_argument("--points", type=int, default=16)
    ap.add_argument("--jobs", type=int, default=1)
    ap.add_argument("--replay", metavar="TAG", default="")
    ap.add_argument("--quiet", action="store_true")
    args = ap.parse_args()
    if args.trials < 1:
        fail(f"--trials: expected an integer >= 1, got {args.trials}")
    if args.replay and not args.replay.replace("_", "").isalnum():
        fail(f"--replay: expected a tag of letters, digits and _, got {args.replay!r}")
    check_common_args(args, fail)
    os.makedirs(args.out, exist_ok=True)
    rows = []
    start = time.time()
    for k in range(args.trials):
        t0 = time.time()
        rows += trial(k, args, args.seed)
        tag = f"_{args.replay}" if args.replay else ""
        write_rows_csv(os.path.join(args.out, f"coverage{tag}.csv"), rows)
        write_atomic(os.path.join(args.out, f"coverage{tag}.json"),
                     json.dumps({"trials_done": k + 1, "noise": args.noise, "points": args.points,
                                 "tally": tally(rows)}, indent=2) + "\n")
        if not args.quiet:
            el = time.time() - start
            eta = el / (k + 1) * (args.trials - k - 1)
            print(f"[coverage] trial {k + 1}/{args.trials} done in {time.time() - t0:.0f} s, "
                  f"elapsed {el:.0f} s, ETA {eta:.0f} s", file=sys.stderr)
    print(json.dumps(tally(rows), indent=2))


if __name__ == "__main__":
    main()
