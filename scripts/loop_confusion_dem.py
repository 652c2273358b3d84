#!/usr/bin/env python3
"""The closing loop on DEM-made "measured" curves: a confusion matrix.

Each case: shearlab shears the tiny Enschede sample (about 150 spheres, the
sample of tests/slow/tiny_enschede.hpp) at a random friction with a packing
seed the fit never uses; one hidden effect is applied to that curve here, by
this script's own implementation of the effect (not shearlab's), with a
parameter drawn 50-100 % of the way from its neutral value to a bound;
measurement noise is added. `shearlab explain` then calibrates the friction on
the curve (pool seeds 1-3) and tries every apparatus candidate. The residual
it sees is the hidden effect plus the seed scatter of one packing against the
mean of three, plus the noise: the situation of a real test.

    scripts/loop_confusion_dem.py --shearlab build/shearlab --out OUT [--per-kind 3] [--replicates 3] [--kinds ...]
                                  [--dem-candidates ...] [--radius-scale S] [--loads N ...] [--share K/N]
                                  [--only KIND ...] [--vertical-noise SD --dilation-weight W]

--sample enschede uses the Enschede-size sample of scripts/calibration_identifiability.py
instead (about 1,125 spheres of 1.8-2.7 mm grown to a solid fraction of 0.62, the time
step at 0.3 of the Rayleigh step; about 5 s a run): --radius-scale does not apply to it.

--loads N ... makes one "measured" test per normal load (N, default 300), each on a
packing seed of its own, with the same hidden effect and parameter in every test (an
apparatus acts alike on every test it records), the noise scaled to each test's peak.
With three loads or more the loop's cross-validation across the loads takes part.

A re-simulated kind (lid_tilt, wall_friction) makes the "measured" curve with
that case key set instead; --dem-candidates adds re-simulated candidates to the
loop (each refitted with the friction by DEM runs of its own).

--vertical-noise SD (mm) also writes the vertical displacement of every record (the
displacement maps and the logger act on it as on the force, the force-only effects leave
it) with that noise, and the calibration fits it with the objective weight
--dilation-weight W (default 1). --only KIND ... runs only those of the kinds, each with
the seeds of its place in --kinds, so a sweep can be repeated on a subset.

--radius-scale S multiplies the spheres' radii (and the time step, so that its
fraction of the Rayleigh step stays) by S: S = 0.7 gives about 1 / 0.7^3 = 2.9 times
as many spheres, and less scatter between packings.

Resumable: a case with a report.json is read, not rerun. Writes OUT/confusion.csv
(one row per case) and prints the matrix. A benchmark, not a test (about a
minute a case on one core).
"""
import argparse
import csv
import json
import math
import os
import random
import subprocess
import sys

from calibration_identifiability import base_case as enschede_size_case
from tiny_enschede import tiny_enschede_case

APPARATUS = ["load_train_compliance", "load_cell_offset", "load_cell_gain", "seating_slack",
             "displacement_offset", "area_correction", "logger_lag", "load_cell_drift", "apparatus_friction"]
