// A sensitivity study: a base shear case, a design over named parameters, and
// packing seeds (repetitions), read from JSON (data/studies/*.json):
//
//   {
//     "description": "...",
//     "base_case": "../cases/calibrated.json",     // relative to the study file
//     "set": {"protocol.max_displacement": 0.01},  // optional: applied to every case
//     "design": "one_at_a_time" | "grid" | "latin_hypercube" | "list",
//     "samples": 20, "sample_seed": 7,             // latin_hypercube only
//     "seeds": [1, 2, 3],                          // sample.seed of each repetition
//     "parameters": [
//       {"name": "shear_modulus", "path": "material.shear_modulus",
//        "values": [1.44e6, 2.88e6]},
//       {"name": "bond_stiffness", "paths": ["bond.normal_stiffness", "bond.shear_stiffness"],
//        "unit": "N/m^3", "range": {"min": 1e6, "max": 1e8, "count": 5, "spacing": "log"}}
//     ],
//     "metrics": {"cutoff_wavelength": 1e-3, "gradient_range": 5e-4,
//                 "force_at": [0.005, 0.010], "residual_window": 1e-3, "peaked_drop": 0.05},
//     "fits": [{"parameter": "bond_radius", "metric": "peak_shear_force_N", "degree": 2}],
//     "mohr_coulomb": {"parameter": "normal_load"},
//     "sensitivity": {"alpha": 0.05, "min_ratio": 2}
//   }
//
// Designs. one_at_a_time: each parameter's values in turn, the others at the
// base case's values (the method's sweeps). grid: every combination.
// latin_hypercube: `samples` points, one per equal-probability stratum of
// every parameter's range (uniform, or uniform in log for spacing "log").
// list: the cases given one by one, {"id", "values": [one per parameter],
// "seed", "set": {case key: value}} (the calibration's batches; the
// parameters then take no values or range, and the tables are results.csv only).
// Every design point runs once per seed. Points that resolve to the same case
// (the base value appearing in several one-at-a-time sweeps) run once and
// belong to every sweep that contains them.
//
// A parameter sets one case path (`path`) or several tied together (`paths`,
// all set to the same value). Paths are dotted keys of the case JSON. Units:
// known for the usual paths (material.shear_modulus Pa, bond.radius m, ...),
// otherwise `unit` is required ("-" for a dimensionless number); they name the
// CSV columns (shear_modulus_Pa).
//
// Every case is resolved and validated when the study is read, so a bad path,
// value or type is an error naming the study file and the JSON path of the
// offending entry before any case runs.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "study/io/json_reader.hpp"
#include "study/io/metric_options.hpp"
#include "study/io/shear_case.hpp"

namespace shearlab {

struct StudyParameter {
    std::string name;                // identifier, [a-z0-9_]
    std::vector<std::string> paths;  // dotted case keys, all set to the value
    std::string unit;                // "Pa", "-" dimensionless
    std::string spacing = "linear";  // linear | log (ranges and latin hypercube)
    std::vector<double> values;      // levels (one_at_a_time, grid)
    double min = 0.0, max = 0.0;     // range (latin hypercube)
    double base = 0.0;               // the base case's value (first path)
    [[nodiscard]] std::string column() const;  // "shear_modulus_Pa", "poisson_ratio"
};

struct StudyFit {
    std::string parameter;
    std::string metric;  // a results.csv metric column, e.g. peak_shear_force_N
    int degree = 2;
};

struct StudyCase {
    std::string id;                  // stable, readable: file names and resume
    std::vector<double> values;      // one per parameter (base values filled in)
    std::uint64_t seed = 1;
    std::vector<std::string> sweeps; // parameters whose one-at-a-time sweep holds it ("" in grid/lhs)
    nlohmann::json doc;              // the case JSON (base + set + values + seed)
    nlohmann::json key;              // what identifies the result: the resolved case input
    ShearCase parsed;                // doc, read and validated when the study was read
};

struct Study {
    std::string file;
    std::string description;
    std::string base_case_file;
    nlohmann::json base_doc;         // the base case after "set"
    std::string design;              // one_at_a_time | grid | latin_hypercube
    std::vector<StudyParameter> parameters;
    std::vector<std::uint64_t> seeds;
    MetricOptions metrics;
    std::vector<StudyFit> fits;
    std::string mohr_coulomb_parameter;  // empty: none
    double alpha = 0.05;             // significance level of the sensitivity verdict
    double min_ratio = 2.0;          // range / seed sd above which a detected effect is "significant", else "small"
    double box_area = 0.0;           // m^2, for stresses
    std::vector<StudyCase> cases;
    nlohmann::json source;           // the study JSON as read

    [[nodiscard]] const StudyParameter& parameter(const std::string& name) const;
    [[nodiscard]] std::size_t parameter_index(const std::string& name) const;
    // The resolved study (self-contained: base case embedded, cases listed),
    // written to DIR/study.json and read back by `study collect`.
    [[nodiscard]] nlohmann::json resolved() const;
};


// The unit of a usual case key (material.shear_modulus -> "Pa"), "" if unknown.
[[nodiscard]] std::string case_key_unit(const std::string& dotted_path);
// True for a name of lower-case letters, digits and '_' (it names CSV columns and files).
[[nodiscard]] bool is_column_name(const std::string& s);
// A "metrics" object (study and calibration files); throws SpecError.
[[nodiscard]] MetricOptions read_metric_options_at(const JsonReader& r);

// Reads, expands and validates; throws SpecError naming file and JSON path.
[[nodiscard]] Study load_study(const std::string& path);
[[nodiscard]] Study read_study(const nlohmann::json& doc, const std::string& file, const std::string& base_dir);
// From the "study" member of DIR/study.json (written by the runner).
[[nodiscard]] Study study_from_resolved(const nlohmann::json& resolved, const std::string& file);

}  // namespace shearlab
