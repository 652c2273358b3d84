#!/usr/bin/env python3
"""Stores what `shearlab explain` hands to the effect selection for one finished
DEM-made case of scripts/loop_confusion_dem.py, so that a unit test can run the
selection again on it without a DEM run (data/replays/README.md).

    scripts/make_loop_replay.py CALIBRATION_DIR OUT.csv

CALIBRATION_DIR is the case's calibration (OUT/<case>/out/calibration). Per
fitted test and measured point inside every replicate's range (the points of
fit.csv): the measured force after the preparation, then each seed
replicate's shear force at that displacement, interpolated linearly on its
curve as the calibration does. Columns: test, normal_load_N, x_m,
measured_force_N, replicate_1_N, ... (17 significant digits).
"""
import csv
import json
import os
import sys

from loop_confusion_dem import interp


def main():
    if len(sys.argv) != 3:
        sys.exit("usage: make_loop_replay.py CALIBRATION_DIR OUT.csv")
    cal, out = sys.argv[1], sys.argv[2]
    best = os.path.join(cal, "runs", "best")
    cases = [r for r in csv.DictReader(open(os.path.join(best, "results.csv"))) if r["status"] == "ok"]
    spec = json.load(open(os.path.join(cal, "calibration.json")))
    loads = {t["name"]: t.get("normal_load_N") for t in spec.get("tests", [])}
    rows = []
    fit = [r for r in csv.DictReader(open(os.path.join(cal, "fit.csv"))) if r["held_out"] == "0"]
    curves = {}
    for c in cases:
        test = c["case_id"].split("_", 2)[2]
        with open(os.path.join(best, "curves", c["case_id"] + ".csv")) as f:
            r = list(csv.DictReader(f))
        curves.setdefault(test, []).append(([float(a["shear_displacement_mm"]) * 1e-3 for a in r],
                                            [float(a["shear_force_N"]) for a in r]))
    for r in fit:
        x = float(r["shear_displacement_mm"]) * 1e-3
        reps = [interp(xs, ys, x) for xs, ys in curves[r["test"]]]
        rows.append([r["test"], loads.get(r["test"]), x, float(r["measured_shear_force_N"])] + reps)
    n = max(len(v) for v in curves.values())
    with open(out + ".tmp", "w") as f:
        f.write(",".join(["test", "normal_load_N", "x_m", "measured_force_N"] +
                         [f"replicate_{k + 1}_N" for k in range(n)]) + "\n")
        for row in rows:
            f.write(",".join([row[0], repr(row[1])] + [format(v, ".17g") for v in row[2:]]) + "\n")
    os.replace(out + ".tmp", out)


if __name__ == "__main__":
    main()
