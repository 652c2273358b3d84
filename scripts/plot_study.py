#!/usr/bin/python3
"""Figures of a finished shearlab study (Debian's python3-matplotlib).

usage: scripts/plot_study.py STUDY_OUT_DIR [--out FIG_DIR] [--raw]

Reads what `shearlab study` wrote (study.json, results.csv, curves/, fits.json)
and draws, as PNG files in FIG_DIR (default STUDY_OUT_DIR/figures):
  curves_<parameter>.png  shear force against shear displacement for each value
                          of the parameter: the mean over the packing seeds
                          (smoothed curves; --raw for the raw ones) and the band
                          between the lowest and highest seed;
  <metric>_vs_<parameter>.png  every fitted metric (fits.json) against its
                          parameter: one point per case, the fitted polynomial
                          and its R^2;
  mohr_coulomb.png        peak shear stress against normal stress with the
                          fitted line, cohesion and friction angle (if fitted).
One-at-a-time studies draw each sweep's own cases; grid and Latin hypercube
studies group the cases by the parameter's value (curves) or use all (fits).
"""
import argparse
import csv
import json
import math
import os
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

# display units: (column suffix in the study, label unit, factor from SI)
DISPLAY = {"m": ("mm", 1e3), "Pa": ("MPa", 1e-6), "N_per_m3": ("MPa/m", 1e-6), "N": ("N", 1.0)}


def display(param):
    """Label unit and SI factor for a parameter of study.json."""
    unit = param["unit"]
    key = unit.replace("/", "_per_").replace("^", "")
    if param["name"] == "shear_modulus" or key == "Pa":
        return "MPa", 1e-6
    if key in DISPLAY:
        return DISPLAY[key]
    return ("" if unit == "-" else unit), 1.0


def read_curve(path, raw):
    with open(path, newline="") as f:
        rows = list(csv.DictReader(f))
    d = np.array([float(r["shear_displacement_mm"]) for r in rows])
    col = "shear_force_N" if raw else "shear_force_smoothed_N"
    y = np.array([float(r[col]) for r in rows])
    return d, y


def read_results(path):
    with open(path, newline="") as f:
        return {r["case_id"]: r for r in csv.DictReader(f)}


def plot_curves(study, param, index, results, curves_dir, out_dir, raw):
    cases = [c for c in study["cases"] if results.get(c["id"], {}).get("status") == "ok"]
    if study["design"] == "one_at_a_time":
        cases = [c for c in cases if param["name"] in c["sweeps"]]
    levels = sorted({c["values"][index] for c in cases})
    if study["design"] == "latin_hypercube" or not levels:
        return None
    unit, factor = display(param)
    fig, ax = plt.subplots(figsize=(7, 4.5))
    colours = plt.cm.viridis(np.linspace(0.0, 0.9, len(levels)))
    for colour, level in zip(colours, levels):
        group = [c for c in cases if c["values"][index] == level]
        data = [read_curve(os.path.join(curves_dir, c["id"] + ".csv"), raw) for c in group]
        d_max = min(d[-1] for d, _ in data)
        grid = np.linspace(0.0, d_max, 400)
        ys = np.array([np.interp(grid, d, y) for d, y in data])
        label = f"{level * factor:g} {unit}".strip() + (f" (n={len(group)})" if len(group) > 1 else "")
        ax.plot(grid, ys.mean(axis=0), color=colour, label=label)
        if len(group) > 1:
            ax.fill_between(grid, ys.min(axis=0), ys.max(axis=0), color=colour, alpha=0.2, linewidth=0)
    ax.set_xlabel("shear displacement (mm)")
    ax.set_ylabel("shear force (N)" + (" raw" if raw else ", smoothed"))
    band = "seed range" if study["design"] == "one_at_a_time" else "range over the other parameters and seeds"
    ax.set_title(f"{param['name']}: mean, band = {band}", fontsize=10)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    path = os.path.join(out_dir, f"curves_{param['name']}.png")
    fig.tight_layout()
    fig.savefig(path, dpi=130)
    plt.close(fig)
    return path


