"""The tiny Enschede sample of the calibration tests (tests/slow/tiny_enschede.hpp):
the square box with about 150 spheres of 3-3.75 mm, 300 N unless told, records every
0.1 mm. Shared by the benchmark drivers in this folder."""
import json
import os

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def tiny_enschede_case(travel, time_step, normal_load=300.0, **protocol):
    """The case as a dict: `travel` m of shear, `time_step` s, and any further
    protocol keys (e.g. settle_rayleigh_fraction=0.0)."""
    with open(os.path.join(ROOT, "data", "cases", "enschede_sand.json")) as f:
        d = json.load(f)
    d["sample"]["radius"] = {"distribution": "uniform", "min": 3e-3, "max": 3.75e-3}
    d["box"]["upper_ring_height"] = 0.025
    d["protocol"].update({"time_step": time_step, "settle_speed": 1e-3, "reequilibrate_time": 0.01,
                          "load_hold_time": 0.005, "max_displacement": travel, "record_every": 1e-4,
                          "normal_load": normal_load, "shear_speed": 0.05, **protocol})
    return d
