// A calibration of a DEM shear case against measured curves
// (study/io/calibration_definition.hpp): the loop of calibrator.hpp with the
// evaluations run as shear tests through the study runner.
//
// One evaluation = one parameter point, every fitted test simulated once with
// the evaluation's packing seed. A batch of evaluations is one study in
// DIR/runs/batch_<first index>/ (the same case store as `shearlab study`:
// atomic case results, --jobs side by side, the packing cache), so a killed
// calibration, started again with the same command, replays its deterministic
// sequence of requests and finds every finished case in its batch folder: no
// evaluation is lost or repeated. With shards (DemCalibrationOptions), the
// shares of a job array split every batch's runs between them on a shared
// file system; with Slurm, every batch goes out as one job array.
//
// Output (DIR):
//   calibration.json  best parameters with 90 % intervals, correlation and how
//                     they were obtained; per test NRMSE, peak-force error,
//                     displacement-at-peak error, dilation error when measured
//                     (held-out tests predicted at the best point); c and phi
//                     from measured and simulated peaks with several loads;
//                     points used, failures, wall time
//   fit.csv           per test and measured point: displacement, measured
//                     force, simulated mean, seed band (min, max over the
//                     replicates) and the replicates' standard deviation at
//                     the best point
//   history.csv       every evaluation: index, kind, round, seed, attempts,
//                     status, parameter values, misfit
#pragma once

#include <cstddef>
#include <string>
#include <vector>

#include "study/calibration/calibrator.hpp"
#include "study/io/calibration_definition.hpp"
#include "study/protocol/batch_executor.hpp"

namespace shearlab {

// The calibrator's parameters of a definition (names, bounds, scales, units).
[[nodiscard]] std::vector<CalibrationParameter> calibration_parameters(const CalibrationDefinition& d);

// What decides a calibration's runs, as DIR/definition.json holds it, as read
// (not as spelt): the base case after "set", the parameters with their bounds,
// each test's name, load, specimen and a hash of its prepared record, the
// objective, metrics, seeds, budget and stop rule, and k_calibrator_revision.
// run_dem_calibration writes it when a new calibration starts (a folder made
// before it existed gets it when its calibration finishes), and refuses a DIR
// whose definition.json differs (StudyDirectoryMismatch, naming what differs)
// before any run, for a resume and for a replay alike.
[[nodiscard]] nlohmann::json calibration_identity(const CalibrationDefinition& d);

struct DemCalibrationOptions {
    std::string out_dir;
    // How each batch of evaluations runs (study/protocol/batch_executor.hpp):
    // local; shard K/N, where every share runs the same deterministic
    // sequence of batches (so all compute the same next points), runs its
    // share of each and waits for the others' results in the shared DIR
    // (wait_for_all is implied); or slurm, each batch one job array that
    // this driver waits for.
    BatchExecution run;
    // false: a replay of a finished calibration (explain --from): every run
    // is read from DIR (BatchExecution::read_only: none is run, and a missing
    // one is an error), and its calibration.json, fit.csv, history.csv and
    // tables are left as they are
    bool write_results = true;
    // evaluations made before, in this calibration's unit coordinates
    // (CalibrationOptions::prior)
    std::vector<PriorEvaluation> prior;
};

// The best point's replicates on one test's measured displacements (those
// inside every finished replicate's range): the mean and the sample standard
// deviation over the replicates (0 with one), force and, when every replicate
// has it, vertical displacement.
struct BestPointCurve {
    std::string test;
    bool held_out = false;
    std::vector<double> x_m, mean_force_N, sd_force_N, mean_vertical_m;
    std::vector<std::vector<double>> replicate_force_N;  // each replicate on x_m
    std::size_t replicates = 0;
};

struct DemCalibrationReport {
    CalibrationResult result;
    std::vector<BestPointCurve> best_curves;  // one per test that has a finished replicate, in file order
    double wall_time_s = 0.0;
    bool interrupted = false;
};

[[nodiscard]] DemCalibrationReport run_dem_calibration(const CalibrationDefinition& d, const DemCalibrationOptions& o);

}  // namespace shearlab
