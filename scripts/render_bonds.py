#!/usr/bin/env python3
"""The bond field of a shear run as a picture (Debian's python3-matplotlib, numpy).

usage: scripts/render_bonds.py BONDS.vtp [--out PNG] [--broken show|hide] [--slab-mm MM]

Reads a bond frame written by `shearlab shear` (DIR/bonds_at_peak.vtp with
--vtk, --vtk-every or --plot, or a frame DIR/frames/bonds_NNNNNN.vtp of a
--vtk-every series): VTK XML PolyData with its arrays in one raw appended
block, decoded here with numpy (UInt64 or UInt32 size headers, little- or
big-endian as the file says). Draws every bond as a line between the two
particle centres, seen from the side: x (the shear direction) against z
(height), looking along y, so the shear zone shows as the band around the
shear plane (dashed) where bonds carry the largest forces and break. Three
panels: bonds coloured by their normal force (> 0 compression, red; < 0
tension, blue; the colour scale is symmetric, to the 98th percentile of |Fn|)
and by their shear force |Ft| (to its 98th percentile; larger values take the
top colour), and the fraction of bonds broken per 2.5 mm of height (also
printed, one line per band). Broken bonds are drawn thin and grey (--broken show, the
default) or left out (--broken hide). --slab-mm MM keeps only the bonds whose
midpoint lies within MM/2 of the box's centre plane y = 0 (a section; default:
all bonds, projected).

Default output: the .vtp's name with .png. A missing or malformed input exits
with status 1 and a message naming the file.
"""
import argparse
import os
import sys
import xml.etree.ElementTree as ET

PROG = "render_bonds.py"


class InputError(Exception):
    """A missing or malformed input; the message names the file."""


DTYPES = {"Float64": "f8", "Float32": "f4", "Int64": "i8", "Int32": "i4", "Int16": "i2", "Int8": "i1",
          "UInt64": "u8", "UInt32": "u4", "UInt16": "u2", "UInt8": "u1"}


