#!/usr/bin/env python3
"""The figure scripts on tiny synthetic inputs (ctest Scripts.Plots, label unit).

Each script is run with this interpreter (sys.executable; ctest passes the one
CMake found with matplotlib) on inputs written to a temporary folder: it exits
0 and writes PNG files of sensible size (signature, > 10 kB, width and height
from the IHDR chunk within bounds). Bad inputs (missing folder or file, missing
column, text in a number, empty CSV, malformed JSON or .ini) exit non-zero with
a message naming the file.

usage: python3 tests/scripts/test_plots.py [-v]
"""
import json
import math
import os
import shutil
import struct
import subprocess
import sys
import tempfile
import unittest

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
PLOT_SHEAR = os.path.join(ROOT, "scripts", "plot_shear.py")
PLOT_CALIBRATION = os.path.join(ROOT, "scripts", "plot_calibration.py")
PLOT_LOOP = os.path.join(ROOT, "scripts", "plot_loop.py")
PLOT_BOND_REGIME = os.path.join(ROOT, "scripts", "plot_bond_regime.py")
PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"

CURVE_HEADER = ("shear_displacement_mm,shear_force_N,normal_force_N,vertical_displacement_mm,bonds_intact,"
                "bonds_broken,time_s,lid_shear_force_N,lower_ring_force_N,particles_lost,ring_shear_force_N,"
                "bottom_shear_force_N,lid_tilt_moment_N_m")


def setUpModule():
    try:
        import matplotlib  # noqa: F401
        import numpy  # noqa: F401
    except ImportError as e:
        raise RuntimeError(f"{sys.executable} cannot import matplotlib and numpy ({e}): install them "
                           "(scripts/deps.sh: python3-matplotlib, python3-numpy) or run this with /usr/bin/python3")


def run(*args):
    return subprocess.run([sys.executable] + [str(a) for a in args], capture_output=True, text=True, timeout=60)


def run_all(*commands):
    """Runs the commands (argument lists) at the same time; their results in order."""
    procs = [subprocess.Popen([sys.executable] + [str(a) for a in c], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                              text=True) for c in commands]
    out = []
    for c, p in zip(commands, procs):
        stdout, stderr = p.communicate(timeout=90)
        out.append(subprocess.CompletedProcess(c, p.returncode, stdout, stderr))
    return out


def png_size(path):
    """(width, height) of a PNG file from its IHDR chunk; checks the signature."""
    with open(path, "rb") as f:
        head = f.read(24)
    if head[:8] != PNG_SIGNATURE:
        raise AssertionError(f"{path}: not a PNG (starts with {head[:8]!r})")
    if head[12:16] != b"IHDR":
        raise AssertionError(f"{path}: the first chunk is {head[12:16]!r}, not IHDR")
    return struct.unpack(">II", head[16:24])


def shear_curve(n=121, ring=True, travel=6.0):
    """A synthetic curve.csv: a rising, peaking, softening force with noise."""
    lines = [CURVE_HEADER if ring else CURVE_HEADER.split(",ring_shear_force_N")[0]]
    for i in range(n):
        d = travel * i / (n - 1)
        total = 200.0 * (1.0 - math.exp(-d / 0.8)) * (1.0 + 0.3 * math.exp(-((d - 2.0) / 0.8) ** 2))
        total += 6.0 * math.sin(7.3 * i)
        lid = 0.3 * total
        intact = 1500 - 40 * i // n * 10
        vals = [d, total, 400.0 + 3.0 * math.sin(1.7 * i), -0.05 * d + 0.02 * d * d, intact, 1500 - intact,
                1e-3 * i, lid, -total, 1 if i > n - 5 else 0]
        if ring:
            vals += [total - lid, 0.5 * total, 0.01]
        lines.append(",".join(f"{v:.6g}" if isinstance(v, float) else str(v) for v in vals))
    return "\n".join(lines) + "\n"


SUMMARY = {
    "input": {"description": "a tiny synthetic test of the figure script", "protocol": {"normal_load": 400}},
    "normal_force_target_N": 400.0,
    "raw_peak_shear_force_N": 245.3,
    "displacement_at_raw_peak_mm": 2.1,
}


