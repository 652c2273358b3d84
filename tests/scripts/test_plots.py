#!/usr/bin/env python3
"""The figure scripts on tiny synthetic inputs (ctest Scripts.Plots, label unit).

Each script is run with this interpreter (sys.executable; ctest passes the one
CMake found with matplotlib) on inputs written to a temporary folder: it exits
0 and writes PNG files of sensible size (signature, > 10 kB, width and height
from the IHDR chunk within bounds). Bad inputs (missing folder or file, missing
column, text in a number, empty CSV, malformed JSON or .ini, truncated or
malformed .vtp) exit non-zero with a message naming the file.

ShearRunFigures runs a tiny shear test through $SHEARLAB_BINARY (ctest passes
the build's shearlab; without it those tests are skipped, saying so) with
--vtk-every and --plot: both figures (shear.png, bonds_at_peak.png) are drawn
from a real run, and --plot without a usable Python fails after the run with
the outputs kept. When VTK's Python module (Debian python3-vtk9) is there, the
series is also read with VTK's own vtkXMLPolyDataReader and compared with
render_bonds.py's decoder; without it that test is skipped, saying so.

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
RENDER_BONDS = os.path.join(ROOT, "scripts", "render_bonds.py")
STUDY_REPORT = os.path.join(ROOT, "scripts", "study_report.py")
# the shearlab executable for the tiny runs (ctest sets it; see ShearRunFigures)
SHEARLAB = os.environ.get("SHEARLAB_BINARY", "")
PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"

CURVE_HEADER = ("shear_displacement_mm,shear_force_N,normal_force_N,vertical_displacement_mm,bonds_intact,"
                "bonds_broken,time_s,lid_shear_force_N,lower_ring_force_N,particles_lost,ring_shear_force_N,"
                "bottom_shear_force_N,lid_tilt_moment_N_m,lid_tilt_deg")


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
            vals += [total - lid, 0.5 * total, 0.01, 0.3 * d]  # a lid that tilts as it shears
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


def loop_files(folder, decision="effect", vertical=False):
    """report.json and curves.csv of a synthetic loop: two tests, the model
    before missing a seating slack of 0.4 mm, the model after with it; with
    vertical, the three vertical columns (blank for the second test, which
    has no vertical channel)."""
    import math as m
    rows = ["test,shear_displacement_mm,measured_shear_force_N,model_before_shear_force_N,"
            "model_after_shear_force_N,residual_before_N,residual_after_N"
            + (",measured_vertical_displacement_mm,model_before_vertical_displacement_mm,"
               "model_after_vertical_displacement_mm" if vertical else "")]
    for name, scale in (("t1_180n", 1.0), ("t2_450n", 2.2)):
        for i in range(80):
            x = 0.05 * i
            true = scale * 150.0 * (1.0 - m.exp(-x / 0.6))
            meas = scale * 150.0 * (1.0 - m.exp(-max(0.0, x - 0.4) / 0.6)) + 2.0 * m.sin(7.0 * i)
            after = scale * 150.0 * (1.0 - m.exp(-max(0.0, x - 0.38) / 0.6))
            row = f"{name},{x:.4f},{meas:.6g},{true:.6g},{after:.6g},{meas - true:.6g},{meas - after:.6g}"
            if vertical:
                row += (f",{0.1 * max(0.0, x - 0.4):.6g},{0.1 * x:.6g},{0.1 * max(0.0, x - 0.38):.6g}"
                        if name == "t1_180n" else ",,,")
            rows.append(row)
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

    def test_draws_the_vertical_row(self):
        # a second row of panels when the curves carry the vertical displacement
        plain = self.make_dir("plain")
        vert = self.make_dir("vert", vertical=True)
        for r in run_all([PLOT_LOOP, plain], [PLOT_LOOP, vert]):
            self.assertEqual(r.returncode, 0, f"{r.args}: {r.stderr}")

        def height(path):
            self.assert_png(path)
            with open(path, "rb") as f:
                head = f.read(24)
            return int.from_bytes(head[20:24], "big")  # IHDR: width, then height

        h_plain = height(os.path.join(plain, "loop_curves.png"))
        h_vert = height(os.path.join(vert, "loop_curves.png"))
        self.assertGreater(h_vert, 1.8 * h_plain, "the vertical row is missing")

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


def vtp_bytes(points, lines, cells, header="UInt64", order="<", field=None, drop=None):
    """A VTK XML PolyData file written here, independently of the C++ writer:
    points (n, 3), lines [(a, b)], cells {name: (vtk type, values)}; every array
    appended raw with a size header of the given type and byte order."""
    codes = {"Float64": "d", "Int64": "q", "UInt8": "B", "Int32": "i"}
    hcode = {"UInt64": "Q", "UInt32": "I"}[header]
    block = b""
    tags = {}

    def add(name, vtk_type, values, comps=1):
        nonlocal block
        data = struct.pack(order + codes[vtk_type] * len(values), *values)
        tags[name] = (f'<DataArray type="{vtk_type}" Name="{name}" NumberOfComponents="{comps}" '
                      f'format="appended" offset="{len(block)}"/>')
        block += struct.pack(order + hcode, len(data)) + data

    for name, (t, v) in cells.items():
        add(name, t, v)
    add("Points", "Float64", [c for p in points for c in p], 3)
    add("connectivity", "Int64", [i for ln in lines for i in ln])
    add("offsets", "Int64", [2 * (k + 1) for k in range(len(lines))])
    for name in drop or ():
        tags.pop(name, None)
    fd = "".join(f'<DataArray type="Float64" Name="{k}" NumberOfTuples="1" format="ascii">{v!r}</DataArray>'
                 for k, v in (field or {}).items())
    head = (f'<?xml version="1.0"?>\n<VTKFile type="PolyData" version="1.0" '
            f'byte_order="{"LittleEndian" if order == "<" else "BigEndian"}" header_type="{header}">\n'
            f'<PolyData><FieldData>{fd}</FieldData>'
            f'<Piece NumberOfPoints="{len(points)}" NumberOfVerts="0" NumberOfLines="{len(lines)}" '
            f'NumberOfStrips="0" NumberOfPolys="0"><PointData></PointData><CellData>'
            + "".join(tags[n] for n in cells if n in tags) + "</CellData><Points>" + tags.get("Points", "")
            + "</Points><Lines>" + tags.get("connectivity", "") + tags.get("offsets", "")
            + '</Lines></Piece></PolyData>\n<AppendedData encoding="raw">\n_')
    return head.encode() + block + b"\n</AppendedData>\n</VTKFile>\n"


def bond_field(n=400, seed=3):
    """Points and lines of n bonds in a 60 x 30 mm box, forces largest near the
    shear plane (z = 12.7 mm), a third of the bonds there broken."""
    import random

    rng = random.Random(seed)
    pts, lines, fn, ft, intact = [], [], [], [], []
    for k in range(n):
        x, y, z = rng.uniform(-28e-3, 28e-3), rng.uniform(-28e-3, 28e-3), rng.uniform(2e-3, 26e-3)
        d = [rng.uniform(-4e-3, 4e-3) for _ in range(3)]
        pts += [(x, y, z), (x + d[0], y + d[1], z + d[2])]
        lines.append((2 * k, 2 * k + 1))
        near = math.exp(-((z - 12.7e-3) / 3e-3) ** 2)
        broken = near > 0.5 and rng.random() < 0.6
        intact.append(0 if broken else 1)
        fn.append(0.0 if broken else rng.gauss(5.0, 20.0) * (0.2 + near))
        ft.append(0.0 if broken else abs(rng.gauss(0.0, 10.0)) * (0.2 + near))
    cells = {"bond_id": ("Int64", list(range(n))), "intact": ("UInt8", intact), "normal_force_N": ("Float64", fn),
             "shear_force_N": ("Float64", ft)}
    return pts, lines, cells


class StudyReport(Base):
    """study_report.py names the failed cases (their levels are missing from the
    table) and prints the fits' warnings (a parameter confounded with another)."""

    def test_failed_cases_and_fit_warnings(self):
        d = os.path.join(self.tmp, "study")
        os.makedirs(d)
        cols = ("parameter,parameter_unit,metric,levels,seeds,observations,parameter_min,parameter_max,mean_at_min,"
                "mean_at_max,grand_mean,relative_change_pct,signed_change_pct,seed_scatter_pct,"
                "min_detectable_effect_metric_unit,min_detectable_effect_pct,effect_to_scatter_ratio,f_statistic,"
                "p_value,verdict")
        write(os.path.join(d, "sensitivity.csv"),
              cols + "\nshear_modulus,Pa,peak_shear_force_N,2,2,4,1.488e7,3e7,150,190,170,23.5,23.5,3,9,5.3,7.8,40,"
                     "0.02,significant\n")
        write(os.path.join(d, "fits.json"), json.dumps({"fits": [
            {"parameter": "shear_modulus", "parameter_unit": "Pa", "metric": "peak_shear_force_N", "degree": 1,
             "x": [1, 2, 3], "y": [1, 2, 3], "fit": None, "skipped": "3 points",
             "warning": "shear_modulus and bond_radius are correlated (r = 0.98)"}]}))
        write(os.path.join(d, "results.csv"),
              "case_id,status,seed\nshear_modulus=1e5_s1,failed,1\nshear_modulus=3e7_s1,ok,1\n")
        r = subprocess.run([sys.executable, STUDY_REPORT, d], capture_output=True, text=True)
        self.assertEqual(r.returncode, 0, r.stderr)
        self.assertIn("Failed cases (1, not in the table above", r.stdout)
        self.assertIn("shear_modulus=1e5_s1", r.stdout)
        self.assertNotIn("shear_modulus=3e7_s1.", r.stdout)
        self.assertIn("Warning: shear_modulus and bond_radius are correlated (r = 0.98).", r.stdout)


