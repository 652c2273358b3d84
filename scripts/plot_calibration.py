#!/usr/bin/env python3
"""Figures of a finished `shearlab calibrate` run (Debian's python3-matplotlib).

usage: scripts/plot_calibration.py DIR [--out-dir FIGDIR]

Reads DIR/calibration.json, DIR/fit.csv and DIR/history.csv and draws, as PNG
files in FIGDIR (default DIR):
  fit.png       measured shear force against shear displacement with the
                simulated mean at the best parameters and the band between the
                lowest and highest seed replicate, one panel per test; held-out
                (predicted, not fitted) tests are marked; each panel's title has
                the test's NRMSE (calibration.json "tests", % of the force range);
  history.png   the objective (misfit, log scale) against the evaluation, by
                kind (design, acquisition, refine, replicate; failed runs as
                crosses on the top edge), with the best so far; each parameter
                against the evaluation with the final value and its 90 % interval
                (parameters the data did not identify are marked);
  envelope.png  when calibration.json has a strength envelope: the Mohr-Coulomb
                lines tau = c + sigma tan(phi) of the measured peaks and, when
                present, of the simulated ones (stress in kPa).

A missing or malformed input exits with status 1 and a message naming the file.
"""
import argparse
import csv
import math
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from plot_shear import InputError, arrays, plotting, read_csv, read_json  # noqa: E402

np = None  # numpy and matplotlib.pyplot, imported once the inputs have been read
plt = None

PROG = "plot_calibration.py"
FIT_COLUMNS = ["test", "held_out", "shear_displacement_mm", "measured_shear_force_N",
               "simulated_mean_shear_force_N", "simulated_min_shear_force_N", "simulated_max_shear_force_N",
               "replicates"]
HISTORY_FIXED = ["index", "kind", "round", "packing_seed", "attempts", "status"]
KIND_COLOURS = {"design": "tab:blue", "acquisition": "tab:orange", "refine": "tab:green", "replicate": "tab:purple"}


def need(obj, key, where, types, path):
    """obj[key], checked against types; the message names the file."""
    if not isinstance(obj, dict) or key not in obj:
        raise InputError(f"{path}: {where}: no {key!r}")
    v = obj[key]
    ts = types if isinstance(types, tuple) else (types,)
    if (isinstance(v, bool) and bool not in ts) or not isinstance(v, ts):
        raise InputError(f"{path}: {where}: {key!r} is {v!r}, not {describe(types)}")
    return v


def describe(types):
    names = {list: "a list", dict: "an object", str: "a string", int: "a number", float: "a number", bool: "true/false"}
    ts = types if isinstance(types, tuple) else (types,)
    return " or ".join(dict.fromkeys(names.get(t, t.__name__) for t in ts))


def optional_number(obj, key, where, path):
    v = obj.get(key) if isinstance(obj, dict) else None
    if v is None:
        return None
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        raise InputError(f"{path}: {where}: {key!r} is {v!r}, not a number")
    return float(v)


def interval(obj, key, where, path):
    v = obj.get(key) if isinstance(obj, dict) else None
    if v is None:
        return None
    if (not isinstance(v, list) or len(v) != 2
            or any(isinstance(x, bool) or not isinstance(x, (int, float)) for x in v)):
        raise InputError(f"{path}: {where}: {key!r} is {v!r}, not a pair of numbers")
    return float(v[0]), float(v[1])


def grid(n):
    cols = 1 if n == 1 else 2 if n <= 4 else 3
    return cols, int(math.ceil(n / cols))


def save(fig, path):
    fig.tight_layout()
    try:
        fig.savefig(path, dpi=110)
    except OSError as e:
        raise InputError(f"{path}: cannot write the figure ({e})")
    plt.close(fig)
    return path


def read_tests(cal, cal_path, fit, fit_path):
    """[(name, info dict, held out, load or None, nrmse or None)] in the order of
    calibration.json "tests", then the tests only fit.csv names."""
    tests = need(cal, "tests", "top level", list, cal_path)
    out, seen = [], set()
    for i, t in enumerate(tests):
        where = f"tests[{i}]"
        name = need(t, "name", where, str, cal_path)
        held = t.get("held_out")
        if held is not None and not isinstance(held, bool):
            raise InputError(f"{cal_path}: {where}: 'held_out' is {held!r}, not true/false")
        out.append((name, t, bool(held), optional_number(t, "normal_load_N", where, cal_path),
                    optional_number(t, "nrmse", where, cal_path)))
        seen.add(name)
    for name in dict.fromkeys(fit["test"]):
        if name not in seen:
            held = any(h != 0 for t, h in zip(fit["test"], fit["held_out"]) if t == name)
            out.append((name, {}, held, None, None))
    if not out:
        raise InputError(f"{cal_path}: 'tests' is empty and {fit_path} has no rows: nothing to draw")
    return out