def measured_ini(n=50):
    xs = [0.1 * i for i in range(n)]
    fs = [180.0 * (1 - math.exp(-x / 0.7)) for x in xs]
    vs = [-0.02 * x for x in xs]
    fmt = lambda v: ",".join(f"{x:.6f}" for x in v)  # noqa: E731
    return ("[Test Data]\nMachine=\"DST-1\"\n\n[Consolidation Stage]\nForce=\"1.0,2.0\"\n\n[Shearing Stage]\n"
            f"Rate of Shear Displacement=0.028578\nHorizontal Displacement=\"{fmt(xs)}\"\nForce=\"{fmt(fs)}\"\n"
            f"Vertical Displacement=\"{fmt(vs)}\"\n")


def calibration_files(folder, envelope=True, simulated=True, small=False):
    """calibration.json, fit.csv and history.csv of a synthetic calibration: three
    tests (one held out) and two parameters (one not identified), or with small
    one test and one parameter (quicker figures)."""
    tests = [("t1_180n", 180.0, False, 0.031), ("t2_450n", 450.0, False, 0.024), ("t6_720n", 720.0, True, 0.058)]
    if small:
        tests = tests[:1]
    cal = {
        "description": "synthetic calibration for the figure test",
        "parameters": [
            {"name": "friction", "unit": "-", "value": 0.52, "interval_90": [0.47, 0.58], "identified": True,
             "bounds": [0.2, 1.0]},
            {"name": "bond_radius", "unit": "m", "value": 9e-4, "interval_90": [5e-4, 1.4e-3], "identified": False,
             "bounds": [3e-4, 1.5e-3]},
        ],
        "tests": [{"name": n, "file": n + ".ini", "held_out": h, "normal_load_N": load, "replicates": 3, "nrmse": e}
                  for n, load, h, e in tests],
    }
    if envelope:
        cal["strength_envelope"] = {"measured": {"cohesion_Pa": 4100.0, "cohesion_interval_90_Pa": [1200.0, 7000.0],
                                                 "friction_angle_deg": 31.5,
                                                 "friction_angle_interval_90_deg": [29.8, 33.1]}}
        if simulated:
            cal["strength_envelope"]["simulated"] = {"cohesion_Pa": 5200.0, "friction_angle_deg": 30.2,
                                                     "cohesion_interval_90_Pa": [3000.0, 7400.0],
                                                     "friction_angle_interval_90_deg": [29.0, 31.4], "seed_sets": 3}
    fit = ["test,held_out,shear_displacement_mm,measured_shear_force_N,simulated_mean_shear_force_N,"
           "simulated_min_shear_force_N,simulated_max_shear_force_N,replicates"]
    for name, load, held, _ in tests:
        for i in range(40):
            d = 0.1 * i
            m = 0.6 * load * (1 - math.exp(-d / 0.6))
            s = 0.58 * load * (1 - math.exp(-d / 0.5))
            fit.append(f"{name},{int(held)},{d:.4f},{m:.5g},{s:.5g},{0.95 * s:.5g},{1.05 * s:.5g},3")
    hist = ["index,kind,round,packing_seed,attempts,status,friction,bond_radius_m,misfit"]
    for i in range(14):
        kind = "design" if i < 6 else "acquisition" if i < 11 else "replicate"
        status = "failed" if i == 4 else "ok"
        misfit = "" if status == "failed" else f"{0.5 * math.exp(-0.25 * i) + 0.01:.6g}"
        hist.append(f"{i},{kind},{0 if i < 6 else 1},{1 + i % 4},1,{status},{0.2 + 0.05 * i:.4g},"
                    f"{3e-4 + 8e-5 * i:.4g},{misfit}")
    if small:
        cal["parameters"] = cal["parameters"][:1]
        hist = [",".join(r.split(",")[:7] + r.split(",")[8:]) for r in hist]
    write(os.path.join(folder, "calibration.json"), json.dumps(cal, indent=2))
    write(os.path.join(folder, "fit.csv"), "\n".join(fit) + "\n")
    write(os.path.join(folder, "history.csv"), "\n".join(hist) + "\n")