def plot_fit(fit, param, out_dir):
    x = np.array(fit["x"], dtype=float)
    y = np.array(fit["y"], dtype=float)
    if len(x) == 0:
        return None
    unit, factor = display(param)
    fig, ax = plt.subplots(figsize=(6, 4.5))
    seeds = fit.get("seed", [None] * len(x))
    for s in sorted(set(seeds), key=lambda v: (v is None, v)):
        sel = np.array([t == s for t in seeds])
        ax.plot(x[sel] * factor, y[sel], "o", label="cases" if s is None else f"seed {s}")
    f = fit.get("fit")
    if f:
        coef = f["coefficients"] if "coefficients" in f else f["coef"]
        xs = np.linspace(x.min(), x.max(), 200)
        ys = sum(c * xs**k for k, c in enumerate(coef))
        ax.plot(xs * factor, ys, "-", color="tab:red",
                label=f"degree {fit['degree']} OLS fit, R² = {f['r2']:.3f}")
    ax.set_xlabel(f"{param['name']} ({unit})" if unit else param["name"])
    ax.set_ylabel(fit["metric"])
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    path = os.path.join(out_dir, f"{fit['metric']}_vs_{param['name']}.png")
    fig.tight_layout()
    fig.savefig(path, dpi=130)
    plt.close(fig)
    return path


def plot_mohr_coulomb(mc, out_dir):
    sn = np.array(mc["normal_stress_Pa"], dtype=float) * 1e-3
    tau = np.array(mc["peak_shear_stress_Pa"], dtype=float) * 1e-3
    f = mc.get("fit")
    if len(sn) == 0:
        return None
    fig, ax = plt.subplots(figsize=(6, 4.5))
    ax.plot(sn, tau, "o", label="cases (all seeds)")
    if f:
        xs = np.linspace(0.0, sn.max() * 1.05, 100)
        c = f["cohesion_Pa"] * 1e-3
        phi = f["friction_angle_deg"]
        ax.plot(xs, c + xs * math.tan(math.radians(phi)), "-", color="tab:red",
                label=(f"c = {c:.2f} ± {f['cohesion_se_Pa'] * 1e-3:.2f} kPa, "
                       f"φ = {phi:.1f} ± {f['friction_angle_se_deg']:.1f}°, R² = {f['r2']:.3f}"))
    ax.set_xlabel("normal stress (kPa)")
    ax.set_ylabel("peak shear stress (kPa)")
    ax.set_xlim(left=0.0)
    ax.set_ylim(bottom=0.0)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    path = os.path.join(out_dir, "mohr_coulomb.png")
    fig.tight_layout()
    fig.savefig(path, dpi=130)
    plt.close(fig)
    return path


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("study_dir")
    ap.add_argument("--out", help="figure directory (default STUDY_DIR/figures)")
    ap.add_argument("--raw", action="store_true", help="plot the raw curves instead of the smoothed ones")
    a = ap.parse_args()
    try:
        with open(os.path.join(a.study_dir, "study.json")) as f:
            study = json.load(f)
        results = read_results(os.path.join(a.study_dir, "results.csv"))
        with open(os.path.join(a.study_dir, "fits.json")) as f:
            fits = json.load(f)
    except (OSError, ValueError) as e:
        sys.exit(f"plot_study.py: {a.study_dir}: not a finished study output directory ({e})")
    out_dir = a.out or os.path.join(a.study_dir, "figures")
    os.makedirs(out_dir, exist_ok=True)
    params = {p["name"]: (i, p) for i, p in enumerate(study["parameters"])}
    made = []
    for name, (i, p) in params.items():
        made.append(plot_curves(study, p, i, results, os.path.join(a.study_dir, "curves"), out_dir, a.raw))
    for fit in fits.get("fits", []):
        made.append(plot_fit(fit, params[fit["parameter"]][1], out_dir))
    if "mohr_coulomb" in fits:
        made.append(plot_mohr_coulomb(fits["mohr_coulomb"], out_dir))
    for m in made:
        if m:
            print(m)


if __name__ == "__main__":
    main()