def plot_fit(cal, tests, fit, out_dir):
    cols, rows = grid(len(tests))
    fig, axs = plt.subplots(rows, cols, figsize=(max(7.0, 5.2 * cols), 3.8 * rows), squeeze=False)
    names = np.array(fit["test"], dtype=object)
    for ax, (name, t, held, load, nrmse) in zip(axs.flat, tests):
        sel = names == name
        colour = "tab:red" if held else "tab:blue"
        if sel.any():
            d = fit["shear_displacement_mm"][sel]
            o = np.argsort(d, kind="stable")
            d = d[o]
            ax.fill_between(d, fit["simulated_min_shear_force_N"][sel][o], fit["simulated_max_shear_force_N"][sel][o],
                            color=colour, alpha=0.25, linewidth=0,
                            label=f"simulated, seed range ({int(np.max(fit['replicates'][sel]))} replicates)")
            ax.plot(d, fit["simulated_mean_shear_force_N"][sel][o], color=colour, linewidth=1.6,
                    label="simulated mean" + (" (predicted)" if held else ""))
            ax.plot(d, fit["measured_shear_force_N"][sel][o], color="black", linewidth=1.0, label="measured")
            ax.legend(fontsize=7)
        else:
            why = t.get("error", "no simulated points in fit.csv")
            ax.text(0.5, 0.5, str(why), transform=ax.transAxes, ha="center", va="center", color="grey",
                    fontsize=8, wrap=True)
        title = name + (" (held out, predicted)" if held else "")
        if load is not None:
            title += f", {load:.4g} N"
        title += f"\nNRMSE {100 * nrmse:.2f} % of the force range" if nrmse is not None else "\nNRMSE -"
        ax.set_title(title, fontsize=9, color="tab:red" if held else "black")
        ax.set_xlabel("shear displacement (mm)")
        ax.set_ylabel("shear force (N)")
        ax.grid(alpha=0.3)
    for ax in list(axs.flat)[len(tests):]:
        ax.set_visible(False)
    desc = cal.get("description")
    if isinstance(desc, str) and desc:
        fig.suptitle(desc if len(desc) <= 120 else desc[:117] + "...", fontsize=9)
    return save(fig, os.path.join(out_dir, "fit.png"))


def history_column(p, header, hist_path):
    name, unit = p["name"], p.get("unit")
    candidates = [name] if unit in (None, "-", "") else [f"{name}_{unit}", name]
    for c in candidates:
        if c in header:
            return c
    prefixed = [h for h in header if h.startswith(name + "_") and h not in HISTORY_FIXED]
    if len(prefixed) == 1:
        return prefixed[0]
    raise InputError(f"{hist_path}: no column for the parameter {name!r} (looked for "
                     f"{', '.join(repr(c) for c in candidates)}; the header has: {', '.join(header)})")


def read_parameters(cal, cal_path, hist_path):
    """[{name, unit, column, value, interval, bounds, identified}] and history.csv."""
    params = need(cal, "parameters", "top level", list, cal_path)
    out = []
    for i, p in enumerate(params):
        where = f"parameters[{i}]"
        need(p, "name", where, str, cal_path)
        ident = p.get("identified")
        if ident is not None and not isinstance(ident, bool):
            raise InputError(f"{cal_path}: {where}: 'identified' is {ident!r}, not true/false")
        out.append({"name": p["name"], "unit": p.get("unit"), "identified": ident,
                    "value": optional_number(p, "value", where, cal_path),
                    "interval": interval(p, "interval_90", where, cal_path),
                    "bounds": interval(p, "bounds", where, cal_path)})
    with open(hist_path, newline="") as f:
        header = [h.strip() for h in next(csv.reader(f))]  # read_csv has checked the file
    for p in out:
        p["column"] = history_column(p, header, hist_path)
    h = read_csv(hist_path, HISTORY_FIXED + ["misfit"] + [p["column"] for p in out], text=("kind", "status"),
                 blank_is_nan=("misfit",))
    return out, h