def write(path, text):
    with open(path, "w") as f:
        f.write(text)


class Base(unittest.TestCase):
    def setUp(self):
        self.tmp = tempfile.mkdtemp(prefix="shearlab_plots_")
        self.addCleanup(shutil.rmtree, self.tmp, ignore_errors=True)

    def path(self, *parts):
        return os.path.join(self.tmp, *parts)

    def assert_png(self, path, width=(600, 2600), height=(400, 3000)):
        self.assertTrue(os.path.isfile(path), f"{path} was not written")
        self.assertGreater(os.path.getsize(path), 10_000, f"{path}: suspiciously small")
        w, h = png_size(path)
        self.assertTrue(width[0] <= w <= width[1], f"{path}: width {w} px outside {width}")
        self.assertTrue(height[0] <= h <= height[1], f"{path}: height {h} px outside {height}")

    def assert_all_fail(self, cases):
        """cases: [(command, [strings the message must contain])], run at once;
        each exits non-zero, without a traceback, naming what it should."""
        for (command, names), r in zip(cases, run_all(*[c for c, _ in cases])):
            where = " ".join(os.path.basename(str(a)) for a in command)
            self.assertNotEqual(r.returncode, 0, f"{where}: exit 0 on a bad input; stdout: {r.stdout}")
            self.assertNotIn("Traceback", r.stderr, f"{where}: {r.stderr}")
            for n in names:
                self.assertIn(n, r.stderr, f"{where}: the message does not name {n!r}: {r.stderr}")


class PlotShear(Base):
    def make_out(self, name="out", ring=True):
        out = self.path(name)
        os.makedirs(out)
        write(os.path.join(out, "curve.csv"), shear_curve(ring=ring))
        write(os.path.join(out, "summary.json"), json.dumps(SUMMARY))
        return out

    def test_draws_the_figures(self):
        # both cases at once (each run is mostly matplotlib's start-up and drawing)
        out = self.make_out()
        older = self.make_out("older", ring=False)  # a curve.csv without ring_shear_force_N
        ini = self.path("1_180N.ini")
        write(ini, measured_ini())
        csv_path = self.path("m.csv")
        write(csv_path, "horizontal_displacement_mm,shear_force_N\n0,0\n1,100\n2,150\n3,140\n")
        png_csv = self.path("figs", "csv.png")
        results = run_all([PLOT_SHEAR, out, "--measured", ini],
                          [PLOT_SHEAR, older, "--measured", csv_path, "--out", png_csv])
        for r, png in zip(results, [os.path.join(out, "shear.png"), png_csv]):
            self.assertEqual(r.returncode, 0, f"{r.args}: {r.stderr}")
            self.assertIn(png, r.stdout)
            self.assert_png(png, (1000, 2000), (700, 1500))

    def broken(self, name, file, text):
        """An output folder whose file (curve.csv or summary.json) is text."""
        out = self.make_out(name)
        write(os.path.join(out, file), text)
        return out

    def test_bad_output_folders(self):
        lines = shear_curve().splitlines()
        fields = lines[5].split(",")
        fields[1] = "abc"
        text_in_number = "\n".join(lines[:5] + [",".join(fields)] + lines[6:]) + "\n"
        no_summary = self.make_out("no_summary")
        os.remove(os.path.join(no_summary, "summary.json"))
        no_curve = self.make_out("no_curve")
        os.remove(os.path.join(no_curve, "curve.csv"))
        missing = self.path("nowhere")
        self.assert_all_fail([
            ([PLOT_SHEAR, missing], [missing, "no such folder"]),
            ([PLOT_SHEAR, no_summary], ["no_summary/summary.json", "no such file"]),
            ([PLOT_SHEAR, no_curve], ["no_curve/curve.csv", "no such file"]),
            ([PLOT_SHEAR, self.broken("column", "curve.csv", shear_curve().replace("normal_force_N", "normal_N", 1))],
             ["column/curve.csv", "normal_force_N"]),
            ([PLOT_SHEAR, self.broken("text", "curve.csv", text_in_number)], ["text/curve.csv:6", "abc"]),
            ([PLOT_SHEAR, self.broken("empty", "curve.csv", "")], ["empty/curve.csv", "empty"]),
            ([PLOT_SHEAR, self.broken("header", "curve.csv", CURVE_HEADER + "\n")],
             ["header/curve.csv", "no data rows"]),
            ([PLOT_SHEAR, self.broken("json", "summary.json", '{"raw_peak_shear_force_N": 12,')],
             ["json/summary.json", "malformed JSON"]),
        ])

    def test_bad_measured_files(self):
        out = self.make_out()
        bad_number, no_stage = self.path("bad.ini"), self.path("nostage.ini")
        write(bad_number, measured_ini().replace("Force=\"", "Force=\"x7,", 2))
        write(no_stage, "[Test Data]\nMachine=\"DST-1\"\n")
        no_column = self.path("m.csv")
        write(no_column, "displacement,shear_force_N\n0,0\n1,1\n")
        self.assert_all_fail([
            ([PLOT_SHEAR, out, "--measured", self.path("none.csv")], ["none.csv", "no such file"]),
            ([PLOT_SHEAR, out, "--measured", bad_number], ["bad.ini", "x7", "Shearing Stage"]),
            ([PLOT_SHEAR, out, "--measured", no_stage], ["nostage.ini", "no section [Shearing Stage]"]),
            ([PLOT_SHEAR, out, "--measured", no_column], ["m.csv", "horizontal_displacement_mm"]),
        ])


