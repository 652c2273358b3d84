#!/usr/bin/env python3
"""One figure of a finished `shearlab shear` run (Debian's python3-matplotlib).

usage: scripts/plot_shear.py OUT_DIR [--measured FILE] [--out PNG] [--window-mm MM]

Reads OUT_DIR/curve.csv and OUT_DIR/summary.json and draws, as one PNG
(default OUT_DIR/shear.png), four panels against the shear displacement:
  shear force     the load cell's force (ring + lid) raw and smoothed; the upper
                  ring's and the lid's shares (smoothed) when curve.csv has them;
  normal force    on the lid, with the target load;
  vertical displacement of the lid (+ = up, dilation);
  bonds           intact and broken (and the particles lost, if any).
The smoothing is a Savitzky-Golay filter (local quadratic least squares, computed
here with numpy) over a window of --window-mm of shear displacement (default
0.5 mm); the ends use the quadratic fitted to the first and last window.

--measured FILE adds a measured test on the same axes: a CSV with the columns
horizontal_displacement_mm (or shear_displacement_mm), shear_force_N and
optionally vertical_displacement_mm, or a DST-1 .ini file (the comma lists
Horizontal Displacement, Force and Vertical Displacement of [Shearing Stage];
mm and N). The title names the case, the normal load and the peak.

A missing or malformed input exits with status 1 and a message naming the file.
"""
import argparse
import csv
import json
import math
import os
import re
import sys
import textwrap

PROG = "plot_shear.py"

CURVE_REQUIRED = ["shear_displacement_mm", "shear_force_N", "normal_force_N", "vertical_displacement_mm",
                  "bonds_intact", "bonds_broken"]
CURVE_OPTIONAL = ["ring_shear_force_N", "lid_shear_force_N", "particles_lost", "time_s", "lid_tilt_deg"]


np = None  # numpy and matplotlib.pyplot, imported by plotting() once the inputs
plt = None  # have been read: a bad input fails in a fraction of a second


