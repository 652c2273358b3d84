// A calibration: which parameters of a shear case reproduce measured curves,
// read from JSON (data/calibrations/*.json) through the validating JsonReader:
//
//   {
//     "description": "...",
//     "base_case": "../cases/enschede_sand.json",   // relative to this file
//     "set": {"protocol.max_displacement": 0.004},   // optional, applied to every run (null removes a key)
//     "tests": [
//       {"name": "2_450N", "file": "/path/2_450N.ini", "format": "dst1_ini"},
//       {"name": "lab", "file": "lab.csv", "format": "csv",
//        "columns": {"displacement": "d", "shear_force": "F", "vertical_displacement": "v",
//                    "displacement_unit": "mm", "force_unit": "N", "vertical_unit": "mm",
//                    "delimiter": "auto", "decimal": "."},
//        "normal_load": 441.0, "held_out": true, "solid_fraction": 0.6},
//       {"name": "stress", "file": "lab2.csv", "format": "csv",
//        "columns": {"displacement": "x", "shear_stress": "tau", "stress_unit": "kPa",
//                    "stress_area": "corrected", "delimiter": ";", "decimal": ","},
//        "normal_load": 441.0}
//     ],
//     "solid_fraction": "from_file",                 // optional, every test's default
//     "specimen_height": "from_file",                // optional (the default), or "case"; per test also m
//     "preparation": {"zero_force_points": 3, "displacement_origin": true, "resample_step": 1e-5},
//     "parameters": [
//       {"name": "friction", "path": "contact.friction", "min": 0.2, "max": 0.9},
//       {"name": "shear_modulus", "path": "material.shear_modulus", "min": 3e7, "max": 1e9,
//        "scale": "log", "unit": "Pa"}
//     ],
//     "objective": {"peak_force": 0.0, "displacement_at_peak": 0.0, "dilation": 0.0},
//     "metrics": {...},            // as in a study (curve metrics of the peaks)
//     "seeds": {"first": 1, "pool": 4},  // packing seed of evaluation k: first + (k mod pool)
//     "budget": {"points": 40, "initial_points": 0, "batch": 2, "replicates": 3},
//     "stop": {"expected_improvement": 0.01, "patience": 2}
//   }
//
// CSV columns (study/io/measured_curve.hpp CsvColumns): the separator is
// ",", ";", "tab" or "auto" (found from the header), the decimal mark "." or
// ","; instead of a shear force column a shear stress column (Pa, kPa, MPa)
// with the area it was computed with, "corrected" (A(x) of the shrinking
// plane, BS 1377-7) or "initial" (A0): the force is tau A on the base case's
// box (its width and shape).
// Tests: `file` relative to this file unless absolute; the normal load comes
// from the file (a DST-1 .ini gives the weight applied) unless `normal_load`
// (N) is given; a CSV without it is an error. `held_out` tests are not fitted:
// they are predicted at the calibrated point and reported beside the others.
// Solid fraction (optional, per test or for all; a base case prepared by
// /sample/preparation/method "radius_expansion" only): a number, or
// "from_file", the test's specimen mass / (particle density of the base case x
// plan area x specimen height) from its file (a DST-1 .ini gives the sample
// weight, width and height); the runs of the test are prepared to it
// (/sample/preparation/target_solid_fraction).
// Specimen height (per test or for all): "from_file" (the default) sets the
// runs' /sample/height to the height the file gives (a DST-1 .ini does; a
// file without it keeps the case's), "case" keeps the base case's, a number
// is the height in m. A base case sized by /sample/count keeps its count
// (only an explicit height is then an error). The box: a file that gives its
// box (a DST-1 .ini: Box Area) must match the base case's /box/width within
// 0.1 %, else the file is refused with both widths (a different box would
// scale every force by its area).
// Parameters: a dotted path of the case (`path`, or `paths` tied to one value),
// bounds, scale linear|log, a unit (known for the usual paths, else required).
// Seeds: with a pool, evaluations share a few packings (each settled once and
// cached), which keeps the seed scatter in the evaluations at a fraction of
// the settling cost; a retry always takes a fresh seed outside the pool.
// Every entry is validated, every measured file read, and the base case read
// with every parameter at both bounds, before any run: an error names the file
// and the JSON path.
#pragma once

#include <cstddef>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "study/io/measured_curve.hpp"
#include "study/io/metric_options.hpp"

namespace shearlab {

// The calibrator's Gauss-Newton refinement steps at the end of the search,
// one evaluation each: the budget must hold the initial design, these and the
// replicates.
inline constexpr std::size_t k_calibration_refine_steps = 3;

struct CalibrationTestSpec {
    std::string name;
    std::string file;    // resolved path
    std::string format;  // csv | dst1_ini
    bool held_out = false;
    std::optional<double> normal_load_N;  // overrides the file's
    MeasuredTest measured;                // read and prepared
    double normal_load = 0.0;             // N, what the runs use
    std::optional<double> solid_fraction;  // the runs' target solid fraction, when set
    bool solid_fraction_from_file = false;
    std::optional<double> specimen_height_m;  // the runs' /sample/height, when set
    bool specimen_height_from_file = false;
};

struct CalibrationParameterSpec {
    std::string name;
    std::vector<std::string> paths;
    double lower = 0.0, upper = 0.0;
    bool log_scale = false;
    std::string unit;
};

struct CalibrationDefinition {
    std::string file;
    std::string description;
    std::string base_case_file;
    nlohmann::json base_doc;  // the base case after "set"
    std::vector<CalibrationTestSpec> tests;
    std::vector<CalibrationParameterSpec> parameters;
    double weight_peak_force = 0.0, weight_displacement_at_peak = 0.0, weight_dilation = 0.0;
    MetricOptions metrics;
    std::uint64_t first_seed = 1;
    std::uint64_t seed_pool = 0;  // 0: every evaluation its own packing; n: seeds first .. first + n - 1 reused
    std::size_t budget = 40, initial_points = 0, batch = 2, replicates = 3;
    double stop_expected_improvement = 0.01;
    std::size_t stop_patience = 2;
    nlohmann::json source;  // the file as read

    [[nodiscard]] std::size_t fitted_tests() const;
};

// The case document of one run: the base, the parameter values, the test's
// normal load, specimen height and solid fraction, a travel covering the
// measured curve, the packing seed.
[[nodiscard]] nlohmann::json calibration_case_doc(const CalibrationDefinition& d, const std::vector<double>& values,
                                                  const CalibrationTestSpec& test, std::uint64_t seed);

// Reads, resolves and validates; throws SpecError naming file and JSON path.
[[nodiscard]] CalibrationDefinition load_calibration(const std::string& path);
// Reads the case of every run `d` can make: each test with every parameter at
// both bounds. Throws the first SpecError, its file "FILE [CONTEXTtest NAME,
// parameters at their min|max]".
void check_runs_at_bounds(const CalibrationDefinition& d, const std::string& context);
// The top-level keys of a calibration file.
[[nodiscard]] const std::vector<std::string>& calibration_keys();
[[nodiscard]] CalibrationDefinition read_calibration(const nlohmann::json& doc, const std::string& file,
                                                     const std::string& base_dir);

}  // namespace shearlab