# name: (parameter, neutral, low bound, high bound); bounds as in the catalogue
PARAMS = {
    "load_train_compliance": ("compliance", 0.0, 0.0, 1e-6),
    "load_cell_offset": ("offset", 0.0, -30.0, 30.0),
    "load_cell_gain": ("gain", 1.0, 0.8, 1.25),
    "seating_slack": ("slack", 0.0, 0.0, 0.5e-3),
    "displacement_offset": ("offset", 0.0, -0.3e-3, 0.3e-3),
    "area_correction": ("lambda", 0.0, -1.0, 1.0),
    "logger_lag": ("lag_length", 0.0, 0.0, 0.2e-3),
    "load_cell_drift": ("rate", 0.0, -5e3, 5e3),
    # and its mobilisation length, drawn uniform in 0-0.05 mm (MOBILISATION)
    "apparatus_friction": ("coefficient", 0.0, 0.0, 0.1),
}
MOBILISATION = (0.0, 0.05e-3)  # m, the catalogue's bounds
# outside the catalogue: a ripple of 5 % of the peak at 0.5 mm, a step of 10 % of
# the peak at 2.5 mm, and a displacement transducer whose calibration factor is
# 15 % high (x' = 1.15 x)
OUTSIDE = ["ripple", "step", "transducer_gain"]
# the kinds in the order of the first sweeps, so that their cases keep their seeds
KINDS = ["none"] + APPARATUS[:7] + OUTSIDE[:2] + ["load_cell_drift", "transducer_gain", "apparatus_friction"]
# re-simulated effects: the "measured" curve is shearlab's run with the case key
# set (name: (case key, parameter, neutral, low bound, high bound))
DEM = {
    "lid_tilt": ("box.lid_tilt", "freedom", 0.0, 0.0, 1.0),
    "wall_friction": ("wall_contact.friction", "wall_friction", 0.3, 0.0, 1.0),
}
WIDTH = 0.06  # m, the square box
LOAD = 300.0  # N


def draw(rng, kind):
    """A parameter 50-100 % of the way from neutral to one bound."""
    name, neutral, lo, hi = PARAMS[kind] if kind in PARAMS else DEM[kind][1:]
    bounds = [b for b in (lo, hi) if b != neutral]
    b = rng.choice(bounds)
    return neutral + rng.uniform(0.5, 1.0) * (b - neutral)


def interp(xs, ys, x):
    if x <= xs[0]:
        return ys[0]
    if x >= xs[-1]:
        return ys[-1]
    lo, hi = 0, len(xs) - 1
    while hi - lo > 1:
        m = (lo + hi) // 2
        if xs[m] <= x:
            lo = m
        else:
            hi = m
    t = (x - xs[lo]) / (xs[hi] - xs[lo])
    return ys[lo] + t * (ys[hi] - ys[lo])


DISPLACEMENT_MAPS = ("load_train_compliance", "seating_slack", "displacement_offset")


def first_order(x, y, length):
    """The logger's first-order filter along the record (filter length in m)."""
    out = [y[0]]
    for i in range(1, len(y)):
        a = 1.0 - math.exp(-(x[i] - x[i - 1]) / length)
        out.append(out[-1] + a * (y[i] - out[-1]))
    return out


def remap(kind, value, x, f, y):
    """Channel y of a displacement map: the true point i recorded at x'_i, read back on
    the true grid (the record cannot go back; before the first recorded point of a slack
    the channel holds its first value)."""
    if kind == "load_train_compliance":
        xr = [xi + value * fi for xi, fi in zip(x, f)]
    else:
        xr = [xi + value for xi in x]
    keep_x, keep_y = [], []
    for xi, yi in zip(xr, y):
        if not keep_x or xi > keep_x[-1]:
            keep_x.append(xi)
            keep_y.append(yi)
    return [y[0] if (kind == "seating_slack" and xi < keep_x[0]) else interp(keep_x, keep_y, xi) for xi in x]


def stretched(x, y, k=1.15):
    """Channel y recorded by a displacement transducer whose factor is k too high."""
    xr = [k * xi for xi in x]
    return [interp(xr, y, xi) for xi in x]


def apply_hidden(kind, value, x, f, load=None, mobilisation=None):
    """The record an instrument with this effect writes of the true curve (x m, f N),
    read back on the true curve's own displacement points (load: the normal load, N;
    mobilisation: the apparatus friction's length, m)."""
    if kind == "apparatus_friction":
        return [fi + (value * load * (1.0 - math.exp(-(xi - x[0]) / mobilisation)) if mobilisation > 0.0
                      else (value * load if i > 0 else 0.0)) for i, (xi, fi) in enumerate(zip(x, f))]
    if kind == "load_cell_offset":
        return [fi + value for fi in f]
    if kind == "load_cell_gain":
        return [fi * value for fi in f]
    if kind == "area_correction":
        return [fi * WIDTH / (WIDTH - value * xi) for xi, fi in zip(x, f)]
    if kind == "load_cell_drift":
        return [fi + value * xi for xi, fi in zip(x, f)]
    if kind == "logger_lag":
        return first_order(x, f, value)
    if kind in DISPLACEMENT_MAPS:
        return remap(kind, value, x, f, f)
    raise ValueError(kind)


