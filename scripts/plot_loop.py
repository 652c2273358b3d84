#!/usr/bin/env python3
"""Figures of a finished `shearlab explain` run (Debian's python3-matplotlib).

usage: scripts/plot_loop.py DIR [--out-dir FIGDIR]

Reads DIR/report.json and DIR/curves.csv and draws, as PNG files in FIGDIR
(default DIR):
  loop_curves.png    per test: the measured shear force, the calibrated model
                     (before) and the model with the decided effect (after);
                     the title has the decision and the pooled NRMSE before and
                     after; with a vertical channel in the record, a second row
                     of the vertical displacement (measured, before, after);
  loop_residual.png  per test: the residual measured - model before and after
                     (the abrupt drops the residual analysis found shaded)
                     against displacement (top), and the amplitude spectrum of
                     each residual against wavenumber, 1/mm (bottom: periodic
                     content shows as a peak; the spectrum of the residual
                     before is what the residual analysis reads).

A missing or malformed input exits with status 1 and a message naming the file.
"""
import argparse
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from plot_shear import InputError, arrays, plotting, read_csv, read_json  # noqa: E402

PROG = "plot_loop.py"
VERTICAL_COLUMNS = ("measured_vertical_displacement_mm", "model_before_vertical_displacement_mm",
                    "model_after_vertical_displacement_mm")
CURVE_COLUMNS = ["test", "shear_displacement_mm", "measured_shear_force_N", "model_before_shear_force_N",
                 "model_after_shear_force_N", "residual_before_N", "residual_after_N"]
DECISIONS = ("effect", "none", "unexplained")


def read_report(path):
    r = read_json(path)
    decision = r.get("decision")
    if decision not in DECISIONS:
        raise InputError(f"{path}: 'decision' is {decision!r}, not one of {', '.join(DECISIONS)}")
    for key in ("error_before", "error_after"):
        e = r.get(key)
        if not isinstance(e, dict) or not isinstance(e.get("nrmse"), (int, float)) or isinstance(e.get("nrmse"), bool):
            raise InputError(f"{path}: no number {key}.nrmse")
    effect = r.get("effect")
    if effect is not None and not isinstance(effect, str):
        raise InputError(f"{path}: 'effect' is {effect!r}, not a name or null")
    return r


def tests_of(c, path):
    """{test: (indices in file order)}, each test's displacement increasing."""
    np = sys.modules["numpy"]
    names = list(dict.fromkeys(c["test"]))
    out = {}
    for n in names:
        idx = np.array([i for i, t in enumerate(c["test"]) if t == n])
        x = c["shear_displacement_mm"][idx]
        if len(idx) < 2 or not np.all(np.diff(x) > 0):
            raise InputError(f"{path}: test {n!r}: the displacement must increase over at least 2 rows")
        out[n] = idx
    return out


def amplitude_spectrum(x_mm, r):
    """(wavenumber 1/mm, amplitude N) of a residual on a uniform grid, mean removed."""
    np = sys.modules["numpy"]
    h = float(np.mean(np.diff(x_mm)))
    a = np.abs(np.fft.rfft(r - np.mean(r))) * 2.0 / len(r)
    k = np.fft.rfftfreq(len(r), d=h)
    return k[1:], a[1:]