def plot_history(params, h, out_dir):
    idx = h["index"]
    misfit = h["misfit"]
    kinds = list(dict.fromkeys(h["kind"]))
    failed = np.array([s != "ok" for s in h["status"]], dtype=bool)
    ok = ~failed & np.isfinite(misfit) & (misfit > 0)
    n = len(params)
    fig, axs = plt.subplots(n + 1, 1, figsize=(8, 2.6 + 2.0 * n), sharex=True, squeeze=False)
    axs = axs[:, 0]
    ax = axs[0]
    for kind in kinds:
        sel = ok & np.array([k == kind for k in h["kind"]], dtype=bool)
        ax.semilogy(idx[sel], misfit[sel], "o", markersize=4, color=KIND_COLOURS.get(kind), label=kind)
    if ok.any():
        o = np.argsort(idx[ok], kind="stable")
        ax.step(idx[ok][o], np.minimum.accumulate(misfit[ok][o]), where="post", color="grey", linewidth=1.0,
                label="best so far")
    else:
        ax.set_yscale("linear")
        ax.text(0.5, 0.5, "no evaluation finished", transform=ax.transAxes, ha="center", va="center", color="grey")
    if failed.any():
        ax.plot(idx[failed], np.ones(int(failed.sum())), "x", color="tab:red", transform=ax.get_xaxis_transform(),
                clip_on=False, label=f"failed ({int(failed.sum())}), on the top edge")
    ax.set_ylabel("misfit")
    ax.set_title("objective against evaluation", fontsize=9)
    ax.legend(fontsize=7, ncol=3)
    ax.grid(alpha=0.3, which="both")
    for ax, p in zip(axs[1:], params):
        col = p["column"]
        for kind in kinds:
            sel = np.array([k == kind for k in h["kind"]], dtype=bool)
            ax.plot(idx[sel & ~failed], h[col][sel & ~failed], "o", markersize=3.5, color=KIND_COLOURS.get(kind))
            ax.plot(idx[sel & failed], h[col][sel & failed], "x", markersize=4, color=KIND_COLOURS.get(kind))
        iv, value, bounds = p["interval"], p["value"], p["bounds"]
        if iv is not None:
            ax.axhspan(iv[0], iv[1], color="tab:green", alpha=0.15, label=f"90 % interval [{iv[0]:.4g}, {iv[1]:.4g}]")
        if value is not None:
            ax.axhline(value, color="tab:green", linewidth=1.4, label=f"final {value:.4g}")
        if bounds is not None and bounds[1] > bounds[0]:
            pad = 0.03 * (bounds[1] - bounds[0])
            ax.set_ylim(bounds[0] - pad, bounds[1] + pad)
        unit = p["unit"]
        not_identified = p["identified"] is False
        ax.set_ylabel(p["name"] + ("" if unit in (None, "-", "") else f" ({unit})"), fontsize=8)
        ax.set_title(p["name"] + (": not identified by the data" if not_identified else ""), fontsize=9,
                     color="tab:red" if not_identified else "black")
        ax.grid(alpha=0.3)
        if value is not None or iv is not None:
            ax.legend(fontsize=7, loc="best")
    axs[-1].set_xlabel("evaluation (history.csv index)")
    return save(fig, os.path.join(out_dir, "history.png"))


def stress_list(obj, key, where, path):
    v = obj.get(key) if isinstance(obj, dict) else None
    if v is None:
        return None
    if not isinstance(v, list) or any(isinstance(x, bool) or not isinstance(x, (int, float)) for x in v):
        raise InputError(f"{path}: {where}: {key!r} is not a list of numbers")
    return [float(x) for x in v]


def envelope_fit(env, key, cal_path):
    part = env.get(key)
    if part is None:
        return None
    where = f"strength_envelope.{key}"
    c = need(part, "cohesion_Pa", where, (int, float), cal_path)
    phi = need(part, "friction_angle_deg", where, (int, float), cal_path)
    return {"c": float(c), "phi": float(phi),
            "c_iv": interval(part, "cohesion_interval_90_Pa", where, cal_path),
            "phi_iv": interval(part, "friction_angle_interval_90_deg", where, cal_path),
            "sigma": stress_list(part, "normal_stress_Pa", where, cal_path),
            "tau": stress_list(part, "peak_shear_stress_Pa", where, cal_path)}