def plotting():
    """(numpy, matplotlib.pyplot on the Agg backend)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot
    import numpy

    return numpy, matplotlib.pyplot


def arrays(columns, text=()):
    """The columns of read_csv as numpy arrays, but for those of text."""
    import numpy

    return {k: (v if k in text else numpy.asarray(v, dtype=float)) for k, v in columns.items()}


class InputError(Exception):
    """A missing or malformed input; the message names the file."""


def read_csv(path, required, optional=(), blank_is_nan=(), text=(), allow_no_rows=False):
    """Columns of a CSV file as lists of floats: {name: [float]}.

    Every required column must be present, optional ones are read when present;
    every row must have the header's number of fields and numbers in the read
    columns (an empty field is NaN only in the columns of blank_is_nan). The
    columns of text are kept as lists of stripped strings. A header without
    rows is an error unless allow_no_rows.
    """
    if not os.path.isfile(path):
        raise InputError(f"{path}: no such file")
    try:
        with open(path, newline="") as f:
            rows = list(csv.reader(f))
    except (OSError, UnicodeDecodeError) as e:
        raise InputError(f"{path}: cannot read ({e})")
    rows = [(i + 1, r) for i, r in enumerate(rows) if r and any(c.strip() for c in r)]
    if not rows:
        raise InputError(f"{path}: empty file (no header line)")
    header = [h.strip() for h in rows[0][1]]
    missing = [c for c in required if c not in header]
    if missing:
        raise InputError(f"{path}: no column {', '.join(repr(c) for c in missing)} "
                         f"(the header has: {', '.join(header)})")
    if len(rows) < 2 and not allow_no_rows:
        raise InputError(f"{path}: no data rows after the header")
    wanted = [c for c in list(required) + list(optional) if c in header]
    idx = {c: header.index(c) for c in wanted}
    out = {c: [0.0] * (len(rows) - 1) for c in wanted}
    for k, (line, r) in enumerate(rows[1:]):
        if len(r) != len(header):
            raise InputError(f"{path}:{line}: {len(r)} fields, the header has {len(header)}")
        for c, j in idx.items():
            s = r[j].strip()
            if c in text:
                out[c][k] = s
                continue
            if s == "" and c in blank_is_nan:
                out[c][k] = math.nan
                continue
            try:
                out[c][k] = float(s)
            except ValueError:
                raise InputError(f"{path}:{line}: column {c!r}: {s!r} is not a number")
    return out


def read_json(path):
    if not os.path.isfile(path):
        raise InputError(f"{path}: no such file")
    try:
        with open(path) as f:
            data = json.load(f)
    except json.JSONDecodeError as e:
        raise InputError(f"{path}: malformed JSON: line {e.lineno} column {e.colno}: {e.msg}")
    except (OSError, UnicodeDecodeError) as e:
        raise InputError(f"{path}: cannot read ({e})")
    if not isinstance(data, dict):
        raise InputError(f"{path}: malformed: the top level is a {type(data).__name__}, not an object")
    return data


def number(summary, path, key):
    """summary[key] as a float, None when absent; a non-number is an error."""
    v = summary.get(key)
    if v is None:
        return None
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        raise InputError(f"{path}: {key!r} is {v!r}, not a number")
    return float(v)


def read_ini_measured(path):
    """Horizontal displacement (mm), force (N) and vertical displacement (mm or
    None) of [Shearing Stage] of a DST-1 .ini file."""
    try:
        with open(path, encoding="latin-1") as f:
            lines = f.read().splitlines()
    except OSError as e:
        raise InputError(f"{path}: cannot read ({e})")
    sections = {}
    current = None
    for n, raw in enumerate(lines, 1):
        line = raw.strip()
        if not line or line.startswith(";"):
            continue
        m = re.fullmatch(r"\[(.*)\]", line)
        if m:
            current = m.group(1).strip()
            sections.setdefault(current, {})
            continue
        if current is None or "=" not in line:
            continue
        key, value = line.split("=", 1)
        sections[current].setdefault(key.strip(), (n, value.strip()))
    name = "Shearing Stage"
    if name not in sections:
        later = [s for s in sections if s.startswith(name)]
        if not later:
            raise InputError(f"{path}: no section [{name}] (sections: "
                             f"{', '.join('[' + s + ']' for s in sections) or 'none'})")
        name = later[0]
    stage = sections[name]

    def array(key, required):
        if key not in stage:
            if required:
                raise InputError(f"{path}: [{name}]: no {key!r} list")
            return None
        n, v = stage[key]
        if not (len(v) >= 2 and v.startswith('"') and v.endswith('"')):
            raise InputError(f"{path}:{n}: [{name}] {key}: the value is not a quoted comma list")
        items = [s.strip() for s in v[1:-1].split(",")]
        vals = []
        for i, s in enumerate(items):
            try:
                x = float(s)
            except ValueError:
                raise InputError(f"{path}:{n}: [{name}] {key}: value {i + 1} of {len(items)}: {s!r} is not a number")
            if not math.isfinite(x):
                raise InputError(f"{path}:{n}: [{name}] {key}: value {i + 1} of {len(items)}: {s!r} is not finite")
            vals.append(x)
        return n, vals

    (nx, x), (nf, f) = array("Horizontal Displacement", True), array("Force", True)
    v = array("Vertical Displacement", False)
    if len(x) != len(f):
        raise InputError(f"{path}: [{name}]: Horizontal Displacement has {len(x)} values (line {nx}), "
                         f"Force {len(f)} (line {nf})")
    if v is not None and len(v[1]) != len(x):
        raise InputError(f"{path}: [{name}]: Horizontal Displacement has {len(x)} values (line {nx}), "
                         f"Vertical Displacement {len(v[1])} (line {v[0]})")
    if len(x) < 2:
        raise InputError(f"{path}: [{name}]: fewer than 2 points")
    return x, f, (v[1] if v is not None else None)


def read_measured(path):
    """(label, displacement mm, force N, vertical mm or None) of a measured test."""
    if not os.path.isfile(path):
        raise InputError(f"{path}: no such file")
    if path.lower().endswith(".ini"):
        x, f, v = read_ini_measured(path)
    else:
        with open(path, newline="", errors="replace") as fh:
            first = fh.readline()
        xcol = "shear_displacement_mm" if ("shear_displacement_mm" in first
                                           and "horizontal_displacement_mm" not in first) \
            else "horizontal_displacement_mm"
        c = read_csv(path, [xcol, "shear_force_N"], ["vertical_displacement_mm"])
        x, f, v = c[xcol], c["shear_force_N"], c.get("vertical_displacement_mm")
    return os.path.basename(path), x, f, v


def savgol(x, y, window_mm):
    """Savitzky-Golay smoothing of y(x): a quadratic fitted by least squares to
    each window of an odd number of points spanning about window_mm (at least
    5); the first and last half windows take the end windows' quadratics.
    Returns (smoothed, points per window) or (y, 0) for too short a curve."""
    n = len(y)
    if n < 5:
        return y.copy(), 0
    dx = np.median(np.diff(x)) if n > 1 else 0.0
    w = int(round(window_mm / dx)) if dx > 0 else 5
    w = max(5, w | 1)
    if w > n:
        w = n if n % 2 else n - 1
    if w < 5:
        return y.copy(), 0
    h = w // 2
    t = np.arange(-h, h + 1, dtype=float)
    a = np.vander(t, 3, increasing=True)          # 1, t, t^2
    pinv = np.linalg.pinv(a)                        # 3 x w
    out = np.convolve(y, pinv[0][::-1], mode="same")
    # the ends: evaluate the quadratic of the first / last full window
    for lo, ts in ((0, t[:h]), (n - w, t[h + 1:])):
        coef = pinv @ y[lo:lo + w]
        vals = coef[0] + coef[1] * ts + coef[2] * ts ** 2
        if lo == 0:
            out[:h] = vals
        else:
            out[n - h:] = vals
    return out, w


def case_name(summary):
    inp = summary.get("input") if isinstance(summary.get("input"), dict) else {}
    parts = []
    for key in ("case", "case_file"):
        if isinstance(summary.get(key), str):
            parts.append(os.path.basename(summary[key]))
            break
    else:
        if isinstance(inp.get("file"), str):
            parts.append(os.path.basename(inp["file"]))
    if isinstance(inp.get("description"), str) and inp["description"].strip():
        parts.append(inp["description"].strip())
    return " - ".join(parts) or "shearlab shear"


def main():
    ap = argparse.ArgumentParser(prog=PROG, description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("out_dir", help="the --out folder of `shearlab shear`")
    ap.add_argument("--measured", metavar="FILE", help="a measured test (CSV or DST-1 .ini) on the same axes")
    ap.add_argument("--out", metavar="PNG", help="the figure (default OUT_DIR/shear.png)")
    ap.add_argument("--window-mm", type=float, default=0.5, help="smoothing window (default 0.5 mm)")
    a = ap.parse_args()
    try:
        make(a)
    except InputError as e:
        sys.exit(f"{PROG}: {e}")


def make(a):
    if not os.path.isdir(a.out_dir):
        raise InputError(f"{a.out_dir}: no such folder (the --out folder of `shearlab shear`)")
    if not a.window_mm > 0:
        raise InputError(f"--window-mm {a.window_mm}: must be positive")
    curve_path = os.path.join(a.out_dir, "curve.csv")
    summary_path = os.path.join(a.out_dir, "summary.json")
    c = read_csv(curve_path, CURVE_REQUIRED, CURVE_OPTIONAL)
    summary = read_json(summary_path)
    measured = read_measured(a.measured) if a.measured else None

    global np, plt
    np, plt = plotting()
    c = arrays(c)
    if measured:
        measured = (measured[0],) + tuple(None if v is None else np.asarray(v, dtype=float) for v in measured[1:])
    d = c["shear_displacement_mm"]
    force = c["shear_force_N"]
    smooth, w = savgol(d, force, a.window_mm)
    smooth_label = f"Savitzky-Golay, quadratic, {w} points" if w else "too short to smooth"

    peak = number(summary, summary_path, "raw_peak_shear_force_N")
    peak_at = number(summary, summary_path, "displacement_at_raw_peak_mm")
    if peak is None and np.isfinite(force).any():
        i = int(np.nanargmax(force))
        peak, peak_at = float(force[i]), float(d[i])
    target = number(summary, summary_path, "normal_force_target_N")
    if target is None:
        proto = (summary.get("input") or {}).get("protocol") if isinstance(summary.get("input"), dict) else None
        if isinstance(proto, dict) and isinstance(proto.get("normal_load"), (int, float)):
            target = float(proto["normal_load"])

    fig, axs = plt.subplots(2, 2, figsize=(11, 8), sharex=True)
    ax = axs[0, 0]
    ax.plot(d, force, color="tab:blue", alpha=0.35, linewidth=0.8, label="total (ring + lid), raw")
    ax.plot(d, smooth, color="tab:blue", linewidth=1.8, label=f"total, smoothed ({smooth_label})")
    for col, colour, label in (("ring_shear_force_N", "tab:orange", "upper ring"),
                               ("lid_shear_force_N", "tab:green", "lid")):
        if col in c:
            ax.plot(d, savgol(d, c[col], a.window_mm)[0], color=colour, linewidth=1.0, label=f"{label}, smoothed")
    if peak is not None and peak_at is not None:
        ax.plot([peak_at], [peak], "v", color="tab:red", label=f"raw peak {peak:.4g} N at {peak_at:.3g} mm")
    if measured:
        ax.plot(measured[1], measured[2], color="black", linewidth=1.2, label=f"measured ({measured[0]})")
    ax.set_ylabel("shear force (N)")
    ax.set_title("shear force", fontsize=10)
    ax.legend(fontsize=7)

    ax = axs[0, 1]
    ax.plot(d, c["normal_force_N"], color="tab:purple", linewidth=1.0, label="on the lid")
    if target is not None:
        ax.axhline(target, color="grey", linestyle="--", linewidth=1.0, label=f"target {target:.4g} N")
    ax.set_ylabel("normal force (N)")
    ax.set_title("normal force", fontsize=10)
    ax.legend(fontsize=7)

    ax = axs[1, 0]
    ax.plot(d, c["vertical_displacement_mm"], color="tab:brown", linewidth=1.2, label="simulated (lid)")
    if measured and measured[3] is not None:
        ax.plot(measured[1], measured[3], color="black", linewidth=1.2, label=f"measured ({measured[0]})")
    ax.axhline(0.0, color="grey", linewidth=0.6)
    ax.set_ylabel("vertical displacement (mm), + = dilation")
    ax.set_xlabel("shear displacement (mm)")
    ax.set_title("vertical displacement of the lid", fontsize=10)
    ax.legend(fontsize=7, loc="upper left")
    # a lid free to tilt (box.lid_tilt > 0): its tilt on a second axis
    if "lid_tilt_deg" in c and np.nan_to_num(c["lid_tilt_deg"]).any():
        tx = ax.twinx()
        tx.plot(d, c["lid_tilt_deg"], color="tab:cyan", linewidth=1.0, label="lid tilt")
        tx.set_ylabel("lid tilt (degrees)")
        tx.legend(fontsize=7, loc="lower right")
        ax.set_title("vertical displacement and tilt of the lid", fontsize=10)

    ax = axs[1, 1]
    ax.plot(d, c["bonds_intact"], color="tab:green", label="intact")
    ax.plot(d, c["bonds_broken"], color="tab:red", label="broken")
    if not (np.nan_to_num(c["bonds_intact"]).any() or np.nan_to_num(c["bonds_broken"]).any()):
        ax.text(0.5, 0.5, "no bonds", transform=ax.transAxes, ha="center", va="center", color="grey")
    if "particles_lost" in c and np.nan_to_num(c["particles_lost"]).any():
        ax.plot(d, c["particles_lost"], color="black", linestyle=":", label="particles lost")
    ax.set_ylabel("bonds")
    ax.set_xlabel("shear displacement (mm)")
    ax.set_title("bonds", fontsize=10)
    ax.legend(fontsize=7)
    for ax in axs.flat:
        ax.grid(alpha=0.3)

    name = textwrap.wrap(case_name(summary), 110)
    title = "\n".join(name[:2]) + (" ..." if len(name) > 2 else "")
    facts = []
    if target is not None:
        facts.append(f"normal load {target:.4g} N")
    if peak is not None:
        facts.append(f"raw peak {peak:.4g} N" + (f" at {peak_at:.3g} mm" if peak_at is not None else ""))
    if measured:
        i = int(np.argmax(measured[2]))
        facts.append(f"measured peak {measured[2][i]:.4g} N at {measured[1][i]:.3g} mm")
    fig.suptitle(title + "\n" + ", ".join(facts), fontsize=10)
    fig.tight_layout()
    out = a.out or os.path.join(a.out_dir, "shear.png")
    try:
        if os.path.dirname(out):
            os.makedirs(os.path.dirname(out), exist_ok=True)
        fig.savefig(out, dpi=120)
    except OSError as e:
        raise InputError(f"{out}: cannot write the figure ({e})")
    plt.close(fig)
    print(out)


if __name__ == "__main__":
    main()
