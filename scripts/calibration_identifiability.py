#!/usr/bin/env python3
"""Identifiability on the Enschede-size sample: DEM calibrations with known answers.

usage: scripts/calibration_identifiability.py --out DIR [--shearlab build/shearlab]
           [--truths "0.4:1.5e8 0.6:8e7"] [--seeds-per-truth 3] [--loads "300 600 1000"]
           [--noise 0.02] [--points 22] [--fit friction shear_modulus] [--jobs 2] [--quiet]

The small sample of scripts/calibration_coverage.py (about 150 spheres) cannot identify
the friction: one packing differs from another by more than the friction moves the curve.
This driver asks the same question on the sample the real calibrations use: the
Enschede square box of data/cases/enschede_sand.json (spheres of 1.8-2.7 mm radius,
about 1,100 per specimen), grown by radius expansion to a solid fraction of 0.62, three
normal loads fitted at once, 5 mm of travel, the time step at 0.3 of the Rayleigh step.

For every true point (friction:shear_modulus) and every one of --seeds-per-truth trials:
  1. the "measured" curves: `shearlab shear` at the truth, one per load, each on a packing
     seed the fit never uses (5000 + 100 trial + test), plus Gaussian noise of --noise
     times the curve's largest force;
  2. `shearlab calibrate` fits friction [0.2, 1.0] and shear modulus [5e7, 6e8] Pa (log)
     with a pool of 4 packing seeds and 3 replicates at the best point;
  3. the estimate, its 90 % interval and the identified flag are recorded.
--fit names the parameters fitted (default both); one left out is held at its true value,
so that, e.g., `--fit friction` asks whether the friction alone is identified when the
modulus is known.

The trials that share a truth differ only in the packings of the "measured" specimens and
in the noise: the spread of their estimates is the tolerance that the packing scatter
allows, measured directly. DIR/identifiability.json gives, per truth and parameter, the
estimates, their mean and sd, the reported 90 % intervals and how many hold the truth;
DIR/identifiability.csv one row per trial and parameter. Both are rewritten atomically
after every trial; a finished trial (its calibration.json exists) is not run again, so an
interrupted sweep resumes. Progress on stderr; --quiet silences it. Exit status 1 with a
message on a failed run or bad arguments.
"""
import argparse
import json
import math
import os
import random
import statistics
import sys
import time

from calibration_coverage import check_common_args, read_curve, run, write_atomic, write_rows_csv

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)

FIT_PARAMETERS = [
    {"name": "friction", "path": "contact.friction", "min": 0.2, "max": 1.0},
    {"name": "shear_modulus", "path": "material.shear_modulus", "min": 5e7, "max": 6e8, "scale": "log",
     "unit": "Pa"},
]
TRUTH_KEYS = {"friction": ("contact", "friction"), "shear_modulus": ("material", "shear_modulus")}


def fail(msg):
    print(f"calibration_identifiability.py: {msg}", file=sys.stderr)
    sys.exit(1)


def base_case(truth=None, fixed=()):
    with open(os.path.join(ROOT, "data", "cases", "enschede_sand.json")) as f:
        d = json.load(f)
    d["sample"]["preparation"] = {"method": "radius_expansion", "target_solid_fraction": 0.62}
    d["sample"].pop("solid_fraction_guess", None)  # a gravity deposition's; unused when grown
    d["protocol"].update({"settle_friction": 0.5, "settle_rolling_friction": 0.1,
                          "time_step": {"rayleigh_fraction": 0.3}})
    for name in fixed:
        sect, key = TRUTH_KEYS[name]
        d[sect][key] = truth[name]
    return d