class PlotCalibration(Base):
    def make_dir(self, name, **kw):
        d = self.path(name)
        os.makedirs(d)
        calibration_files(d, **kw)
        return d

    def test_draws_the_figures(self):
        full = self.make_dir("full")
        bare = self.make_dir("bare", envelope=False, small=True)
        measured = self.make_dir("measured", simulated=False, small=True)
        figs = self.path("figs")
        results = run_all([PLOT_CALIBRATION, full, "--out-dir", figs], [PLOT_CALIBRATION, bare],
                          [PLOT_CALIBRATION, measured])
        for r in results:
            self.assertEqual(r.returncode, 0, f"{r.args}: {r.stderr}")
        for name in ("fit.png", "history.png", "envelope.png"):
            self.assert_png(os.path.join(figs, name))
        # without a strength envelope: no envelope.png; figures in DIR by default
        self.assert_png(os.path.join(bare, "fit.png"))
        self.assert_png(os.path.join(bare, "history.png"))
        self.assertFalse(os.path.exists(os.path.join(bare, "envelope.png")))
        # the measured line only
        self.assert_png(os.path.join(measured, "envelope.png"))

    def edited(self, name, file, edit):
        """A calibration folder whose file is edit(its text)."""
        d = self.make_dir(name, small=True)
        with open(os.path.join(d, file)) as f:
            text = f.read()
        write(os.path.join(d, file), edit(text))
        return d

    def test_bad_inputs(self):
        missing = self.path("nowhere")
        cases = [([PLOT_CALIBRATION, missing], [missing, "no such folder"])]
        for name in ("history.csv", "fit.csv", "calibration.json"):
            d = self.make_dir("no_" + name, small=True)
            os.remove(os.path.join(d, name))
            cases.append(([PLOT_CALIBRATION, d], [f"no_{name}/{name}", "no such file"]))

        def text_in_number(text):
            lines = text.splitlines()
            lines[3] = lines[3].replace(",1,ok,", ",1,ok,zero_point_two", 1)
            return "\n".join(lines) + "\n"

        def envelope(text):
            cal = json.loads(text)
            cal["strength_envelope"] = {"measured": {"cohesion_Pa": "high", "friction_angle_deg": 30}}
            return json.dumps(cal)

        cases += [
            ([PLOT_CALIBRATION, self.edited("fit_col", "fit.csv",
                                            lambda t: t.replace("simulated_max_shear_force_N", "sim_max", 1))],
             ["fit_col/fit.csv", "simulated_max_shear_force_N"]),
            ([PLOT_CALIBRATION, self.edited("hist_col", "history.csv", lambda t: t.replace("friction", "mu", 1))],
             ["hist_col/history.csv", "friction"]),
            ([PLOT_CALIBRATION, self.edited("text", "history.csv", text_in_number)],
             ["text/history.csv:4", "zero_point_two"]),
            ([PLOT_CALIBRATION, self.edited("empty", "fit.csv", lambda t: "")], ["empty/fit.csv", "empty"]),
            ([PLOT_CALIBRATION, self.edited("json", "calibration.json", lambda t: '{"tests": [}')],
             ["json/calibration.json", "malformed JSON"]),
            ([PLOT_CALIBRATION, self.edited("params", "calibration.json",
                                            lambda t: t.replace('"parameters": [', '"parameters": 3, "x": [', 1))],
             ["params/calibration.json", "parameters"]),
            ([PLOT_CALIBRATION, self.edited("envelope", "calibration.json", envelope)],
             ["envelope/calibration.json", "cohesion_Pa"]),
        ]
        self.assert_all_fail(cases)