class RenderBonds(Base):
    FIELD = {"TIME": 0.71, "shear_displacement_m": 0.0021, "shear_force_N": 245.3, "shear_plane_z_m": 0.0127}

    def make_vtp(self, name, **kw):
        pts, lines, cells = bond_field()
        path = self.path(name)
        with open(path, "wb") as f:
            f.write(vtp_bytes(pts, lines, cells, field=self.FIELD, **kw))
        return path

    def test_draws_the_figures(self):
        le = self.make_vtp("le.vtp")
        be = self.make_vtp("be32.vtp", header="UInt32", order=">")  # big-endian, UInt32 headers
        hidden = self.path("figs", "hidden.png")
        results = run_all([RENDER_BONDS, le], [RENDER_BONDS, be, "--broken", "hide", "--out", hidden],
                          [RENDER_BONDS, le, "--slab-mm", "20", "--out", self.path("slab.png")])
        for r, png in zip(results, [self.path("le.png"), hidden, self.path("slab.png")]):
            self.assertEqual(r.returncode, 0, f"{r.args}: {r.stderr}")
            self.assertIn(png, r.stdout)
            self.assert_png(png, (800, 1300), (500, 1500))
        # the decoder reads both byte orders and header types to the same values
        sys.path.insert(0, os.path.join(ROOT, "scripts"))
        import render_bonds

        a, b = render_bonds.read_vtp(le), render_bonds.read_vtp(be)
        pts, lines, cells = bond_field()
        self.assertEqual(a["points"].shape, (2 * len(lines), 3))
        self.assertEqual(a["points"].tolist(), [list(p) for p in pts])
        self.assertEqual(b["points"].tolist(), a["points"].tolist())
        for name, (_, values) in cells.items():
            self.assertEqual(a["cell"][name].tolist(), [float(v) for v in values], name)
            self.assertEqual(b["cell"][name].tolist(), a["cell"][name].tolist(), name)
        self.assertEqual(a["field"], self.FIELD)

    def test_bad_inputs(self):
        good = self.make_vtp("good.vtp")
        with open(good, "rb") as f:
            raw = f.read()
        trunc = self.path("trunc.vtp")
        with open(trunc, "wb") as f:
            f.write(raw[:len(raw) // 2])
        garbage = self.path("garbage.vtp")
        write(garbage, "this is not XML <<<")
        no_fn = self.make_vtp("no_fn.vtp", drop=["normal_force_N"])
        no_lines = self.make_vtp("no_lines.vtp", drop=["connectivity", "offsets"])
        bad_header = self.path("bad_header.vtp")
        with open(bad_header, "wb") as f:
            f.write(raw.replace(b'header_type="UInt64"', b'header_type="UInt16"'))
        wrong_count = self.path("wrong_count.vtp")
        with open(wrong_count, "wb") as f:
            f.write(raw.replace(b'NumberOfLines="400"', b'NumberOfLines="401"'))
        missing = self.path("nowhere.vtp")
        self.assert_all_fail([
            ([RENDER_BONDS, missing], [missing, "no such file"]),
            ([RENDER_BONDS, trunc], ["trunc.vtp", "truncated"]),
            ([RENDER_BONDS, garbage], ["garbage.vtp", "malformed"]),
            ([RENDER_BONDS, no_fn], ["no_fn.vtp", "normal_force_N"]),
            ([RENDER_BONDS, no_lines], ["no_lines.vtp", "Lines"]),
            ([RENDER_BONDS, bad_header], ["bad_header.vtp", "header_type"]),
            ([RENDER_BONDS, wrong_count], ["wrong_count.vtp", "NumberOfLines"]),
            ([RENDER_BONDS, good, "--broken", "grey"], ["--broken", "grey"]),
        ])


# A tiny bonded run: 91 spheres of 4-5 mm, 2 mm of travel recorded every 0.1 mm (about 1 s).
TINY = ["--set", "sample.radius.min=4e-3", "--set", "sample.radius.max=5e-3", "--set", "sample.height=0.025",
        "--set", "box.upper_ring_height=0.025", "--set", "protocol.time_step=2e-5",
        "--set", "protocol.settle_speed=1e-3", "--set", "protocol.reequilibrate_time=0.01",
        "--set", "protocol.load_hold_time=0.005", "--set", "protocol.max_displacement=0.002",
        "--set", "protocol.record_every=1e-4"]


@unittest.skipUnless(SHEARLAB and os.path.isfile(SHEARLAB),
                     "SHEARLAB_BINARY is not the shearlab executable (ctest sets it): no tiny run")
class ShearRunFigures(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.tmp = tempfile.mkdtemp(prefix="shearlab_run_figures_")
        cls.out = os.path.join(cls.tmp, "run")
        cls.bad = os.path.join(cls.tmp, "no_python")
        case = os.path.join(ROOT, "data", "cases", "calibrated.json")
        env = dict(os.environ, SHEARLAB_PYTHON=sys.executable)
        nopy = dict(os.environ, SHEARLAB_PYTHON=os.path.join(cls.tmp, "no-such-python3"))
        base = [SHEARLAB, "shear", case, "--quiet", "--no-cache", "--threads", "1"] + TINY
        procs = [subprocess.Popen(base + ["--out", cls.out, "--vtk-every", "0.5", "--plot"], env=env,
                                  stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True),
                 subprocess.Popen(base + ["--out", cls.bad, "--plot"], env=nopy,
                                  stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)]
        cls.results = [p.communicate(timeout=120) + (p.returncode,) for p in procs]

    @classmethod
    def tearDownClass(cls):
        shutil.rmtree(cls.tmp, ignore_errors=True)

    def test_plot_draws_both_figures(self):
        out, err, rc = self.results[0]
        self.assertEqual(rc, 0, err)
        for png, size in (("shear.png", ((1000, 2000), (700, 1500))), ("bonds_at_peak.png", ((800, 1300), (500, 1500)))):
            path = os.path.join(self.out, png)
            self.assertTrue(os.path.isfile(path), f"{path} was not drawn: {err}")
            self.assertGreater(os.path.getsize(path), 10_000, path)
            w, h = png_size(path)
            self.assertTrue(size[0][0] <= w <= size[0][1] and size[1][0] <= h <= size[1][1], f"{path}: {w} x {h}")

    def test_plot_without_python_keeps_the_outputs(self):
        out, err, rc = self.results[1]
        self.assertEqual(rc, 1, err)
        self.assertIn("--plot", err)
        self.assertIn("no-such-python3", err)
        self.assertIn("python3-matplotlib", err)
        self.assertIn(self.bad, err)
        self.assertIn("warning: --plot", err)  # said before the run too
        self.assertLess(err.index("warning: --plot"), err.index("the run's outputs are in"))
        for f in ("curve.csv", "summary.json", "bonds_at_peak.vtp"):
            self.assertTrue(os.path.isfile(os.path.join(self.bad, f)), f)
        self.assertFalse(os.path.exists(os.path.join(self.bad, "shear.png")))

    def test_bad_figure_options(self):
        # usage errors, before any run: exit 2 naming the option
        case = os.path.join(ROOT, "data", "cases", "calibrated.json")
        out = os.path.join(self.tmp, "never")
        missing = os.path.join(self.tmp, "no_such_test.ini")
        for extra, names in ((["--measured", missing], ["--measured", "--plot"]),
                             (["--plot", "--measured", missing], [missing, "no such file"]),
                             (["--vtk-every", "0"], ["--vtk-every", "> 0"]),
                             (["--vtk-every", "inf"], ["--vtk-every", "inf"])):
            r = subprocess.run([SHEARLAB, "shear", case, "--out", out] + extra, capture_output=True, text=True,
                               timeout=30)
            self.assertEqual(r.returncode, 2, f"{extra}: {r.stderr}")
            for n in names:
                self.assertIn(n, r.stderr, f"{extra}: {r.stderr}")
        self.assertFalse(os.path.exists(out))

    def test_stopped_run_leaves_a_valid_series(self):
        # frames every record of a longer tiny run, killed (SIGKILL) once bonds.pvd
        # lists 3 frames: both .pvd files parse and list only complete frames
        import signal
        import time
        import xml.etree.ElementTree as ET

        sys.path.insert(0, os.path.join(ROOT, "scripts"))
        import render_bonds

        out = os.path.join(self.tmp, "stopped")
        case = os.path.join(ROOT, "data", "cases", "calibrated.json")
        longer = [a.replace("max_displacement=0.002", "max_displacement=0.012") for a in TINY]
        p = subprocess.Popen([SHEARLAB, "shear", case, "--quiet", "--no-cache", "--threads", "1", "--out", out,
                              "--vtk-every", "0.1"] + longer, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        pvd = os.path.join(out, "bonds.pvd")
        t0 = time.monotonic()
        try:
            while time.monotonic() - t0 < 60 and p.poll() is None:
                if os.path.isfile(pvd):
                    with open(pvd) as f:
                        if f.read().count("<DataSet") >= 3:
                            break
                time.sleep(0.005)
        finally:
            p.send_signal(signal.SIGKILL)
            p.wait()
        self.assertEqual(p.returncode, -signal.SIGKILL, "the run ended before it could be stopped")
        for name in ("bonds.pvd", "particles.pvd"):
            root = ET.parse(os.path.join(out, name)).getroot()
            files = [os.path.join(out, d.get("file")) for d in root.iter("DataSet")]
            self.assertGreaterEqual(len(files), 2 if name == "particles.pvd" else 3, name)
            for path in files:
                v = render_bonds.read_vtp(path) if name == "bonds.pvd" else None
                if v is not None:
                    self.assertGreater(len(v["offsets"]), 0, path)
                self.assertTrue(os.path.isfile(path), path)
        self.assertFalse(os.path.exists(os.path.join(out, "summary.json")))

    def series(self):
        """[(timestep, path)] of bonds.pvd."""
        import xml.etree.ElementTree as ET

        root = ET.parse(os.path.join(self.out, "bonds.pvd")).getroot()
        return [(float(d.get("timestep")), os.path.join(self.out, d.get("file"))) for d in root.iter("DataSet")]

    def test_series_and_peak(self):
        sys.path.insert(0, os.path.join(ROOT, "scripts"))
        import render_bonds

        frames = self.series()
        self.assertEqual([round(t, 9) for t, _ in frames], [0.0, 0.5, 1.0, 1.5, 2.0])
        with open(os.path.join(self.out, "summary.json")) as f:
            summary = json.load(f)
        for t, path in frames:
            v = render_bonds.read_vtp(path)
            self.assertEqual(v["field"]["shear_displacement_m"] * 1e3, t)
            self.assertEqual(len(v["offsets"]), summary["bonds"]["total"])
        last = render_bonds.read_vtp(frames[-1][1])
        self.assertEqual(int(last["cell"]["intact"].sum()), summary["bonds"]["intact"])
        peak = render_bonds.read_vtp(os.path.join(self.out, "bonds_at_peak.vtp"))
        self.assertEqual(peak["field"]["shear_force_N"], summary["raw_peak_shear_force_N"])
        self.assertEqual(peak["field"]["shear_displacement_m"] * 1e3, summary["displacement_at_raw_peak_mm"])

    def test_vtk_reads_the_series(self):
        try:
            import vtk
            from vtk.util.numpy_support import vtk_to_numpy
        except ImportError:
            self.skipTest("no VTK Python module (Debian python3-vtk9): the series is not read with VTK's reader")
        sys.path.insert(0, os.path.join(ROOT, "scripts"))
        import render_bonds

        for _, path in self.series() + [(0, os.path.join(self.out, "bonds_at_peak.vtp"))]:
            r = vtk.vtkXMLPolyDataReader()
            r.SetFileName(path)
            r.Update()
            self.assertEqual(r.GetErrorCode(), 0, path)
            d = r.GetOutput()
            mine = render_bonds.read_vtp(path)
            self.assertEqual(d.GetNumberOfLines(), len(mine["offsets"]), path)
            self.assertEqual(vtk_to_numpy(d.GetPoints().GetData()).tolist(), mine["points"].tolist(), path)
            for name in ("normal_force_N", "shear_force_N", "intact", "bond_radius_m"):
                self.assertEqual(vtk_to_numpy(d.GetCellData().GetArray(name)).astype(float).tolist(),
                                 mine["cell"][name].tolist(), f"{path}: {name}")
            self.assertEqual(d.GetFieldData().GetArray("TIME").GetValue(0), mine["field"]["TIME"], path)
        particles = os.path.join(self.out, "frames", "particles_000004.vtp")
        r = vtk.vtkXMLPolyDataReader()
        r.SetFileName(particles)
        r.Update()
        d = r.GetOutput()
        self.assertGreater(d.GetNumberOfPoints(), 50)
        self.assertEqual(d.GetNumberOfVerts(), d.GetNumberOfPoints())
        for name, comps in (("radius", 1), ("velocity", 3), ("force", 3), ("angular_velocity", 3), ("id", 1)):
            a = d.GetPointData().GetArray(name)
            self.assertIsNotNone(a, name)
            self.assertEqual(a.GetNumberOfComponents(), comps, name)
        radius = vtk_to_numpy(d.GetPointData().GetArray("radius"))
        self.assertTrue(((radius >= 4e-3) & (radius <= 5e-3)).all())


if __name__ == "__main__":
    unittest.main()