def parse_truths(text):
    out = []
    for item in text.split():
        try:
            mu, g = item.split(":")
            t = {"friction": float(mu), "shear_modulus": float(g)}
        except ValueError:
            fail(f"--truths: expected FRICTION:SHEAR_MODULUS_PA items, got {item!r}")
        for p in FIT_PARAMETERS:
            v = t[p["name"]]
            if not (p["min"] < v < p["max"]):
                fail(f"--truths: {p['name']} = {v} must lie inside the fitted bounds ({p['min']}, {p['max']})")
        out.append(t)
    if not out:
        fail("--truths: expected at least one FRICTION:SHEAR_MODULUS_PA item")
    return out


def trial(k, truth, args, loads):
    d = os.path.join(args.out, "trials", f"{k:03d}")
    os.makedirs(d, exist_ok=True)
    cal_out = os.path.join(d, "calibration")
    result = os.path.join(cal_out, "calibration.json")
    cache = os.path.join(args.out, "cache")
    if not os.path.exists(result):
        case = base_case(truth, [p["name"] for p in FIT_PARAMETERS if p["name"] not in args.fit])
        write_atomic(os.path.join(d, "base.json"), json.dumps(case, indent=2))
        tests = []
        for j, load in enumerate(loads):
            meas = json.loads(json.dumps(case))
            for name, (sect, key) in TRUTH_KEYS.items():
                meas[sect][key] = truth[name]
            meas["sample"]["seed"] = 5000 + 100 * k + j
            meas["protocol"]["normal_load"] = load
            name = f"load_{int(round(load))}n"
            write_atomic(os.path.join(d, f"truth_{name}.json"), json.dumps(meas, indent=2))
            sim = os.path.join(d, f"truth_{name}")
            if not os.path.exists(os.path.join(sim, "summary.json")):
                run([args.shearlab, "shear", os.path.join(d, f"truth_{name}.json"), "--out", sim, "--quiet",
                     "--cache", cache], os.path.join(d, f"truth_{name}.log"))
            curve = read_curve(os.path.join(sim, "curve.csv"))
            fmax = max(abs(f) for _, f in curve)
            noise = random.Random(args.seed * 7919 + 31 * k + j)
            lines = ["horizontal_displacement_mm,shear_force_N"]
            lines += [f"{x:.6g},{f + noise.gauss(0.0, args.noise * fmax):.6g}" for x, f in curve]
            write_atomic(os.path.join(d, f"measured_{name}.csv"), "\n".join(lines) + "\n")
            tests.append({"name": name, "file": f"measured_{name}.csv", "format": "csv", "normal_load": load})
        cal = {
            "description": f"identifiability trial {k}: truth friction {truth['friction']:.4g}, shear modulus "
                           f"{truth['shear_modulus']:.4g} Pa, measured packings {5000 + 100 * k}+",
            "base_case": "base.json",
            "tests": tests,
            "preparation": {"zero_force_points": 0, "displacement_origin": False},
            "parameters": [p for p in FIT_PARAMETERS if p["name"] in args.fit],
            "seeds": {"first": 1, "pool": 4},
            "budget": {"points": args.points, "batch": 2, "replicates": 3},
            "stop": {"expected_improvement": 0.01, "patience": 2},
        }
        write_atomic(os.path.join(d, "calibration_definition.json"), json.dumps(cal, indent=2))
        run([args.shearlab, "calibrate", os.path.join(d, "calibration_definition.json"), "--out", cal_out,
             "--jobs", str(args.jobs), "--threads", "1", "--quiet", "--cache", cache],
            os.path.join(d, "calibrate.log"))
    with open(result) as f:
        out = json.load(f)
    params = out.get("parameters")
    if not isinstance(params, list):
        fail(f"{result}: no 'parameters' list")
    rows = []
    for p in params:
        name = p["name"]
        lo, hi = p["interval_90"]
        rows.append({"trial": k, "parameter": name, "truth": truth[name], "estimate": p["value"],
                     "lower_90": lo, "upper_90": hi, "identified": bool(p.get("identified")),
                     "covered": lo <= truth[name] <= hi,
                     "relative_error_pct": 100.0 * (p["value"] - truth[name]) / truth[name],
                     "points_used": out.get("points_used"), "dem_runs": out.get("dem_runs"),
                     "wall_time_s": out.get("wall_time_s"),
                     "nrmse_max": max((t.get("nrmse") or 0.0) for t in out.get("tests", [])) if out.get("tests") else None})
    return rows


