// The closing loop, `shearlab explain LOOP.json --out DIR`: calibrate (or
// take a finished calibration), analyse the residual, try the effects of the
// catalogue (effects.hpp) that the calibrated model may lack, and decide
// (effect_selection.hpp): effect, none or unexplained, with the error before
// and after.
//
// LOOP.json is a calibration definition (calibration_definition.hpp) plus
//   "effects": ["load_train_compliance", "wall_friction", ...] or "all",
//   "selection": {"bic_threshold": 10, "min_error_reduction": 0.3,
//                 "min_structure_removed": 0.75, "ambiguity_margin": 6,
//                 "noise_runs_z": 3, "noise_variance_ratio": 2,
//                 "force_scale": true, "scale_min": 0.8, "scale_max": 1.25,
//                 "starts": 3, "pair_candidates": 3, "cross_validation": true,
//                 "level_per_test": true, "level_per_test_nested": true,
//                 "withhold_at_calibration_bound": true},      // optional
//   "dem_refit": {"points": 0, "batch": 2, "replicates": 3}    // optional
//
// The calibration runs in DIR/calibration (or, with --from, in that finished
// calibration's directory: it must have been made from the same definition,
// and its finished runs are reused, none repeated). Apparatus effects are
// refitted on the calibrated simulated curves (no DEM run). A re-simulated
// (dem) effect is a second calibration in DIR/dem/<effect>: the calibrated
// parameters and the effect's case keys fitted together (bounds from the
// catalogue), `dem_refit.points` evaluations (0: the initial design of the
// enlarged space, 4 acquisition points, the refinement steps and the
// replicates); its best
// point's replicate mean is the model after. An effect whose case key is
// already a calibrated parameter is in the model already and is listed, not
// refitted. Everything is resumable: the same command after an interruption
// finds every finished run.
//
// Output: DIR/report.json (effect_selection.hpp's to_json, plus the
// calibration's parameters and the runs used), DIR/report.md (the same for a
// person), DIR/curves.csv (per test on its common grid: measured, model
// before and after, residual before and after), and, from
// scripts/plot_loop.py, the figures.
#pragma once

#include <cstddef>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "study/calibration/calibrator.hpp"
#include "study/calibration/effect_selection.hpp"
#include "study/calibration/effects.hpp"
#include "study/io/calibration_definition.hpp"
#include "study/protocol/batch_executor.hpp"

namespace shearlab {

struct LoopDefinition {
    CalibrationDefinition calibration;
    std::vector<const EffectDefinition*> effects;
    SelectionOptions selection;
    std::size_t dem_points = 0;  // 0: automatic (see above)
    std::size_t dem_batch = 2, dem_replicates = 3;
};

// Reads, resolves and validates (every entry before any run); throws
// SpecError naming the file and the JSON path.
[[nodiscard]] LoopDefinition load_loop(const std::string& path);
[[nodiscard]] LoopDefinition read_loop(const nlohmann::json& doc, const std::string& file,
                                       const std::string& base_dir);

struct ExplainOptions {
    std::string out_dir;
    std::string from_dir;  // a finished calibration of the same definition; empty: calibrate in DIR/calibration
    BatchExecution run;    // how every batch of DEM runs goes (local, shard, Slurm)
};

struct ExplainReport {
    SelectionReport selection;
    std::size_t dem_runs = 0;  // DEM runs made or reused by the effect refits
    double wall_time_s = 0.0;
    bool interrupted = false;
};

[[nodiscard]] ExplainReport run_explain(const LoopDefinition& d, const ExplainOptions& o);

// The calibrated estimates that sit on a bound of their search, each as
// "NAME = VALUE UNIT on its lower|upper bound": the loop names no effect while
// there is one (SelectionOptions::withhold_at_calibration_bound).
// `within` > 0: also an estimate within that fraction of its search (in the
// search's coordinate, log for a log parameter) from a bound.
[[nodiscard]] std::vector<std::string> calibration_estimates_at_bound(const CalibrationDefinition& d,
                                                                      const CalibrationResult& r, double within = 0.0);

// How near a bound (fraction of the search) an estimate withholds an effect:
// a surrogate's estimate that presses against a bound stops just short of it.
inline constexpr double k_withhold_near_bound = 0.01;

// Why the effect a selection named is not to be named after this
// calibration, or empty: an estimate on or near a bound of its search (with
// opt.withhold_at_calibration_bound), or a force factor (a row with
// scales_force, alone or in a pair) while a calibrated parameter is not
// identified: the calibrated force level is then free within that
// parameter's interval, and a gain of the load cell cannot be told from it.
[[nodiscard]] std::string withhold_reason(const CalibrationDefinition& d, const CalibrationResult& r,
                                          const SelectionReport& s, const SelectionOptions& opt);

// report.md for a person: the decision and why, the errors before and after
// per test, the candidates, the residual's structure.
[[nodiscard]] std::string loop_report_markdown(const SelectionReport& r, const nlohmann::json& calibration);

}  // namespace shearlab