def loop_files(folder, decision="effect"):
    """report.json and curves.csv of a synthetic loop: two tests, the model
    before missing a seating slack of 0.4 mm, the model after with it."""
    import math as m
    rows = ["test,shear_displacement_mm,measured_shear_force_N,model_before_shear_force_N,"
            "model_after_shear_force_N,residual_before_N,residual_after_N"]
    for name, scale in (("t1_180n", 1.0), ("t2_450n", 2.2)):
        for i in range(80):
            x = 0.05 * i
            true = scale * 150.0 * (1.0 - m.exp(-x / 0.6))
            meas = scale * 150.0 * (1.0 - m.exp(-max(0.0, x - 0.4) / 0.6)) + 2.0 * m.sin(7.0 * i)
            after = scale * 150.0 * (1.0 - m.exp(-max(0.0, x - 0.38) / 0.6))
            rows.append(f"{name},{x:.4f},{meas:.6g},{true:.6g},{after:.6g},{meas - true:.6g},{meas - after:.6g}")
    write(os.path.join(folder, "curves.csv"), "\n".join(rows) + "\n")
    report = {"decision": decision, "effect": "seating_slack" if decision == "effect" else None,
              "error_before": {"nrmse": 0.086}, "error_after": {"nrmse": 0.028 if decision == "effect" else 0.086}}
    write(os.path.join(folder, "report.json"), json.dumps(report))


class PlotLoop(Base):
    def make_dir(self, name, **kw):
        d = self.path(name)
        os.makedirs(d)
        loop_files(d, **kw)
        return d

    def test_draws_the_figures(self):
        full = self.make_dir("full")
        none = self.make_dir("none", decision="none")
        figs = self.path("figs")
        for r in run_all([PLOT_LOOP, full, "--out-dir", figs], [PLOT_LOOP, none]):
            self.assertEqual(r.returncode, 0, f"{r.args}: {r.stderr}")
        for name in ("loop_curves.png", "loop_residual.png"):
            self.assert_png(os.path.join(figs, name))
            self.assert_png(os.path.join(none, name))

    def edited(self, name, file, edit):
        d = self.make_dir(name)
        with open(os.path.join(d, file)) as f:
            text = f.read()
        write(os.path.join(d, file), edit(text))
        return d

    def test_bad_inputs(self):
        missing = self.path("nowhere")
        def not_increasing(t):
            lines = t.split("\n")
            lines[3], lines[4] = lines[4], lines[3]
            return "\n".join(lines)
        cases = [
            ([PLOT_LOOP, missing], ["nowhere", "no such folder"]),
            ([PLOT_LOOP, self.edited("decision", "report.json", lambda t: t.replace('"effect"', '"maybe"', 1))],
             ["decision/report.json", "maybe"]),
            ([PLOT_LOOP, self.edited("nrmse", "report.json", lambda t: t.replace('"nrmse": 0.086', '"nrmse": "x"', 1))],
             ["nrmse/report.json", "error_before.nrmse"]),
            ([PLOT_LOOP, self.edited("col", "curves.csv", lambda t: t.replace("residual_after_N", "r_after", 1))],
             ["col/curves.csv", "residual_after_N"]),
            ([PLOT_LOOP, self.edited("order", "curves.csv", not_increasing)],
             ["order/curves.csv", "t1_180n", "increase"]),
            ([PLOT_LOOP, self.edited("text", "curves.csv", lambda t: t.replace(",0.0500,", ",zero.05,", 1))],
             ["text/curves.csv:3", "zero.05"]),
        ]
        self.assert_all_fail(cases)