def read_envelope(cal, cal_path):
    """The measured and simulated envelopes and the largest normal stress (kPa,
    0 when calibration.json lists none), or None without a measured one."""
    env = cal.get("strength_envelope")
    if env is None:
        return None
    if not isinstance(env, dict):
        raise InputError(f"{cal_path}: 'strength_envelope' is {env!r}, not an object")
    if "measured" not in env:
        return None  # e.g. {"error": ...}: a single load, or the fit failed
    lines = [("measured", "black", envelope_fit(env, "measured", cal_path)),
             ("simulated", "tab:blue", envelope_fit(env, "simulated", cal_path))]
    sig = [s for _, _, f in lines if f and f["sigma"] for s in f["sigma"]]
    sig += stress_list(env, "normal_stress_Pa", "strength_envelope", cal_path) or []
    return lines, (max(sig) * 1e-3 if sig else 0.0)


def plot_envelope(envelope, out_dir):
    lines, sig_max = envelope
    listed = sig_max > 0
    sig_max = 1.15 * sig_max if listed else 300.0
    xs = np.linspace(0.0, sig_max, 100)
    fig, ax = plt.subplots(figsize=(6.5, 4.8))
    for label, colour, f in lines:
        if not f:
            continue
        c = f["c"] * 1e-3
        text = f"{label}: c = {c:.3g}"
        if f["c_iv"]:
            text += f" [{f['c_iv'][0] * 1e-3:.3g}, {f['c_iv'][1] * 1e-3:.3g}]"
        text += f" kPa, φ = {f['phi']:.3g}°"
        if f["phi_iv"]:
            text += f" [{f['phi_iv'][0]:.3g}, {f['phi_iv'][1]:.3g}]°"
        ax.plot(xs, c + xs * math.tan(math.radians(f["phi"])), color=colour, linewidth=1.5, label=text)
        if f["sigma"] and f["tau"] and len(f["sigma"]) == len(f["tau"]):
            ax.plot(np.array(f["sigma"]) * 1e-3, np.array(f["tau"]) * 1e-3, "o", color=colour)
    ax.set_xlabel("normal stress (kPa)" + ("" if listed else ", 0-300 kPa: calibration.json lists no stresses"))
    ax.set_ylabel("peak shear stress (kPa)")
    ax.set_xlim(left=0.0)
    ax.set_ylim(bottom=min(0.0, ax.get_ylim()[0]))
    ax.set_title("Mohr-Coulomb envelope of the peaks (90 % intervals in brackets)", fontsize=9)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7, loc="upper left")
    return save(fig, os.path.join(out_dir, "envelope.png"))


def make(a):
    global np, plt
    if not os.path.isdir(a.dir):
        raise InputError(f"{a.dir}: no such folder (the --out folder of `shearlab calibrate`)")
    cal_path = os.path.join(a.dir, "calibration.json")
    fit_path = os.path.join(a.dir, "fit.csv")
    hist_path = os.path.join(a.dir, "history.csv")
    cal = read_json(cal_path)
    fit = read_csv(fit_path, FIT_COLUMNS, text=("test",), allow_no_rows=True)
    read_csv(hist_path, HISTORY_FIXED + ["misfit"], text=("kind", "status"), blank_is_nan=("misfit",))
    tests = read_tests(cal, cal_path, fit, fit_path)
    params, hist = read_parameters(cal, cal_path, hist_path)
    envelope = read_envelope(cal, cal_path)
    out_dir = a.out_dir or a.dir
    try:
        os.makedirs(out_dir, exist_ok=True)
    except OSError as e:
        raise InputError(f"{out_dir}: cannot make the figure folder ({e})")
    np, plt = plotting()
    fit, hist = arrays(fit, ("test",)), arrays(hist, ("kind", "status"))
    made = [plot_fit(cal, tests, fit, out_dir), plot_history(params, hist, out_dir)]
    if envelope:
        made.append(plot_envelope(envelope, out_dir))
    for m in made:
        print(m)


def main():
    ap = argparse.ArgumentParser(prog=PROG, description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("dir", help="the --out folder of `shearlab calibrate`")
    ap.add_argument("--out-dir", metavar="FIGDIR", help="figure folder (default DIR)")
    a = ap.parse_args()
    try:
        make(a)
    except InputError as e:
        sys.exit(f"{PROG}: {e}")


if __name__ == "__main__":
    main()
