#!/usr/bin/python3
"""The bond regime map of a grid study over bond radius x strength x stiffness
(data/studies/bond_regime.json; Debian's python3-matplotlib).

usage: scripts/plot_bond_regime.py STUDY_OUT_DIR [--out FIG_DIR] [--table FILE]
           [--x bond_radius] [--rows bond_stiffness] [--cols bond_strength]
           [--alpha 0.05] [--min-ratio 2]

Reads what `shearlab study` wrote (study.json, results.csv, curves/) for a grid
design. A *region* is one (row, column) cell of the map, e.g. one bond
stiffness and one bond strength; in it the X parameter (the bond radius) takes
its levels and every level has its packing seeds. For every region:
  * the one-way ANOVA of the peak force across the X levels, the seeds as
    replicates, with the verdict of study/analysis/sensitivity.hpp
    (significant when p < alpha and the spread of the level means exceeds
    min_ratio times the pooled seed-to-seed standard deviation);
  * the quadratic OLS fit of the peak force against X over all its cases, R^2;
  * how many curves peak (curve_type "peaked"), the mean displacement at the
    peak, and the broken bonds (percent of the bonds installed);
and for every (column, X level) the same ANOVA across the row parameter (is
the bond stiffness significant at that strength and radius), and for every
(row, X level) across the column parameter (the bond strength).

Writes, into FIG_DIR (default STUDY_OUT_DIR/figures):
  bond_regime_peak_vs_x.png   the peak force against X in every region (one
                              point per case, the quadratic, R^2 and p);
  bond_regime_curves.png      the mean shear curve of every X level in every
                              region (smoothed, band = seed range);
  bond_regime_maps.png        heat maps over (column, row) per X level: mean
                              peak force (log colour scale) and percent of
                              bonds broken;
and the tables as Markdown to --table FILE (default: stdout).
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

PROG = "plot_bond_regime.py"


class InputError(Exception):
    pass


# ---------------------------------------------------------------- statistics

def _betacf(a, b, x):
    """Continued fraction of the incomplete beta function (modified Lentz)."""
    tiny = 1e-300
    qab, qap, qam = a + b, a + 1.0, a - 1.0
    c, d = 1.0, 1.0 - qab * x / qap
    d = 1.0 / (d if abs(d) > tiny else tiny)
    h = d
    for m in range(1, 500):
        m2 = 2 * m
        aa = m * (b - m) * x / ((qam + m2) * (a + m2))
        d = 1.0 + aa * d
        d = 1.0 / (d if abs(d) > tiny else tiny)
        c = 1.0 + aa / c
        c = c if abs(c) > tiny else tiny
        h *= d * c
        aa = -(a + m) * (qab + m) * x / ((a + m2) * (qap + m2))
        d = 1.0 + aa * d
        d = 1.0 / (d if abs(d) > tiny else tiny)
        c = 1.0 + aa / c
        c = c if abs(c) > tiny else tiny
        delta = d * c
        h *= delta
        if abs(delta - 1.0) < 1e-15:
            break
    return h


def betainc(a, b, x):
    """Regularized incomplete beta I_x(a, b)."""
    if x <= 0.0:
        return 0.0
    if x >= 1.0:
        return 1.0
    lbt = math.lgamma(a + b) - math.lgamma(a) - math.lgamma(b) + a * math.log(x) + b * math.log(1.0 - x)
    if x < (a + 1.0) / (a + b + 2.0):
        return math.exp(lbt) * _betacf(a, b, x) / a
    return 1.0 - math.exp(lbt) * _betacf(b, a, 1.0 - x) / b


def f_sf(f, d1, d2):
    """P(F(d1, d2) > f)."""
    if f <= 0.0:
        return 1.0
    if math.isinf(f):
        return 0.0
    return betainc(d2 / 2.0, d1 / 2.0, d2 / (d2 + d1 * f))


def anova(groups, alpha, min_ratio):
    """One-way ANOVA of {level: [values]} as study/analysis/sensitivity.hpp
    computes it: dict with level means, ratio, p and verdict."""
    levels = sorted(groups)
    values = [v for lv in levels for v in groups[lv]]
    n, k = len(values), len(levels)
    out = {"levels": k, "n": n, "means": [float(np.mean(groups[lv])) for lv in levels]}
    if k < 2 or n <= k:
        out.update(ratio=float("nan"), p=float("nan"), verdict="undetermined")
        return out
    grand = float(np.mean(values))
    ssw = sum(sum((v - np.mean(groups[lv])) ** 2 for v in groups[lv]) for lv in levels)
    ssb = sum(len(groups[lv]) * (np.mean(groups[lv]) - grand) ** 2 for lv in levels)
    spread = max(out["means"]) - min(out["means"])
    if ssw == 0.0:
        f = math.inf if spread > 0.0 else 0.0
        sd = 0.0
    else:
        sd = math.sqrt(ssw / (n - k))
        f = (ssb / (k - 1)) / (ssw / (n - k))
    p = f_sf(f, k - 1, n - k)
    ratio = spread / sd if sd > 0.0 else (math.inf if spread > 0.0 else 0.0)
    out.update(ratio=ratio, p=p, scatter=sd / abs(grand) if grand else float("nan"),
               change=spread / abs(grand) if grand else float("nan"),
               verdict=("negligible" if not p < alpha else "significant" if ratio > min_ratio else "small"))
    return out


def quadratic_r2(x, y):
    """R^2 of the OLS quadratic of y on x (NaN with fewer than 4 points or 3 distinct x)."""
    x, y = np.asarray(x, float), np.asarray(y, float)
    if len(x) < 4 or len(set(x.tolist())) < 3:
        return float("nan"), None
    coef = np.polyfit(x, y, 2)
    fit = np.polyval(coef, x)
    ss_tot = float(np.sum((y - y.mean()) ** 2))
    r2 = 1.0 - float(np.sum((y - fit) ** 2)) / ss_tot if ss_tot > 0.0 else float("nan")
    return r2, coef


# ---------------------------------------------------------------- input

def read_json(path):
    try:
        with open(path) as f:
            return json.load(f)
    except FileNotFoundError:
        raise InputError(f"{path}: no such file")
    except ValueError as e:
        raise InputError(f"{path}: malformed JSON ({e})")


def read_results(path, columns):
    try:
        with open(path, newline="") as f:
            reader = csv.DictReader(f)
            if reader.fieldnames is None:
                raise InputError(f"{path}: empty file")
            for c in columns:
                if c not in reader.fieldnames:
                    raise InputError(f"{path}: no column {c}")
            rows = list(reader)
    except FileNotFoundError:
        raise InputError(f"{path}: no such file")
    out = []
    for line, r in enumerate(rows, start=2):
        if r["status"] != "ok":
            continue
        for c in columns:
            if c in ("case_id", "status", "curve_type"):
                continue
            try:
                r[c] = float(r[c]) if r[c] != "" else float("nan")
            except ValueError:
                raise InputError(f"{path}:{line}: column {c}: {r[c]!r} is not a number")
        out.append(r)
    if not out:
        raise InputError(f"{path}: no finished case")
    return out


def read_curve(path):
    try:
        with open(path, newline="") as f:
            rows = list(csv.DictReader(f))
    except FileNotFoundError:
        raise InputError(f"{path}: no such file")
    try:
        d = np.array([float(r["shear_displacement_mm"]) for r in rows])
        y = np.array([float(r["shear_force_smoothed_N"]) for r in rows])
    except (KeyError, ValueError, TypeError) as e:
        raise InputError(f"{path}: bad curve ({e})")
    if len(d) < 2:
        raise InputError(f"{path}: no data rows")
    return d, y


# ---------------------------------------------------------------- formatting

def label(param, v):
    name, unit = param["name"], param["unit"]
    if unit == "m":
        return f"{v * 1e3:g} mm"
    if name.endswith("strength") and v >= 1e7:
        return f"{v:.0e} Pa".replace("e+0", "e")
    return f"{v:.3g} {unit}".replace("e+0", "e")


def g(x, digits=2):
    if x is None or (isinstance(x, float) and math.isnan(x)):
        return "–"
    if math.isinf(x):
        return "inf"
    if x != 0.0 and (abs(x) < 1e-2 or abs(x) >= 1e4):
        return f"{x:.{digits - 1}e}"
    return f"{x:.{digits + 1}g}"


# ---------------------------------------------------------------- the map

class Regime:
    def __init__(self, study_dir, xname, rname, cname, alpha, min_ratio):
        self.dir = study_dir
        study = read_json(os.path.join(study_dir, "study.json"))
        if not isinstance(study, dict) or "parameters" not in study:
            raise InputError(f"{os.path.join(study_dir, 'study.json')}: no parameters")
        self.study = study
        params = {p["name"]: p for p in study["parameters"]}
        for n in (xname, rname, cname):
            if n not in params:
                raise InputError(f"{os.path.join(study_dir, 'study.json')}: no parameter {n} "
                                 f"(has {', '.join(params)})")
        self.px, self.pr, self.pc = params[xname], params[rname], params[cname]
        self.cols = {n: params[n]["name"] + (f"_{self.unit_col(params[n])}" if params[n]["unit"] != "-" else "")
                     for n in (xname, rname, cname)}
        need = ["case_id", "status", "seed", "peak_shear_force_N", "displacement_at_peak_mm", "bonds_broken",
                "bonds_total", "curve_type"] + list(self.cols.values())
        self.rows = read_results(os.path.join(study_dir, "results.csv"), need)
        for r in self.rows:
            r["x"], r["r"], r["c"] = (r[self.cols[n]] for n in (xname, rname, cname))
        self.xs = sorted({r["x"] for r in self.rows})
        self.rs = sorted({r["r"] for r in self.rows})
        self.cs = sorted({r["c"] for r in self.rows})
        self.alpha, self.min_ratio = alpha, min_ratio

    @staticmethod
    def unit_col(p):
        # as StudyParameter::column() (study/io/study_definition.cpp) names it
        return p["unit"].replace("/", "_per_").replace("^", "").replace(" ", "").replace("*", "_")

    def cell(self, r, c):
        return [row for row in self.rows if row["r"] == r and row["c"] == c]

    def region_stats(self, r, c):
        rows = self.cell(r, c)
        groups = {}
        for row in rows:
            groups.setdefault(row["x"], []).append(row["peak_shear_force_N"])
        a = anova(groups, self.alpha, self.min_ratio)
        r2, coef = quadratic_r2([row["x"] for row in rows], [row["peak_shear_force_N"] for row in rows])
        broken = [100.0 * row["bonds_broken"] / row["bonds_total"] for row in rows if row["bonds_total"] > 0]
        peaked = [row for row in rows if row["curve_type"] == "peaked"]
        return {"n": len(rows), "anova": a, "r2": r2, "coef": coef,
                "peaked": len(peaked),
                "d_peak": float(np.mean([row["displacement_at_peak_mm"] for row in rows])) if rows else float("nan"),
                "d_peak_peaked": (float(np.mean([row["displacement_at_peak_mm"] for row in peaked]))
                                  if peaked else float("nan")),
                "broken_pct": float(np.mean(broken)) if broken else float("nan"),
                "broken_range": (min(broken), max(broken)) if broken else (float("nan"), float("nan")),
                "peak_mean": float(np.mean([row["peak_shear_force_N"] for row in rows])) if rows else float("nan")}

    def across(self, which, fixed):
        """ANOVA of the peak force across the levels of `which` ("r" or "c"),
        the cases selected by fixed = {"c"|"r"|"x": value}."""
        groups = {}
        for row in self.rows:
            if all(row[k] == v for k, v in fixed.items()):
                groups.setdefault(row[which], []).append(row["peak_shear_force_N"])
        return anova(groups, self.alpha, self.min_ratio)

    # ---------------------------------------------------------- tables
    def tables(self):
        px, pr, pc = self.px, self.pr, self.pc
        lines = [f"Regions: {pc['name']} × {pr['name']}; in each, {px['name']} "
                 f"{', '.join(label(px, v) for v in self.xs)} × seeds. "
                 f"Verdict: significant when p < {self.alpha:g} and ratio > {self.min_ratio:g}.", "",
                 f"| {pc['name']} | {pr['name']} | n | peak force, mean at each {px['name']} (N) "
                 f"| ratio | p (ANOVA) | verdict | quadratic R² | peaked curves "
                 f"| displacement at peak, mean (mm) | bonds broken, mean (range) |",
                 "|---|---|---|---|---|---|---|---|---|---|---|"]
        for c in self.cs:
            for r in self.rs:
                s = self.region_stats(r, c)
                if s["n"] == 0:
                    continue
                a = s["anova"]
                dp = g(s["d_peak"], 2)
                if s["peaked"]:
                    dp += f" (peaked: {g(s['d_peak_peaked'], 2)})"
                lines.append(
                    f"| {label(pc, c)} | {label(pr, r)} | {s['n']} | "
                    f"{' / '.join(f'{m:.0f}' for m in a['means'])} | {g(a['ratio'])} | {g(a['p'])} | "
                    f"{a['verdict']} | {g(s['r2'], 2)} | {s['peaked']}/{s['n']} | {dp} | "
                    f"{s['broken_pct']:.0f} % ({s['broken_range'][0]:.0f}–{s['broken_range'][1]:.0f} %) |")
        for which, other, p_which, p_other, levels, other_levels in (
                ("r", "c", pr, pc, self.rs, self.cs), ("c", "r", pc, pr, self.cs, self.rs)):
            lines += ["", f"Is {p_which['name']} significant? ANOVA of the peak force across "
                          f"{', '.join(label(p_which, v) for v in levels)}, seeds as replicates, per "
                          f"{p_other['name']} and {px['name']}:", "",
                      f"| {p_other['name']} | {px['name']} | peak force, mean at each {p_which['name']} (N) "
                      f"| ratio | p | verdict |",
                      "|---|---|---|---|---|---|"]
            for o in other_levels:
                for x in self.xs + [None]:
                    a = self.across(which, {other: o, "x": x} if x is not None else {other: o})
                    if a["n"] == 0:
                        continue
                    lines.append(f"| {label(p_other, o)} | {label(px, x) if x is not None else 'all, pooled'} | "
                                 f"{' / '.join(f'{m:.0f}' for m in a['means'])} "
                                 f"| {g(a['ratio'])} | {g(a['p'])} | {a['verdict']} |")
        return "\n".join(lines) + "\n"

    # ---------------------------------------------------------- figures
    def grid_axes(self, title):
        nr, nc = len(self.rs), len(self.cs)
        fig, axes = plt.subplots(nr, nc, figsize=(4.2 * nc, 3.2 * nr), sharex=True, squeeze=False)
        fig.suptitle(title, fontsize=11)
        # highest row parameter on top
        return fig, {(r, c): axes[nr - 1 - i][j] for i, r in enumerate(self.rs) for j, c in enumerate(self.cs)}

    def label_panel(self, ax, r, c):
        ax.set_title(f"{self.pc['name']} {label(self.pc, c)}, {self.pr['name']} {label(self.pr, r)}", fontsize=8)
        ax.grid(alpha=0.3)

    def plot_peak_vs_x(self, out_dir):
        fig, axes = self.grid_axes(f"peak shear force (smoothed) against {self.px['name']}; "
                                   f"one point per case, quadratic OLS fit")
        seeds = sorted({row["seed"] for row in self.rows})
        marks = dict(zip(seeds, "os^Dvx+*"))
        xf = 1e3 if self.px["unit"] == "m" else 1.0
        for (r, c), ax in axes.items():
            rows = self.cell(r, c)
            self.label_panel(ax, r, c)
            if not rows:
                continue
            for sd in seeds:
                sel = [row for row in rows if row["seed"] == sd]
                ax.plot([row["x"] * xf for row in sel], [row["peak_shear_force_N"] for row in sel],
                        marks.get(sd, "o"), ms=4, label=f"seed {sd:g}")
            s = self.region_stats(r, c)
            if s["coef"] is not None:
                xx = np.linspace(min(self.xs), max(self.xs), 100)
                ax.plot(xx * xf, np.polyval(s["coef"], xx), "-", color="tab:red", lw=1)
            ax.text(0.03, 0.95, f"R² = {g(s['r2'], 2)}\np = {g(s['anova']['p'])} ({s['anova']['verdict']})",
                    transform=ax.transAxes, va="top", fontsize=7)
        for (r, c), ax in axes.items():
            if r == self.rs[0]:
                ax.set_xlabel(f"{self.px['name']} ({'mm' if self.px['unit'] == 'm' else self.px['unit']})")
            if c == self.cs[0]:
                ax.set_ylabel("peak shear force (N)")
        next(iter(axes.values())).legend(fontsize=7, loc="lower right")
        return self.save(fig, out_dir, "bond_regime_peak_vs_x.png")

    def plot_curves(self, out_dir):
        fig, axes = self.grid_axes(f"shear force (smoothed): mean over the seeds per {self.px['name']}, "
                                   f"band = seed range")
        colours = dict(zip(self.xs, plt.cm.viridis(np.linspace(0.0, 0.85, len(self.xs)))))
        for (r, c), ax in axes.items():
            self.label_panel(ax, r, c)
            for x in self.xs:
                group = [row for row in self.cell(r, c) if row["x"] == x]
                if not group:
                    continue
                data = [read_curve(os.path.join(self.dir, "curves", row["case_id"] + ".csv")) for row in group]
                grid = np.linspace(0.0, min(d[-1] for d, _ in data), 300)
                ys = np.array([np.interp(grid, d, y) for d, y in data])
                ax.plot(grid, ys.mean(axis=0), color=colours[x], lw=1.2,
                        label=f"{self.px['name']} {label(self.px, x)}")
                if len(group) > 1:
                    ax.fill_between(grid, ys.min(axis=0), ys.max(axis=0), color=colours[x], alpha=0.2, lw=0)
        for (r, c), ax in axes.items():
            if r == self.rs[0]:
                ax.set_xlabel("shear displacement (mm)")
            if c == self.cs[0]:
                ax.set_ylabel("shear force (N)")
        next(iter(axes.values())).legend(fontsize=7, loc="lower right")
        return self.save(fig, out_dir, "bond_regime_curves.png")

    def plot_maps(self, out_dir):
        nx = len(self.xs)
        fig, axes = plt.subplots(2, nx, figsize=(4.4 * nx, 7.6), squeeze=False, layout="constrained")
        peak = np.full((nx, len(self.rs), len(self.cs)), np.nan)
        broken = np.full_like(peak, np.nan)
        for k, x in enumerate(self.xs):
            for i, r in enumerate(self.rs):
                for j, c in enumerate(self.cs):
                    sel = [row for row in self.cell(r, c) if row["x"] == x]
                    if sel:
                        peak[k, i, j] = np.mean([row["peak_shear_force_N"] for row in sel])
                        broken[k, i, j] = np.mean([100.0 * row["bonds_broken"] / row["bonds_total"]
                                                   for row in sel if row["bonds_total"] > 0] or [np.nan])
        finite = peak[np.isfinite(peak)]
        vmin, vmax = (float(finite.min()), float(finite.max())) if finite.size else (0.0, 1.0)
        for row, (data, name, cmap, lim) in enumerate(((peak, "mean peak shear force (N)", "viridis", (vmin, vmax)),
                                                       (broken, "bonds broken (% of installed)", "magma",
                                                        (0.0, 100.0)))):
            for k, x in enumerate(self.xs):
                ax = axes[row][k]
                norm = (matplotlib.colors.LogNorm(vmin=lim[0], vmax=lim[1]) if row == 0 and lim[0] > 0
                        else matplotlib.colors.Normalize(vmin=lim[0], vmax=lim[1]))
                im = ax.imshow(data[k], origin="lower", cmap=cmap, norm=norm, aspect="auto")
                for i in range(len(self.rs)):
                    for j in range(len(self.cs)):
                        v = data[k, i, j]
                        if np.isfinite(v):
                            ax.text(j, i, f"{v:.0f}", ha="center", va="center", fontsize=8,
                                    color="white" if norm(v) < 0.5 else "black")
                ax.set_xticks(range(len(self.cs)), [label(self.pc, c) for c in self.cs], fontsize=7)
                ax.set_yticks(range(len(self.rs)), [label(self.pr, r) for r in self.rs], fontsize=7)
                ax.set_xlabel(self.pc["name"], fontsize=8)
                if k == 0:
                    ax.set_ylabel(self.pr["name"], fontsize=8)
                ax.set_title(f"{self.px['name']} {label(self.px, x)}\n{name}", fontsize=8)
            fig.colorbar(im, ax=list(axes[row]), shrink=0.8)
        return self.save(fig, out_dir, "bond_regime_maps.png", tight=False)

    @staticmethod
    def save(fig, out_dir, name, tight=True):
        path = os.path.join(out_dir, name)
        if tight:
            fig.tight_layout()
        fig.savefig(path, dpi=110)
        plt.close(fig)
        return path


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("study_dir")
    ap.add_argument("--out", help="figure directory (default STUDY_DIR/figures)")
    ap.add_argument("--table", help="write the Markdown tables here (default: stdout)")
    ap.add_argument("--x", default="bond_radius")
    ap.add_argument("--rows", default="bond_stiffness")
    ap.add_argument("--cols", default="bond_strength")
    ap.add_argument("--alpha", type=float, default=0.05)
    ap.add_argument("--min-ratio", type=float, default=2.0)
    a = ap.parse_args()
    if not os.path.isdir(a.study_dir):
        sys.exit(f"{PROG}: {a.study_dir}: no such folder")
    try:
        m = Regime(a.study_dir, a.x, a.rows, a.cols, a.alpha, a.min_ratio)
        out_dir = a.out or os.path.join(a.study_dir, "figures")
        os.makedirs(out_dir, exist_ok=True)
        made = [m.plot_peak_vs_x(out_dir), m.plot_curves(out_dir), m.plot_maps(out_dir)]
        text = m.tables()
    except InputError as e:
        sys.exit(f"{PROG}: {e}")
    if a.table:
        with open(a.table, "w") as f:
            f.write(text)
        made.append(a.table)
    else:
        print(text)
    for p in made:
        print(p, file=sys.stderr if not a.table else sys.stdout)


if __name__ == "__main__":
    main()
