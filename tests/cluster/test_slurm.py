#!/usr/bin/env python3
"""Studies, calibrations and the effect loop on a real Slurm cluster (tests/cluster/slurm_harness.sh
starts it and points SLURM_CONF at it):

    tests/cluster/slurm_harness.sh python3 tests/cluster/test_slurm.py BUILD/shearlab [PART...]

PART: studies, calibration, explain (default: all; explain needs calibration's
folder and takes it along).

1. data/studies/tiny.json as a job array of 2 tasks through scripts/slurm_study.sh,
   collected by a job chained with --dependency=afterany: results.csv,
   sensitivity.csv, fits.json and every curve byte-identical to a local run.
2. The same study as one task, cancelled (scancel) after its first case and
   resubmitted: it finishes, the cases finished before the cancel are not run
   again (their records keep their modification times, the task's log counts
   them as earlier), and the tables are again byte-identical. Then the same
   with `shearlab study --slurm 1` as the driver: it sees its job end with
   cases unfinished and resubmits it by itself.
3. A tiny calibration (the Enschede box of tests/slow/tiny_enschede.hpp, about
   150 spheres, synthetic measured curve) with `--slurm 2`: every batch a job
   array that the driver waits for; history.csv, fit.csv and calibration.json
   (but its wall time) identical to the same calibration run locally.
4. The effect loop on that calibration: `shearlab explain LOOP.json --from
   CAL --slurm 2` with an apparatus candidate (load_cell_offset) and a
   re-simulated one (rolling_resistance: a second calibration of friction and
   rolling friction, 13 points, whose every batch is a job array), then the
   same loop locally. Every refit batch has its job id, its task logs and its
   tasks COMPLETED in `scontrol show job`; the replayed calibration submits
   nothing; the local run submits nothing. report.json and the refit's
   calibration.json (but their wall times), report.md, curves.csv and the
   refit's history.csv and fit.csv identical to the local run.
Identity is the right check, not a tolerance: the runs are deterministic for the
same input and thread count (README), whatever process runs them.
"""
import json
import math
import os
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
SHEARLAB = Path(sys.argv[1]).resolve()
WORK = Path(os.environ.get("SHEARLAB_CLUSTER_TMP", "/tmp")) / "work"
CACHE = WORK / "cache"
TINY = ROOT / "data" / "studies" / "tiny.json"
ENV = dict(os.environ, SHEARLAB=str(SHEARLAB), SHEARLAB_CACHE=str(CACHE), OMP_WAIT_POLICY="passive")
failures = []


def check(ok, what):
    print(("ok   " if ok else "FAIL ") + what, flush=True)
    if not ok:
        failures.append(what)


def run(cmd, **kw):
    r = subprocess.run([str(c) for c in cmd], env=ENV, capture_output=True, text=True, **kw)
    if r.returncode != 0:
        print(f"command failed ({r.returncode}): {' '.join(map(str, cmd))}\n{r.stdout}\n{r.stderr}", flush=True)
    return r


def sbatch(*args):
    r = run(["sbatch", "--parsable", *args])
    if r.returncode != 0:
        raise SystemExit("sbatch failed")
    return r.stdout.strip().split(";")[0]


def wait_gone(job, limit=120):
    t0 = time.time()
    while time.time() - t0 < limit:
        r = run(["squeue", "--noheader", f"--jobs={job}", "--format=%T"])
        if r.returncode == 0 and not r.stdout.strip():
            return True
        time.sleep(0.2)
    return False


def study_array(out, tasks):
    """The study as an array through the script; returns the job id."""
    return sbatch(f"--array=1-{tasks}", f"--output={out}.task_%a.log", f"--chdir={ROOT}",
                  ROOT / "scripts" / "slurm_study.sh", TINY, out)


def collect_after(job, out):
    """The collect step chained with afterany, waited for (sbatch --wait)."""
    r = run(["sbatch", "--wait", f"--dependency=afterany:{job}", f"--output={out}.collect.log",
             f"--wrap=exec {SHEARLAB} study collect {out}"], timeout=120)
    return r.returncode


def without_wall_time(csv_bytes):
    """results.csv less its wall_time_s column: the one value that measures the
    machine (how long a case took), not the case."""
    rows = [line.split(",") for line in csv_bytes.decode().splitlines()]
    k = rows[0].index("wall_time_s")
    return [r[:k] + r[k + 1:] for r in rows]


