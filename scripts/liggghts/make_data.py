#!/usr/bin/env python3
"""Convert a settled packing (LAMMPS dump: ``ITEM: ATOMS id radius x y z``, SI units)
into a LIGGGHTS data file for ``atom_style granular`` read with ``read_data``.

Data-file atom line (atom_style granular): ``atom-ID atom-type diameter density x y z``.
No Velocities section is written, so every particle starts at rest (the packing is settled).

Replication (``--replicate NX NY NZ``) tiles the packing NX x NY x NZ times, shifting
each copy by the box length in that direction; IDs are renumbered 1..N in the order
(copy, original order).  Replicate only along periodic directions of a periodic bed
(e.g. the 20k bed 5 x 1 x 1 -> the 100k case) so that the copies match across seams.

Python 3 standard library only.

Usage:
    make_data.py PACKING OUT.data [--replicate NX NY NZ] [--density 1800] [--type 1]
"""
import argparse
import sys


def read_packing(path):
    """Return (bounds, boundary_flags, atoms), bounds = [(lo, hi)]*3, atoms = [(id, r, x, y, z)]."""
    with open(path) as f:
        lines = f.read().splitlines()
    bounds, flags, atoms = None, None, []
    i = 0
    while i < len(lines):
        line = lines[i].strip()
        if line.startswith("ITEM: BOX BOUNDS"):
            flags = line.split()[3:6] or ["ff", "ff", "ff"]
            bounds = []
            for k in range(3):
                lo, hi = lines[i + 1 + k].split()[:2]
                bounds.append((float(lo), float(hi)))
            i += 4
            continue
        if line.startswith("ITEM: ATOMS"):
            cols = line.split()[2:]
            need = ["id", "radius", "x", "y", "z"]
            missing = [c for c in need if c not in cols]
            if missing:
                sys.exit(f"{path}: ATOMS columns {cols} lack {missing}")
            idx = [cols.index(c) for c in need]
            for row in lines[i + 1:]:
                row = row.split()
                if not row:
                    continue
                if row[0] == "ITEM:":
                    break
                atoms.append((int(row[idx[0]]), float(row[idx[1]]),
                              float(row[idx[2]]), float(row[idx[3]]), float(row[idx[4]])))
            break
        i += 1
    if bounds is None:
        sys.exit(f"{path}: no 'ITEM: BOX BOUNDS' header")
    if not atoms:
        sys.exit(f"{path}: no atoms read")
    atoms.sort(key=lambda a: a[0])
    return bounds, flags, atoms


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("packing", help="packing file (LAMMPS dump: id radius x y z)")
    ap.add_argument("out", help="output LIGGGHTS data file")
    ap.add_argument("--replicate", nargs=3, type=int, default=[1, 1, 1], metavar=("NX", "NY", "NZ"))
    ap.add_argument("--density", type=float, default=1800.0, help="particle density, kg/m^3 (default 1800)")
    ap.add_argument("--type", type=int, default=1, help="atom type (default 1)")
    args = ap.parse_args()

    bounds, flags, atoms = read_packing(args.packing)
    rep = args.replicate
    if min(rep) < 1:
        sys.exit("--replicate factors must be >= 1")
    for k, n in enumerate(rep):
        if n > 1 and flags[k] != "pp":
            print(f"make_data.py: warning: replicating along {'xyz'[k]} whose boundary is "
                  f"'{flags[k]}' (not periodic)", file=sys.stderr)
    length = [hi - lo for lo, hi in bounds]
    new_bounds = [(lo, lo + n * L) for (lo, hi), n, L in zip(bounds, rep, length)]

    out_rows = []
    nid = 0
    for iz in range(rep[2]):
        for iy in range(rep[1]):
            for ix in range(rep[0]):
                dx, dy, dz = ix * length[0], iy * length[1], iz * length[2]
                for (_, r, x, y, z) in atoms:
                    nid += 1
                    out_rows.append(f"{nid} {args.type} {2.0 * r!r} {args.density!r} "
                                    f"{x + dx!r} {y + dy!r} {z + dz!r}")

    ntypes = args.type
    with open(args.out, "w") as f:
        f.write(f"LIGGGHTS data file from {args.packing} (replicate {rep[0]} {rep[1]} {rep[2]}); "
                f"boundary {' '.join(flags)}\n\n")
        f.write(f"{len(out_rows)} atoms\n")
        f.write(f"{ntypes} atom types\n\n")
        for (lo, hi), ax in zip(new_bounds, "xyz"):
            f.write(f"{lo!r} {hi!r} {ax}lo {ax}hi\n")
        f.write("\nAtoms\n\n")
        f.write("\n".join(out_rows))
        f.write("\n")
    print(f"make_data.py: {len(out_rows)} atoms, box "
          + " ".join(f"[{lo:g},{hi:g}]" for lo, hi in new_bounds)
          + f", boundary {' '.join(flags)} -> {args.out}", file=sys.stderr)


if __name__ == "__main__":
    main()