def summarise(rows, truths):
    out = []
    for ti, truth in enumerate(truths):
        entry = {"truth": truth, "parameters": {}}
        for name in TRUTH_KEYS:
            r = [x for x in rows if x["parameter"] == name and x["truth_index"] == ti]
            if not r:
                continue
            est = [x["estimate"] for x in r]
            sd = statistics.stdev(est) if len(est) > 1 else None
            entry["parameters"][name] = {
                "trials": len(r), "estimates": est, "mean": statistics.fmean(est),
                "sd_over_measured_packings": sd,
                "sd_relative_pct": (100.0 * sd / truth[name]) if sd is not None else None,
                "mean_error_pct": 100.0 * (statistics.fmean(est) - truth[name]) / truth[name],
                "intervals_90": [[x["lower_90"], x["upper_90"]] for x in r],
                "covered": sum(x["covered"] for x in r), "identified": sum(x["identified"] for x in r),
                "within_2pct": sum(abs(x["relative_error_pct"]) <= 2.0 for x in r)}
        out.append(entry)
    return out


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--out", required=True)
    ap.add_argument("--shearlab", default=os.path.join(ROOT, "build", "shearlab"))
    ap.add_argument("--truths", default="0.4:1.5e8")
    ap.add_argument("--seeds-per-truth", type=int, default=3)
    ap.add_argument("--loads", default="300 600 1000")
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--noise", type=float, default=0.02)
    ap.add_argument("--points", type=int, default=22)
    ap.add_argument("--fit", nargs="+", default=[p["name"] for p in FIT_PARAMETERS],
                    help="the parameters fitted (friction, shear_modulus); the others are held at the truth")
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--quiet", action="store_true")
    args = ap.parse_args()
    truths = parse_truths(args.truths)
    known = [p["name"] for p in FIT_PARAMETERS]
    if any(f not in known for f in args.fit) or len(set(args.fit)) != len(args.fit):
        fail(f"--fit: expected distinct names among {', '.join(known)}, got {' '.join(args.fit)}")
    try:
        loads = [float(v) for v in args.loads.split()]
    except ValueError:
        fail(f"--loads: expected normal loads in N separated by spaces, got {args.loads!r}")
    if not loads or any(not (v > 0 and math.isfinite(v)) for v in loads):
        fail(f"--loads: expected positive normal loads in N, got {args.loads!r}")
    if args.seeds_per_truth < 1:
        fail(f"--seeds-per-truth: expected an integer >= 1, got {args.seeds_per_truth}")
    check_common_args(args, fail)
    os.makedirs(args.out, exist_ok=True)
    rows = []
    start = time.time()
    total = len(truths) * args.seeds_per_truth
    k = 0
    for ti, truth in enumerate(truths):
        for _ in range(args.seeds_per_truth):
            t0 = time.time()
            for r in trial(k, truth, args, loads):
                r["truth_index"] = ti
                rows.append(r)
            write_rows_csv(os.path.join(args.out, "identifiability.csv"), rows)
            write_atomic(os.path.join(args.out, "identifiability.json"),
                         json.dumps({"trials_done": k + 1, "loads_N": loads, "noise": args.noise,
                                     "points": args.points, "truths": summarise(rows, truths)}, indent=2) + "\n")
            k += 1
            if not args.quiet:
                el = time.time() - start
                print(f"[identifiability] trial {k}/{total} done in {time.time() - t0:.0f} s, elapsed {el:.0f} s, "
                      f"ETA {el / k * (total - k):.0f} s", file=sys.stderr)
    print(json.dumps(summarise(rows, truths), indent=2))


if __name__ == "__main__":
    main()