def bond_regime_dir(folder, seeds=(1, 2, 3)):
    """study.json, results.csv and curves/ of a synthetic 3 x 2 x 2 grid over
    bond radius x strength x stiffness. At the high strength the peak force
    grows with the radius squared (a clear effect, small seed noise); at the
    low strength it does not depend on the radius (seed noise only). The
    stiffness changes nothing but the broken bonds."""
    radii, strengths, stiffnesses = [5e-4, 1e-3, 1.5e-3], [1e4, 1e8], [9.5e6, 7e9]
    params = [{"name": "bond_radius", "unit": "m"}, {"name": "bond_strength", "unit": "Pa"},
              {"name": "bond_stiffness", "unit": "N/m^3"}]
    os.makedirs(os.path.join(folder, "curves"))
    head = ("case_id,status,seed,bond_radius_m,bond_strength_Pa,bond_stiffness_N_per_m3,peak_shear_force_N,"
            "displacement_at_peak_mm,bonds_broken,bonds_total,curve_type")
    rows, cases = [head], []
    noise = {1: -1.0, 2: 0.3, 3: 0.7}
    for k in stiffnesses:
        for st in strengths:
            for i_r, rb in enumerate(radii):
                for sd in seeds:
                    cid = f"r{rb:g}_s{st:g}_k{k:g}_s{sd}"
                    peak = (150.0 + 4e7 * rb * rb + 2.0 * noise[sd]) if st > 1e6 else 200.0 + 15.0 * noise[sd] + 2.0 * (i_r % 2)
                    broken = 0 if st > 1e6 else (1500 if k > 1e9 else 700)
                    peaked = st > 1e6
                    d_peak = 6.0 if peaked else 15.0
                    rows.append(f"{cid},ok,{sd},{rb},{st},{k},{peak:.6g},{d_peak},{broken},1550,"
                                f"{'peaked' if peaked else 'asymptotic'}")
                    cases.append({"id": cid, "seed": sd, "sweeps": [], "values": [rb, st, k]})
                    lines = ["shear_displacement_mm,shear_force_N,shear_force_smoothed_N"]
                    for i in range(61):
                        d = 0.25 * i
                        f = peak * (1.0 - math.exp(-d / 1.5))
                        if peaked:
                            f *= 1.0 - 0.2 * max(0.0, d - d_peak) / 9.0
                        lines.append(f"{d:.3f},{f + 3.0 * math.sin(3.1 * i):.5g},{f:.5g}")
                    write(os.path.join(folder, "curves", cid + ".csv"), "\n".join(lines) + "\n")
    rows.append("r_failed,failed,1,5e-4,1e4,9.5e6,,,,,")
    write(os.path.join(folder, "results.csv"), "\n".join(rows) + "\n")
    write(os.path.join(folder, "study.json"), json.dumps({"design": "grid", "parameters": params, "cases": cases}))


