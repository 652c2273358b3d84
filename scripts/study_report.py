#!/usr/bin/python3
"""Markdown summary of a finished shearlab study: the sensitivity table and the fits.

usage: scripts/study_report.py STUDY_OUT_DIR [--metrics M1,M2,...]

Reads sensitivity.csv and fits.json (written by `shearlab study`) and prints, on
stdout, a Markdown table per parameter with the change of each metric over the
parameter's range, the seed-to-seed scatter, their ratio, the minimum detectable
effect (power 0.8 at the study's alpha, in % of the metric's mean; "–" in the
tables of older runs, which do not have the column), the ANOVA p-value and the
verdict, then the polynomial fits (coefficients with standard errors, R²)
and the Mohr-Coulomb fit if the study made one.
"""
import argparse
import csv
import json
import os
import sys

DEFAULT_METRICS = ["peak_shear_force_N", "displacement_at_peak_mm", "initial_gradient_N_per_mm",
                   "force_at_10mm_N", "residual_force_N", "final_dilation_mm", "bonds_broken"]


def fmt(x, digits=3):
    if x in ("", None):
        return "–"
    v = float(x)
    if v != v:
        return "–"
    if abs(v) >= 1e4 or (abs(v) < 1e-3 and v != 0.0):
        return f"{v:.{digits - 1}e}"
    return f"{v:.{digits}g}"


def mde(r):
    """The minimum detectable effect as '% of the mean (absolute in the metric's unit)'."""
    pct = r.get("min_detectable_effect_pct", "")
    if pct in ("", None):
        return "–"
    return f"{fmt(pct, 2)} % ({fmt(r.get('min_detectable_effect_metric_unit', ''), 3)})"


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("study_dir")
    ap.add_argument("--metrics", default=",".join(DEFAULT_METRICS))
    a = ap.parse_args()
    metrics = [m for m in a.metrics.split(",") if m]
    try:
        with open(os.path.join(a.study_dir, "sensitivity.csv"), newline="") as f:
            rows = list(csv.DictReader(f))
        with open(os.path.join(a.study_dir, "fits.json")) as f:
            fits = json.load(f)
    except (OSError, ValueError) as e:
        sys.exit(f"study_report.py: {a.study_dir}: not a finished study output directory ({e})")

    # failed cases: their levels are missing from the table, so say which
    failed = []
    try:
        with open(os.path.join(a.study_dir, "results.csv"), newline="") as f:
            failed = [r.get("case_id", "?") for r in csv.DictReader(f) if r.get("status") == "failed"]
    except (OSError, ValueError):
        pass

    params = []
    for r in rows:
        if r["parameter"] not in params:
            params.append(r["parameter"])
    print("| parameter | range | metric | mean at min → max | change over range | seed scatter | ratio | min. detectable effect | p (ANOVA) | verdict |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    for p in params:
        for m in metrics:
            for r in rows:
                if r["parameter"] != p or r["metric"] != m:
                    continue
                unit = r["parameter_unit"] if r["parameter_unit"] != "-" else ""
                rng = f"{fmt(r['parameter_min'])}–{fmt(r['parameter_max'])} {unit}".strip()
                print(f"| {p} | {rng} | {m} | {fmt(r['mean_at_min'])} → {fmt(r['mean_at_max'])} "
                      f"| {fmt(r['relative_change_pct'], 2)} % | {fmt(r['seed_scatter_pct'], 2)} % "
                      f"| {fmt(r['effect_to_scatter_ratio'], 2)} | {mde(r)} "
                      f"| {fmt(r['p_value'], 2)} | {r['verdict']} |")
    print()
    print("| fit | degree | n | coefficients c0, c1, … (± standard error) | R² |")
    print("|---|---|---|---|---|")
    for e in fits.get("fits", []):
        f = e.get("fit")
        if not f:
            print(f"| {e['metric']} vs {e['parameter']} | {e['degree']} | {len(e['x'])} | skipped: {e.get('skipped', '')} | – |")
            continue
        coef = ", ".join(f"{fmt(c, 4)} ± {fmt(s, 2)}" for c, s in zip(f["coefficients"], f["standard_errors"]))
        print(f"| {e['metric']} vs {e['parameter']} ({e['parameter_unit']}) | {e['degree']} | {f['n']} | {coef} "
              f"| {fmt(f['r2'], 3)} |")
    if failed:
        print()
        print(f"Failed cases ({len(failed)}, not in the table above; `results.csv` has each error): "
              + ", ".join(failed) + ".")
    warnings = [e["warning"] for e in fits.get("fits", []) if e.get("warning")]
    if warnings:
        print()
        for w in warnings:
            print(f"Warning: {w}.")
    mc = fits.get("mohr_coulomb")
    if mc and mc.get("fit"):
        f = mc["fit"]
        print()
        print(f"Mohr-Coulomb ({f['n']} cases): cohesion {f['cohesion_Pa'] / 1e3:.2f} ± {f['cohesion_se_Pa'] / 1e3:.2f} kPa, "
              f"friction angle {f['friction_angle_deg']:.1f} ± {f['friction_angle_se_deg']:.1f}°, R² = {f['r2']:.3f}")


if __name__ == "__main__":
    main()