def same_tables(a, b, what):
    if not (a / "results.csv").exists():
        check(False, f"{what}: {a}/results.csv was written")
        return
    ra, rb = (without_wall_time((d / "results.csv").read_bytes()) for d in (a, b))
    check(ra == rb and len(ra) == 5, f"{what}: results.csv byte-identical to the local run (but wall_time_s)")
    for name in ("sensitivity.csv", "fits.json"):
        check((a / name).read_bytes() == (b / name).read_bytes(), f"{what}: {name} byte-identical to the local run")
    ca = sorted(p.name for p in (a / "curves").glob("*.csv"))
    check(ca == sorted(p.name for p in (b / "curves").glob("*.csv")) and len(ca) == 4 and
          all((a / "curves" / n).read_bytes() == (b / "curves" / n).read_bytes() for n in ca),
          f"{what}: the 4 curves byte-identical to the local run")


def record_times(out):
    return {p.name: p.stat().st_mtime_ns for p in (out / "cases").glob("*.json")}


def studies():
    local = WORK / "study_local"
    r = run([SHEARLAB, "study", TINY, "--out", local, "--jobs", "1", "--threads", "1", "--quiet"])
    check(r.returncode == 0, "the tiny study runs locally")

    # 1. a 2-task array, the collect chained afterany
    arr = WORK / "study_array"
    t0 = time.time()
    job = study_array(arr, 2)
    rc = collect_after(job, arr)
    check(rc == 0, f"array job {job} and its afterany collect job finish ({time.time() - t0:.1f} s)")
    logs = sorted(WORK.glob("study_array.task_*.log"))
    check(len(logs) == 2 and all("2 of 2 case(s) in this run's share finished" in p.read_text() for p in logs),
          "each of the 2 tasks ran its share of 2 cases")
    same_tables(arr, local, "array")

    # 2. one task cancelled after its first case, then resubmitted
    can = WORK / "study_cancel"
    job = study_array(can, 1)
    t0 = time.time()
    while not list((can / "cases").glob("*.json")) and time.time() - t0 < 60:
        time.sleep(0.05)
    run(["scancel", job])
    check(wait_gone(job), f"cancelled job {job} leaves the queue")
    before = record_times(can)
    check(1 <= len(before) < 4, f"the cancelled task left {len(before)} of 4 cases finished (1..3 expected)")
    log1 = Path(f"{can}.task_1.log")
    log1.rename(f"{can}.cancelled.log")
    job = study_array(can, 1)
    rc = collect_after(job, can)
    check(rc == 0, "the resubmitted task and its collect finish")
    after = record_times(can)
    check(len(after) == 4, "all 4 cases finished after the resubmission")
    check(all(after[k] == v for k, v in before.items()),
          "the cases finished before the cancel were not run again (record times unchanged)")
    text = log1.read_text() if log1.exists() else ""
    check(f"({len(before)} earlier, {4 - len(before)} now, 0 failed)" in text,
          f"the resubmitted task counts {len(before)} earlier and {4 - len(before)} new cases: {text.strip()!r}")
    same_tables(can, local, "cancelled and resubmitted")

    # 3. `shearlab study --slurm 1`: the driver submits, its task is cancelled
    # after the first case, the driver resubmits and writes the tables
    drv = WORK / "study_driver"
    proc = subprocess.Popen([str(SHEARLAB), "study", str(TINY), "--out", str(drv), "--slurm", "1",
                             "--progress-every", "1"], env=ENV, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                            text=True)
    t0 = time.time()
    while not (list((drv / "cases").glob("*.json")) if (drv / "cases").exists() else []) and time.time() - t0 < 60:
        time.sleep(0.05)
    first = json.loads((drv / "slurm_job.json").read_text())["job_id"]
    run(["scancel", first])
    out, _ = proc.communicate(timeout=120)
    check(proc.returncode == 0, f"shearlab study --slurm 1 finishes after its task was cancelled: {out[-300:]!r}")
    check("resubmitting" in out and "2 Slurm job(s) submitted" in out,
          "the driver resubmitted the cancelled task once")
    check(json.loads((drv / "slurm_job.json").read_text())["job_id"] != first, "a second job ran the rest")
    same_tables(drv, local, "--slurm with a cancelled task")


def tiny_enschede_case(travel):
    """tests/slow/tiny_enschede.hpp, the same sample."""
    d = json.loads((ROOT / "data" / "cases" / "enschede_sand.json").read_text())
    d["sample"]["radius"] = {"distribution": "uniform", "min": 3e-3, "max": 3.75e-3}
    d["box"]["upper_ring_height"] = 0.025
    p = d["protocol"]
    p.update({"time_step": 1.5e-5, "settle_speed": 1e-3, "settle_rayleigh_fraction": 0.0, "reequilibrate_time": 0.01,
              "load_hold_time": 0.005, "max_displacement": travel, "record_every": 1e-4, "normal_load": 300.0,
              "shear_speed": 0.05})
    return d