def make(a):
    report_path = os.path.join(a.dir, "report.json")
    curves_path = os.path.join(a.dir, "curves.csv")
    if not os.path.isdir(a.dir):
        raise InputError(f"{a.dir}: no such folder")
    report = read_report(report_path)
    raw = read_csv(curves_path, CURVE_COLUMNS, optional=VERTICAL_COLUMNS, blank_is_nan=VERTICAL_COLUMNS,
                   text=("test",))
    global np, plt
    np, plt = plotting()
    c = arrays(raw, text=("test",))
    groups = tests_of(c, curves_path)
    figdir = a.out_dir or a.dir
    os.makedirs(figdir, exist_ok=True)
    n = len(groups)
    title = f"decision: {report['decision']}"
    if report.get("effect"):
        title += f" ({report['effect']})"
    title += (f"; pooled NRMSE {100 * report['error_before']['nrmse']:.3g} % before, "
              f"{100 * report['error_after']['nrmse']:.3g} % after")

    # a second row for the vertical displacement when the record has one
    vertical = all(k in c for k in VERTICAL_COLUMNS) and bool(np.any(np.isfinite(c[VERTICAL_COLUMNS[0]])))
    rows = 2 if vertical else 1
    fig, axs = plt.subplots(rows, n, figsize=(4.6 * n + 1, 4.2 * rows), squeeze=False)
    if vertical:
        for ax, (name, idx) in zip(axs[1], groups.items()):
            x = c["shear_displacement_mm"][idx]
            for col, colour, style, label in ((VERTICAL_COLUMNS[0], "black", "-", "measured"),
                                              (VERTICAL_COLUMNS[1], "tab:blue", "-", "model before"),
                                              (VERTICAL_COLUMNS[2], "tab:red", "--", "model after")):
                ax.plot(x, c[col][idx], color=colour, linewidth=1.2, linestyle=style, label=label)
            ax.set_xlabel("shear displacement (mm)")
            ax.set_ylabel("vertical displacement (mm)")
            ax.grid(alpha=0.3)
            ax.legend(fontsize=8)
    for ax, (name, idx) in zip(axs[0], groups.items()):
        x = c["shear_displacement_mm"][idx]
        ax.plot(x, c["measured_shear_force_N"][idx], color="black", linewidth=1.2, label="measured")
        ax.plot(x, c["model_before_shear_force_N"][idx], color="tab:blue", linewidth=1.4, label="model before")
        ax.plot(x, c["model_after_shear_force_N"][idx], color="tab:red", linewidth=1.4, linestyle="--",
                label="model after")
        ax.set_title(name, fontsize=10)
        ax.set_xlabel("shear displacement (mm)")
        ax.set_ylabel("shear force (N)")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
    fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    fig.savefig(os.path.join(figdir, "loop_curves.png"), dpi=110)
    plt.close(fig)

    events = {t["name"]: t.get("events", [])
              for t in report.get("residual_structure", {}).get("before", {}).get("tests", [])}
    fig, axs = plt.subplots(2, n, figsize=(4.6 * n + 1, 7.5), squeeze=False)
    for j, (name, idx) in enumerate(groups.items()):
        x = c["shear_displacement_mm"][idx]
        rb, ra = c["residual_before_N"][idx], c["residual_after_N"][idx]
        ax = axs[0, j]
        ax.axhline(0.0, color="grey", linewidth=0.8)
        ax.plot(x, rb, color="tab:blue", linewidth=1.0, label="before")
        ax.plot(x, ra, color="tab:red", linewidth=1.0, label="after")
        for k, e in enumerate(events.get(name, [])):  # local events of the residual analysis
            ax.axvspan(e["x_start_mm"], max(e["x_end_mm"], e["x_start_mm"] + 0.02), color="tab:orange",
                       alpha=0.35, label="abrupt drop" if k == 0 else None)
        ax.set_title(f"{name}: residual (measured - model)", fontsize=10)
        ax.set_xlabel("shear displacement (mm)")
        ax.set_ylabel("residual (N)")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
        ax = axs[1, j]
        for r, colour, label in ((rb, "tab:blue", "before"), (ra, "tab:red", "after")):
            k, amp = amplitude_spectrum(x, r)
            ax.plot(k, amp, color=colour, linewidth=1.0, label=label)
        ax.set_xlabel("wavenumber (1/mm)")
        ax.set_ylabel("amplitude (N)")
        ax.set_title("spectrum of the residual", fontsize=10)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
    fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    fig.savefig(os.path.join(figdir, "loop_residual.png"), dpi=110)
    plt.close(fig)


np = None
plt = None


def main():
    ap = argparse.ArgumentParser(prog=PROG, description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("dir", help="the --out folder of `shearlab explain`")
    ap.add_argument("--out-dir", metavar="FIGDIR", help="where the PNG files go (default DIR)")
    a = ap.parse_args()
    try:
        make(a)
    except InputError as e:
        sys.exit(f"{PROG}: {e}")


if __name__ == "__main__":
    main()