def read_vtp(path):
    """{"points": (n, 3), "connectivity", "offsets", "cell": {name: array}, "field": {name: float}}
    of a VTK XML PolyData file with raw appended (or ASCII) data arrays."""
    import numpy as np

    if not os.path.isfile(path):
        raise InputError(f"{path}: no such file")
    try:
        with open(path, "rb") as f:
            raw = f.read()
    except OSError as e:
        raise InputError(f"{path}: cannot read ({e})")
    mark = raw.find(b"<AppendedData")
    head = raw[:mark] if mark >= 0 else raw
    try:
        text = head.decode("utf-8")
        if mark >= 0:
            text += "</VTKFile>"
        root = ET.fromstring(text)
    except (UnicodeDecodeError, ET.ParseError) as e:
        raise InputError(f"{path}: malformed VTK XML header ({e})")
    if root.tag != "VTKFile" or root.get("type") != "PolyData":
        raise InputError(f"{path}: not a VTK XML PolyData file (root <{root.tag} type={root.get('type')!r}>)")
    order = {"LittleEndian": "<", "BigEndian": ">"}.get(root.get("byte_order", "LittleEndian"))
    if order is None:
        raise InputError(f"{path}: byte_order {root.get('byte_order')!r} is neither LittleEndian nor BigEndian")
    header = {"UInt64": 8, "UInt32": 4}.get(root.get("header_type", "UInt32"))
    if header is None:
        raise InputError(f"{path}: header_type {root.get('header_type')!r} is neither UInt64 nor UInt32")
    if root.get("compressor"):
        raise InputError(f"{path}: compressed data ({root.get('compressor')}) is not supported")
    base = None
    if mark >= 0:
        tag_end = raw.find(b">", mark)
        if b'encoding="raw"' not in raw[mark:tag_end]:
            raise InputError(f"{path}: the appended data is not encoding=\"raw\"")
        us = raw.find(b"_", tag_end)
        if us < 0:
            raise InputError(f"{path}: no '_' opening the appended data")
        base = us + 1

    def array(el, where):
        name = el.get("Name", "?")
        t = el.get("type")
        if t not in DTYPES:
            raise InputError(f"{path}: {where} array {name!r}: type {t!r} is not supported")
        dt = np.dtype(order + DTYPES[t])
        fmt = el.get("format")
        if fmt == "ascii":
            try:
                return np.array([float(v) for v in (el.text or "").split()], dtype=float)
            except ValueError:
                raise InputError(f"{path}: {where} array {name!r}: a value is not a number")
        if fmt != "appended" or base is None:
            raise InputError(f"{path}: {where} array {name!r}: format {fmt!r} (expected appended raw or ascii)")
        try:
            off = base + int(el.get("offset"))
        except (TypeError, ValueError):
            raise InputError(f"{path}: {where} array {name!r}: offset {el.get('offset')!r} is not an integer")
        if off + header > len(raw):
            raise InputError(f"{path}: {where} array {name!r}: offset beyond the end of the file (truncated?)")
        n = int.from_bytes(raw[off:off + header], "little" if order == "<" else "big")
        if off + header + n > len(raw):
            raise InputError(f"{path}: {where} array {name!r}: {n} bytes from offset {el.get('offset')} run past "
                             f"the end of the file (truncated?)")
        if n % dt.itemsize:
            raise InputError(f"{path}: {where} array {name!r}: {n} bytes is not a whole number of {t}")
        return np.frombuffer(raw, dtype=dt, count=n // dt.itemsize, offset=off + header).astype(float)

    piece = root.find("PolyData/Piece")
    if piece is None:
        raise InputError(f"{path}: no <PolyData><Piece>")
    try:
        n_points = int(piece.get("NumberOfPoints"))
        n_lines = int(piece.get("NumberOfLines", "0"))
    except (TypeError, ValueError):
        raise InputError(f"{path}: <Piece> NumberOfPoints or NumberOfLines is not an integer")
    pts_el = piece.find("Points/DataArray")
    if pts_el is None:
        raise InputError(f"{path}: no <Points> array")
    pts = array(pts_el, "Points")
    if pts.size != 3 * n_points:
        raise InputError(f"{path}: Points has {pts.size} values, expected 3 x NumberOfPoints = {3 * n_points}")
    lines = {el.get("Name"): el for el in piece.findall("Lines/DataArray")}
    if n_lines == 0 or "connectivity" not in lines or "offsets" not in lines:
        raise InputError(f"{path}: no <Lines> (connectivity and offsets): not a bond frame")
    conn = array(lines["connectivity"], "Lines").astype(np.int64)
    offs = array(lines["offsets"], "Lines").astype(np.int64)
    if offs.size != n_lines:
        raise InputError(f"{path}: Lines offsets has {offs.size} values, NumberOfLines is {n_lines}")
    if offs.size and (offs[-1] != conn.size or (np.diff(np.concatenate([[0], offs])) < 2).any()):
        raise InputError(f"{path}: Lines offsets do not describe lines of the {conn.size} connectivity entries")
    if conn.size and (conn.min() < 0 or conn.max() >= n_points):
        raise InputError(f"{path}: Lines connectivity refers to points outside 0..{n_points - 1}")
    cell = {}
    for el in piece.findall("CellData/DataArray"):
        v = array(el, "CellData")
        comps = int(el.get("NumberOfComponents", "1"))
        if v.size != comps * n_lines:
            raise InputError(f"{path}: CellData array {el.get('Name')!r} has {v.size} values, expected "
                             f"{comps} x NumberOfLines = {comps * n_lines}")
        cell[el.get("Name")] = v
    field = {}
    for el in root.findall("PolyData/FieldData/DataArray"):
        v = array(el, "FieldData")
        if v.size:
            field[el.get("Name")] = float(v[0])
    return {"points": pts.reshape(n_points, 3), "connectivity": conn, "offsets": offs, "cell": cell,
            "field": field}


def segments(vtp):
    """(n_lines, 2, 3) end points of each line (the first and last point of each cell)."""
    import numpy as np

    offs = vtp["offsets"]
    starts = np.concatenate([[0], offs[:-1]])
    conn = vtp["connectivity"]
    return np.stack([vtp["points"][conn[starts]], vtp["points"][conn[offs - 1]]], axis=1)


def main():
    ap = argparse.ArgumentParser(prog=PROG, description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("vtp", help="a bond frame (.vtp) of `shearlab shear`")
    ap.add_argument("--out", metavar="PNG", help="the figure (default: the .vtp's name with .png)")
    ap.add_argument("--broken", choices=("show", "hide"), default="show", help="draw broken bonds grey or omit them")
    ap.add_argument("--slab-mm", type=float, default=0.0, help="only bonds within MM/2 of y = 0 (default: all)")
    a = ap.parse_args()
    try:
        make(a)
    except InputError as e:
        sys.exit(f"{PROG}: {e}")


def make(a):
    if a.slab_mm < 0 or a.slab_mm != a.slab_mm:
        raise InputError(f"--slab-mm {a.slab_mm}: must be >= 0")
    vtp = read_vtp(a.vtp)
    for name in ("normal_force_N", "shear_force_N"):
        if name not in vtp["cell"]:
            raise InputError(f"{a.vtp}: no CellData array {name!r} (has: {', '.join(vtp['cell']) or 'none'})")
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np
    from matplotlib.collections import LineCollection
    from matplotlib.colors import Normalize

    seg = segments(vtp) * 1e3  # mm
    fn = vtp["cell"]["normal_force_N"]
    ft = vtp["cell"]["shear_force_N"]
    intact = vtp["cell"].get("intact", np.ones_like(fn)) > 0.5
    keep = np.ones(len(fn), dtype=bool)
    if a.slab_mm > 0:
        keep = np.abs(seg[:, :, 1].mean(axis=1)) <= 0.5 * a.slab_mm
    xz = seg[:, :, [0, 2]]
    live, dead = keep & intact, keep & ~intact
    field = vtp["field"]
    plane = field.get("shear_plane_z_m")

    # panels as wide as the figure allows and as tall as the sample's aspect
    ext = xz[keep] if keep.any() else np.zeros((1, 2, 2))
    span_x = max(float(np.ptp(ext[:, :, 0])) + 4.0, 1.0)
    span_z = max(float(np.ptp(ext[:, :, 1])) + 4.0, 1.0)
    panel_h = min(max(7.5 * span_z / span_x, 1.5), 6.0)
    fig = plt.figure(figsize=(10, 2 * (panel_h + 0.9) + 2.6))
    grid = fig.add_gridspec(3, 1, height_ratios=[panel_h, panel_h, 1.6])
    axs = [fig.add_subplot(grid[0])]
    axs.append(fig.add_subplot(grid[1], sharex=axs[0]))
    prof = fig.add_subplot(grid[2])
    fn_max = float(np.percentile(np.abs(fn[live]), 98)) if live.any() else 1.0
    ft_max = float(np.percentile(ft[live], 98)) if live.any() else 1.0
    panels = ((axs[0], fn, Normalize(-fn_max or -1.0, fn_max or 1.0), "RdBu_r",
               "normal force Fn (N), > 0 compression"),
              (axs[1], ft, Normalize(0.0, ft_max or 1.0), "viridis", "shear force |Ft| (N)"))
    for ax, values, norm, cmap, label in panels:
        if a.broken == "show" and dead.any():
            ax.add_collection(LineCollection(xz[dead], colors="0.75", linewidths=0.5, zorder=1,
                                             label=f"broken ({int(dead.sum())})"))
        order = np.argsort(np.abs(values[live]))  # the largest on top
        lc = LineCollection(xz[live][order], cmap=cmap, norm=norm, linewidths=1.4, zorder=2)
        lc.set_array(values[live][order])
        ax.add_collection(lc)
        fig.colorbar(lc, ax=ax, label=label, extend="both" if cmap == "RdBu_r" else "max", fraction=0.04, pad=0.02)
        if plane is not None:
            ax.axhline(plane * 1e3, color="black", linestyle="--", linewidth=0.8, zorder=3, label="shear plane")
        if keep.any():
            ax.set_xlim(xz[keep][:, :, 0].min() - 2, xz[keep][:, :, 0].max() + 2)
            ax.set_ylim(xz[keep][:, :, 1].min() - 2, xz[keep][:, :, 1].max() + 2)
        ax.set_aspect("equal")
        ax.set_ylabel("z, height (mm)")
        ax.grid(alpha=0.25)
        ax.legend(fontsize=7, loc="upper left")
    axs[0].set_title(f"bonds by normal force ({int(live.sum())} intact)", fontsize=10)
    axs[1].set_title("bonds by shear force", fontsize=10)
    axs[1].set_xlabel("x, shear direction (mm); seen along y" +
                      (f", slab |y| <= {a.slab_mm / 2:g} mm" if a.slab_mm > 0 else ", all bonds projected"))
    # where the bonds broke: the broken fraction per 2.5 mm of height (bond midpoints)
    zmid = seg[:, :, 2].mean(axis=1)
    rows = []
    if keep.any():
        lo = np.floor(zmid[keep].min() / 2.5) * 2.5
        edges = np.arange(lo, zmid[keep].max() + 2.5, 2.5)
        for z0, z1 in zip(edges[:-1], edges[1:]):
            m = keep & (zmid >= z0) & (zmid < z1)
            if m.any():
                rows.append((z0, z1, int(m.sum()), float((~intact[m]).mean())))
    if rows:
        prof.bar([0.5 * (r[0] + r[1]) for r in rows], [100 * r[3] for r in rows], width=2.3, color="0.55")
        for z0, z1, n, fr in rows:
            prof.text(0.5 * (z0 + z1), 100 * fr + 2, f"{n}", ha="center", fontsize=7)
    if plane is not None:
        prof.axvline(plane * 1e3, color="black", linestyle="--", linewidth=0.8, label="shear plane")
        prof.legend(fontsize=7, loc="upper left")
    prof.set_ylim(0, 110)
    prof.set_xlabel("z, height of the bond's midpoint (mm)")
    prof.set_ylabel("broken (%)")
    prof.set_title("broken bonds by height (bars: % of the bonds in each 2.5 mm; numbers: bonds)", fontsize=10)
    prof.grid(alpha=0.25)
    facts = [os.path.basename(a.vtp)]
    if "shear_displacement_m" in field:
        facts.append(f"shear displacement {field['shear_displacement_m'] * 1e3:.3g} mm")
    if "shear_force_N" in field:
        facts.append(f"shear force {field['shear_force_N']:.4g} N")
    facts.append(f"{int(intact.sum())} intact, {int((~intact).sum())} broken")
    fig.suptitle(", ".join(facts), fontsize=10)
    fig.tight_layout()
    out = a.out or os.path.splitext(a.vtp)[0] + ".png"
    try:
        if os.path.dirname(out):
            os.makedirs(os.path.dirname(out), exist_ok=True)
        fig.savefig(out, dpi=90)
    except OSError as e:
        raise InputError(f"{out}: cannot write the figure ({e})")
    plt.close(fig)
    for z0, z1, n, fr in rows:
        print(f"z {z0:.1f}-{z1:.1f} mm: {n} bonds, {100 * fr:.1f} % broken")
    print(out)


if __name__ == "__main__":
    main()