def calibration():
    cal_dir = WORK / "cal"
    cal_dir.mkdir(parents=True, exist_ok=True)
    (cal_dir / "tiny.json").write_text(json.dumps(tiny_enschede_case(0.002), indent=1))
    rows = ["horizontal_displacement_mm,shear_force_N"]
    rows += [f"{0.1 * i:.6g},{120.0 * (1.0 - math.exp(-0.1 * i / 0.5)):.9g}" for i in range(21)]
    (cal_dir / "measured.csv").write_text("\n".join(rows) + "\n")
    cal = {"base_case": "tiny.json",
           "tests": [{"name": "lab", "file": "measured.csv", "format": "csv", "normal_load": 300.0}],
           "preparation": {"zero_force_points": 0, "displacement_origin": False},
           "parameters": [{"name": "friction", "path": "contact.friction", "min": 0.3, "max": 0.9}],
           "seeds": {"first": 1, "pool": 2},
           "budget": {"points": 9, "batch": 2, "replicates": 2}}
    (cal_dir / "cal.json").write_text(json.dumps(cal, indent=1))
    t0 = time.time()
    r = run([SHEARLAB, "calibrate", cal_dir / "cal.json", "--out", WORK / "cal_slurm", "--slurm", "2",
             "--progress-every", "30"], timeout=240)
    t_slurm = time.time() - t0
    check(r.returncode == 0, f"shearlab calibrate --slurm 2 finishes unattended ({t_slurm:.1f} s)")
    jobs = sorted((WORK / "cal_slurm" / "runs").glob("*/slurm_job.json"))
    check(len(jobs) >= 3, f"every batch went out as its own job array ({len(jobs)} jobs)")
    check(all(json.loads(p.read_text())["tasks"] == 2 for p in jobs), "each job array has 2 tasks")
    t0 = time.time()
    r = run([SHEARLAB, "calibrate", cal_dir / "cal.json", "--out", WORK / "cal_local", "--jobs", "1", "--quiet"],
            timeout=240)
    check(r.returncode == 0, f"the same calibration runs locally ({time.time() - t0:.1f} s)")
    a, b = WORK / "cal_slurm", WORK / "cal_local"
    if not all((d / "calibration.json").exists() for d in (a, b)):
        check(False, "both calibrations wrote calibration.json")
        return
    for name in ("history.csv", "fit.csv"):
        check((a / name).read_bytes() == (b / name).read_bytes(), f"calibration {name} identical to the local run")
    ja, jb = (json.loads((d / "calibration.json").read_text()) for d in (a, b))
    for j in (ja, jb):
        j.pop("wall_time_s")
    check(ja == jb, "calibration.json identical to the local run (but its wall time)")


def without_wall_times(report):
    """report.json less the times of the machine: its wall_time_s (the whole
    loop) and each candidate's (how long its fit took; for a re-simulated one,
    its refit's DEM runs). Removed by path, so that any other difference,
    a new timing key included, fails the comparison."""
    report.pop("wall_time_s", None)
    for c in report.get("candidates", []):
        c.pop("wall_time_s", None)
    return report


def slurm_jobs_of(batch_dirs):
    """{batch folder: (job id, tasks)} from each folder's slurm_job.json."""
    out = {}
    for d in batch_dirs:
        f = d / "slurm_job.json"
        if f.exists():
            j = json.loads(f.read_text())
            out[d] = (j["job_id"], j["tasks"])
    return out