class PlotBondRegime(Base):
    def make_dir(self, name):
        d = self.path(name)
        os.makedirs(d)
        bond_regime_dir(d)
        return d

    def test_draws_the_map_and_its_tables(self):
        d = self.make_dir("regime")
        figs, table = self.path("figs"), self.path("regime.md")
        r = run(PLOT_BOND_REGIME, d, "--out", figs, "--table", table)
        self.assertEqual(r.returncode, 0, r.stderr)
        for name in ("bond_regime_peak_vs_x.png", "bond_regime_curves.png"):
            self.assert_png(os.path.join(figs, name), (800, 2600), (600, 3000))
        self.assert_png(os.path.join(figs, "bond_regime_maps.png"), (600, 2600), (400, 3000))
        with open(table) as f:
            text = f.read()
        regions = {}
        for line in text.splitlines():
            cells = [c.strip() for c in line.strip("|").split("|")]
            if len(cells) == 11 and cells[2] == "9":
                regions[(cells[0], cells[1])] = cells
        self.assertEqual(len(regions), 4, text)
        for k in ("9.5e6 N/m^3", "7e9 N/m^3"):
            strong, weak = regions[("1e8 Pa", k)], regions[("1e4 Pa", k)]
            # the radius effect is found where it is, and not where it is not
            self.assertEqual(strong[6], "significant", strong)
            self.assertGreater(float(strong[7]), 0.99, strong)
            self.assertEqual(strong[8], "9/9")
            self.assertEqual(weak[6], "negligible", weak)
            self.assertLess(float(weak[7]), 0.2, weak)
            self.assertEqual(weak[8], "0/9")
        self.assertTrue(regions[("1e4 Pa", "7e9 N/m^3")][10].startswith("97 %"), regions)
        self.assertTrue(regions[("1e8 Pa", "7e9 N/m^3")][10].startswith("0 %"), regions)

    def test_anova_p_value(self):
        # one-way ANOVA of {1: [1, 2, 3], 2: [4, 5, 6]}: F(1, 4) = 13.5, p = 0.0213116 (the two-sample t-test)
        import importlib.util
        spec = importlib.util.spec_from_file_location("plot_bond_regime", PLOT_BOND_REGIME)
        mod = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(mod)
        a = mod.anova({1.0: [1.0, 2.0, 3.0], 2.0: [4.0, 5.0, 6.0]}, 0.05, 2.0)
        self.assertAlmostEqual(a["p"], 0.021311641128756, places=9)
        self.assertAlmostEqual(a["ratio"], 3.0, places=12)
        self.assertEqual(a["verdict"], "significant")
        self.assertAlmostEqual(mod.f_sf(3.0, 2.0, 6.0), 0.125, places=12)  # P(F(2, 6) > 3) = (1 + 2*3/6)^-3
        # detected (p < 0.05) but small next to the scatter (ratio ~1.2 < 2): "small", as sensitivity.hpp
        small = mod.anova({1.0: [0.0, 1.0] * 10, 2.0: [0.6, 1.6] * 10}, 0.05, 2.0)
        self.assertLess(small["p"], 0.01)
        self.assertLess(small["ratio"], 2.0)
        self.assertEqual(small["verdict"], "small")
        self.assertEqual(mod.anova({1.0: [0.0, 1.0] * 10, 2.0: [0.6, 1.6] * 10}, 0.05, 1.0)["verdict"], "significant")
        self.assertEqual(mod.anova({1.0: [1.0, 2.0, 3.0], 2.0: [1.5, 2.5, 3.5]}, 0.05, 2.0)["verdict"], "negligible")

    def test_bad_inputs(self):
        missing = self.path("nowhere")
        no_results = self.make_dir("no_results")
        os.remove(os.path.join(no_results, "results.csv"))

        def edited(name, file, edit):
            d = self.make_dir(name)
            with open(os.path.join(d, file)) as f:
                text = f.read()
            write(os.path.join(d, file), edit(text))
            return d

        self.assert_all_fail([
            ([PLOT_BOND_REGIME, missing], [missing, "no such folder"]),
            ([PLOT_BOND_REGIME, no_results], ["no_results/results.csv", "no such file"]),
            ([PLOT_BOND_REGIME, edited("col", "results.csv", lambda t: t.replace("bonds_total", "bonds", 1))],
             ["col/results.csv", "bonds_total"]),
            ([PLOT_BOND_REGIME, edited("text", "results.csv", lambda t: t.replace(",ok,1,0.0005,", ",ok,1,half,", 1))],
             ["text/results.csv:2", "half"]),
            ([PLOT_BOND_REGIME, edited("json", "study.json", lambda t: t[:-3])], ["json/study.json", "malformed JSON"]),
            ([PLOT_BOND_REGIME, self.make_dir("param"), "--x", "bond_width"], ["param/study.json", "bond_width"]),
        ])


if __name__ == "__main__":
    unittest.main()