def apply_hidden_vertical(kind, value, x, f, v):
    """The vertical channel of the same record: the displacement maps move it with the
    force (the transducers share the carriage), the logger filters it, the force-only
    effects leave it."""
    if kind == "logger_lag":
        return first_order(x, v, value)
    if kind == "transducer_gain":
        return stretched(x, v)
    if kind in DISPLACEMENT_MAPS:
        return remap(kind, value, x, f, v)
    return list(v)


def apply_outside(kind, x, f, peak):
    if kind == "ripple":
        return [fi + 0.05 * peak * math.sin(2 * math.pi * xi / 0.5e-3) for xi, fi in zip(x, f)]
    if kind == "step":
        return [fi + (0.1 * peak if xi >= 2.5e-3 else 0.0) for xi, fi in zip(x, f)]
    if kind == "transducer_gain":
        return stretched(x, f)
    raise ValueError(kind)


def run(cmd, log):
    with open(log, "w") as lf:
        r = subprocess.run(cmd, stdout=lf, stderr=subprocess.STDOUT)
    if r.returncode != 0:
        sys.exit(f"failed ({r.returncode}): {' '.join(cmd)}; see {log}")


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--shearlab", required=True)
    ap.add_argument("--out", required=True)
    ap.add_argument("--per-kind", type=int, default=3)
    ap.add_argument("--kinds", nargs="*", default=KINDS,
                    help="hidden effects: none, the apparatus ones, " + ", ".join(OUTSIDE) + ", or the re-simulated "
                         + ", ".join(DEM))
    ap.add_argument("--dem-candidates", nargs="*", default=[],
                    help="re-simulated candidates the loop tries besides the apparatus ones (" + ", ".join(DEM) + ")")
    ap.add_argument("--noise", type=float, default=0.02, help="measurement noise sd, fraction of the peak")
    ap.add_argument("--seed", type=int, default=2026)
    ap.add_argument("--replicates", type=int, default=3, help="seed replicates at the calibration's best point")
    ap.add_argument("--radius-scale", type=float, default=1.0,
                    help="factor on the sphere radii and the time step (more spheres below 1)")
    ap.add_argument("--sample", choices=["tiny", "enschede"], default="tiny",
                    help="the tiny sample (default) or the Enschede-size one")
    ap.add_argument("--loads", nargs="*", type=float, default=[LOAD],
                    help="normal loads in N, one measured test each (default 300)")
    ap.add_argument("--share", default="",
                    help="K/N: run only the cases k with k mod N = K - 1 (N processes side by side on one OUT; "
                         "a last run without --share collects them all)")
    ap.add_argument("--only", nargs="*", default=None,
                    help="run only these of the kinds (each keeps the seeds of its place in --kinds)")
    ap.add_argument("--vertical-noise", type=float, default=None,
                    help="also write the vertical displacement, with this noise sd in mm, and fit it "
                         "(objective weight --dilation-weight)")
    ap.add_argument("--dilation-weight", type=float, default=1.0)
    a = ap.parse_args()
    share_k, share_n = 1, 1
    if a.share:
        try:
            share_k, share_n = (int(v) for v in a.share.split("/"))
        except ValueError:
            sys.exit(f"--share: expected K/N with whole numbers 1 <= K <= N, got {a.share!r}")
        if not (1 <= share_k <= share_n):
            sys.exit(f"--share: expected K/N with 1 <= K <= N, got {a.share!r}")
    for k in a.kinds:
        if k not in ["none"] + APPARATUS + OUTSIDE + list(DEM):
            sys.exit(f"--kinds: unknown kind {k!r}")
    for k in a.dem_candidates:
        if k not in DEM:
            sys.exit(f"--dem-candidates: unknown candidate {k!r}; known: {', '.join(DEM)}")
    if not a.loads or any(not (v > 0.0 and math.isfinite(v)) for v in a.loads) or len(set(a.loads)) != len(a.loads):
        sys.exit(f"--loads: expected distinct positive normal loads in N, got {a.loads}")
    if not (0.3 <= a.radius_scale <= 1.5):
        sys.exit(f"--radius-scale: expected a factor in [0.3, 1.5], got {a.radius_scale}")
    os.makedirs(a.out, exist_ok=True)
    case_path = os.path.join(a.out, f"{a.sample}.json")
    if a.sample == "enschede":
        if a.radius_scale != 1.0:
            sys.exit("--radius-scale applies to the tiny sample only")
        case = enschede_size_case()
        case["protocol"]["normal_load"] = LOAD
    else:
        case = tiny_enschede_case(0.005, 1.5e-5 * a.radius_scale, LOAD, settle_rayleigh_fraction=0.0)
        for k in ("min", "max"):
            case["sample"]["radius"][k] *= a.radius_scale
    with open(case_path, "w") as f:
        json.dump(case, f, indent=1)
    cache = os.path.join(a.out, "cache")
    rows = []
    for ki, kind in enumerate(a.kinds):
        if a.only is not None and kind not in a.only:
            continue
        for j in range(a.per_kind):
            if (ki * a.per_kind + j) % share_n != share_k - 1:
                continue
            rng = random.Random(a.seed * 1000 + ki * 100 + j)
            friction = rng.uniform(0.4, 0.8)
            seed = 500 + 10 * ki + j  # the fit's pool uses seeds 1-3
            d = os.path.join(a.out, f"{kind}_{j}")
            os.makedirs(d, exist_ok=True)
            value = draw(rng, kind) if kind in PARAMS or kind in DEM else None
            mobilisation = rng.uniform(*MOBILISATION) if kind == "apparatus_friction" else None
            report = os.path.join(d, "out", "report.json")
            if not os.path.exists(report):
                tests = []
                for li, load in enumerate(a.loads):
                    one = len(a.loads) == 1
                    tag = "" if one else f"_{int(round(load))}n"
                    truth = os.path.join(d, "truth" + tag)
                    tseed = seed if one else seed + 1000 * li
                    if not os.path.exists(os.path.join(truth, "curve.csv")):
                        run([a.shearlab, "shear", case_path, "--out", truth, "--threads", "1",
                             "--quiet", "--cache", cache, "--set", f"contact.friction={friction}",
                             "--set", f"sample.seed={tseed}", "--set", f"protocol.normal_load={load}"]
                            + (["--set", f"{DEM[kind][0]}={value}"] if kind in DEM else []),
                            os.path.join(d, f"truth{tag}.log"))
                    with open(os.path.join(truth, "curve.csv")) as f:
                        cur = list(csv.DictReader(f))
                    x = [float(r["shear_displacement_mm"]) * 1e-3 for r in cur]
                    fo = [float(r["shear_force_N"]) for r in cur]
                    peak = max(fo)
                    if kind in PARAMS:
                        fr = apply_hidden(kind, value, x, fo, load, mobilisation)
                    elif kind in OUTSIDE:
                        fr = apply_outside(kind, x, fo, peak)
                    else:
                        fr = fo
                    nrng = random.Random(a.seed + 7919 * (ki * 100 + j) + 104729 * li)
                    meas = os.path.join(d, f"measured{tag}.csv")
                    vert = a.vertical_noise is not None
                    vrng = random.Random(a.seed + 7919 * (ki * 100 + j) + 104729 * li + 1)  # the force's noise unchanged
                    if vert:
                        vo = [float(r["vertical_displacement_mm"]) * 1e-3 for r in cur]
                        vr = apply_hidden_vertical(kind, value, x, fo, vo)
                    with open(meas, "w") as f:
                        f.write("horizontal_displacement_mm,shear_force_N" + (",vertical_displacement_mm" if vert else "") + "\n")
                        for i, (xi, fi) in enumerate(zip(x, fr)):
                            line = f"{xi * 1e3:.6f},{fi + nrng.gauss(0.0, a.noise * peak):.6f}"
                            if vert:
                                line += f",{vr[i] * 1e3 + vrng.gauss(0.0, a.vertical_noise):.6f}"
                            f.write(line + "\n")
                    test = {"name": "synthetic" if one else f"synthetic{tag}",
                            "file": os.path.abspath(meas), "format": "csv", "normal_load": load}
                    if vert:
                        test["columns"] = {"vertical_displacement": "vertical_displacement_mm"}
                    tests.append(test)
                loop = {
                    "description": f"loop confusion case {kind} {j}",
                    "base_case": os.path.abspath(case_path),
                    "tests": tests,
                    "preparation": {"zero_force_points": 0, "displacement_origin": False},
                    "parameters": [{"name": "friction", "path": "contact.friction", "min": 0.3, "max": 0.9}],
                    "seeds": {"first": 1, "pool": max(3, a.replicates)},
                    "budget": {"points": 11 + a.replicates, "batch": 2, "replicates": a.replicates},
                    **({"objective": {"dilation": a.dilation_weight}} if a.vertical_noise is not None else {}),
                    "effects": APPARATUS + a.dem_candidates,
                }
                if a.dem_candidates:
                    loop["dem_refit"] = {"batch": 2, "replicates": a.replicates}
                with open(os.path.join(d, "loop.json"), "w") as f:
                    json.dump(loop, f, indent=1)
                run([a.shearlab, "explain", os.path.join(d, "loop.json"), "--out", os.path.join(d, "out"),
                     "--cache", cache, "--jobs", "1", "--threads", "1", "--quiet"], os.path.join(d, "explain.log"))
            with open(report) as f:
                rep = json.load(f)
            got = rep.get("effect")
            est, se = None, None
            if (kind in PARAMS or kind in DEM) and got == kind:
                p = rep["effect_parameters"]
                k = next((n for n in p if n.endswith(PARAMS[kind][0] if kind in PARAMS else DEM[kind][1])), None)
                if k:
                    est, se = p[k]["value"], p[k]["stderr"]
            rows.append({
                "kind": kind, "case": j, "friction_true": friction, "packing_seed": seed,
                "hidden_value": value, "decision": rep["decision"], "effect": got,
                "estimate": est, "stderr": se,
                "within_2se": (abs(est - value) <= 2 * se) if est is not None and se else None,
                "nrmse_before": rep["error_before"]["nrmse"], "nrmse_after": rep["error_after"]["nrmse"],
                "runs_z": rep.get("residual_structure", {}).get("pooled", {}).get("runs_z"),
                "variance_ratio": rep.get("residual_structure", {}).get("pooled", {}).get("variance_ratio"),
            })
            print(f"{kind:24s} {j}: {rep['decision']:12s} {str(got):28s} "
                  f"nrmse {rep['error_before']['nrmse']:.4f} -> {rep['error_after']['nrmse']:.4f}", flush=True)
    with open(os.path.join(a.out, "confusion.csv"), "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(rows[0].keys()))
        w.writeheader()
        w.writerows(rows)
    right = 0
    for r in rows:
        if r["kind"] in PARAMS or r["kind"] in DEM:
            right += r["effect"] == r["kind"]
        elif r["kind"] == "none":
            right += r["decision"] == "none"
        else:
            right += r["decision"] != "effect"
    print(f"right {right}/{len(rows)}")


if __name__ == "__main__":
    main()