def explain_loop():
    cal_dir, cal = WORK / "cal", WORK / "cal_slurm"
    if not (cal / "calibration.json").exists():
        check(False, "explain: the --slurm calibration of part 3 is there to start from")
        return
    loop = json.loads((cal_dir / "cal.json").read_text())
    loop.update({"effects": ["load_cell_offset", "rolling_resistance"],
                 "dem_refit": {"points": 13, "batch": 2, "replicates": 2}})
    (cal_dir / "loop.json").write_text(json.dumps(loop, indent=1))
    cal_jobs = {p: p.read_bytes() for p in cal.glob("runs/*/slurm_job.json")}
    a, b = WORK / "explain_slurm", WORK / "explain_local"
    # both start from the same finished calibration, so report.json's
    # calibration_dir is the same; only the refit's batches differ in how they run
    t0 = time.time()
    r = run([SHEARLAB, "explain", cal_dir / "loop.json", "--out", a, "--from", cal, "--slurm", "2",
             "--progress-every", "30"], timeout=240)
    t_slurm = time.time() - t0
    check(r.returncode == 0, f"shearlab explain --slurm 2 finishes unattended ({t_slurm:.1f} s)")
    refit = a / "dem" / "rolling_resistance"
    batches = sorted(p for p in (refit / "runs").glob("*") if p.is_dir()) if (refit / "runs").exists() else []
    jobs = slurm_jobs_of(batches)
    check(len(batches) >= 4 and len(jobs) == len(batches),
          f"every refit batch went out as a Slurm job ({len(jobs)} jobs for {len(batches)} batches)")
    ids = [j for j, _ in jobs.values()]
    check(len(set(ids)) == len(ids), "each refit batch had its own job")
    check(r.stderr.count("submitted Slurm job") == len(jobs),
          f"the driver submitted exactly those jobs ({r.stderr.count('submitted Slurm job')} submissions)")
    check({p: p.read_bytes() for p in cal.glob("runs/*/slurm_job.json")} == cal_jobs,
          "the replayed calibration (--from) submitted no job")
    arrays = []
    for d, (job, tasks) in jobs.items():
        cases = len(list((d / "cases").glob("*.json")))
        logs = all((d / "slurm" / f"task_{job}_{k}.log").exists() for k in range(1, tasks + 1))
        info = run(["scontrol", "show", "job", job]).stdout
        done = info.count("JobState=COMPLETED")
        arrays.append(tasks == min(2, cases) and logs and done == tasks and f"ArrayJobId={job}" in info)
        if not arrays[-1]:
            print(f"     {d.name}: job {job}, {tasks} task(s) for {cases} case(s), task logs {logs}, "
                  f"{done} task(s) COMPLETED in scontrol", flush=True)
    check(arrays and all(arrays), "each refit job was an array of min(2, cases) tasks that Slurm ran to COMPLETED "
          "(scontrol show job), each with its task log")
    t0 = time.time()
    r = run([SHEARLAB, "explain", cal_dir / "loop.json", "--out", b, "--from", cal, "--jobs", "1", "--quiet"],
            timeout=240)
    check(r.returncode == 0, f"the same loop runs locally ({time.time() - t0:.1f} s)")
    check(not list(b.rglob("slurm_job.json")), "the local loop submitted nothing")
    if not all((d / "report.json").exists() for d in (a, b)):
        check(False, "both loops wrote report.json")
        return
    ja, jb = (without_wall_times(json.loads((d / "report.json").read_text())) for d in (a, b))
    check(ja == jb, "report.json identical to the local run (but the wall_time_s of the loop and of each candidate)")
    check(ja["dem_runs"] > 0 and any(c["name"] == "rolling_resistance" and c["fitted"] for c in ja["candidates"]),
          f"the rolling_resistance refit was fitted from {ja['dem_runs']} DEM runs")
    for name in ("report.md", "curves.csv", "dem/rolling_resistance/history.csv", "dem/rolling_resistance/fit.csv"):
        check((a / name).exists() and (a / name).read_bytes() == (b / name).read_bytes(),
              f"explain {name} identical to the local run")
    if all((d / "dem" / "rolling_resistance" / "calibration.json").exists() for d in (a, b)):
        ca, cb = (json.loads((d / "dem" / "rolling_resistance" / "calibration.json").read_text()) for d in (a, b))
        for j in (ca, cb):
            j.pop("wall_time_s")
        check(ca == cb, "the refit's calibration.json identical to the local run (but its wall time)")
    else:
        check(False, "both loops wrote the refit's calibration.json")


def main():
    parts = sys.argv[2:] or ["studies", "calibration", "explain"]
    unknown = set(parts) - {"studies", "calibration", "explain"}
    if unknown:
        raise SystemExit(f"unknown part(s) {sorted(unknown)}: expected studies, calibration, explain")
    WORK.mkdir(parents=True, exist_ok=True)
    t0 = time.time()
    print(f"harness start to test start: {t0 - float(os.environ.get('SHEARLAB_CLUSTER_T0', t0)):.1f} s")
    times = []
    for name, part in (("studies", studies), ("calibration", calibration), ("explain", explain_loop)):
        if name in parts or (name == "calibration" and "explain" in parts):
            t = time.time()
            part()
            times.append(f"{name} {time.time() - t:.1f} s")
    print(", ".join(times) + f"; total {time.time() - t0:.1f} s")
    print(f"{0 if failures else 1} passed, {1 if failures else 0} failed")
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
