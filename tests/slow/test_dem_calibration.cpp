// The DEM calibration end to end on a tiny sample (about 150 spheres of 3-3.75 mm
// in the 60 mm square box, ~2 s a run): "measured" curves made by shearlab
// itself at a known particle friction, with a packing seed the fit never uses
// and 2 % noise, are fitted for the friction. The truth must lie within the
// reported 90 % interval, and the identified flag must agree with the width. A second
// run of the same command in the same folder finds every run finished
// (resume: nothing repeated, the same answer).
#include <gtest/gtest.h>

#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <random>
#include <string>
#include <system_error>

#include <nlohmann/json.hpp>

#include "study/calibration/dem_calibration.hpp"
#include "study/io/calibration_definition.hpp"
#include "study/io/json_reader.hpp"
#include "study/io/shear_case.hpp"
#include "study/protocol/direct_shear.hpp"

#include "study/protocol/study_runner.hpp"
#include "tests/temp_dir.hpp"

#include "tests/slow/tiny_enschede.hpp"

namespace shearlab {
namespace {

namespace fs = std::filesystem;

nlohmann::json tiny_case() { return test::tiny_enschede_case(0.004); }

// Friction fitted to DIR/measured.csv on the case DIR/tiny.json: 14 points,
// batches of 2, 3 replicates, a pool of 3 packing seeds. With `failing`, a
// held-out test under a load the sample cannot carry (3.5e4 N, 9.7 MPa: every run of it
// fails, whatever the seed), its record DIR/crushing.csv scaled to that load
// (a record of 300 N under 3.5e4 N is refused as a unit mistake).
CalibrationDefinition friction_calibration(const fs::path& dir, bool failing = false) {
    nlohmann::json tests = {{{"name", "synthetic"}, {"file", "measured.csv"}, {"format", "csv"}, {"normal_load", 300.0}}};
    if (failing)
        tests.push_back({{"name", "crushing"}, {"file", "crushing.csv"}, {"format", "csv"}, {"normal_load", 3.5e4},
                         {"held_out", true}});
    const nlohmann::json cal = {
        {"base_case", "tiny.json"},
        {"tests", tests},
        {"preparation", {{"zero_force_points", 0}, {"displacement_origin", false}}},
        {"parameters", {{{"name", "friction"}, {"path", "contact.friction"}, {"min", 0.3}, {"max", 0.9}}}},
        {"seeds", {{"first", 1}, {"pool", 3}}},
        {"budget", {{"points", 14}, {"batch", 2}, {"replicates", 3}}}};
    return read_calibration(cal, (dir / "cal.json").string(), dir.string());
}

TEST(DemCalibration, RecoversAKnownFrictionWithinItsInterval) {
    const fs::path dir = fs::temp_directory_path() / ("shearlab_demcal_" + std::to_string(::getpid()));
    fs::create_directories(dir);
    const double truth = 0.6;
    // the "measured" test: the truth, a seed outside the fit's pool, 2 % noise
    nlohmann::json m = tiny_case();
    m["contact"]["friction"] = truth;
    m["sample"]["seed"] = 99;
    {
        std::ofstream f(dir / "tiny.json");
        f << tiny_case().dump(2);
    }
    ShearRunOptions ro;
    ro.quiet = true;
    ro.cache_dir = (dir / "cache").string();
    const ShearResult meas = run_direct_shear(read_shear_case(m, "measured"), ro);
    double fmax = 0;
    for (const CurvePoint& p : meas.curve) fmax = std::max(fmax, p.shear_force);
    std::mt19937_64 gen(5);
    std::normal_distribution<double> noise(0.0, 0.02 * fmax);
    {
        std::ofstream f(dir / "measured.csv");
        f << "horizontal_displacement_mm,shear_force_N\n";
        for (const CurvePoint& p : meas.curve) f << p.displacement * 1e3 << "," << p.shear_force + noise(gen) << "\n";
        std::ofstream g(dir / "crushing.csv");
        g << "horizontal_displacement_mm,shear_force_N\n";
        for (const CurvePoint& p : meas.curve) g << p.displacement * 1e3 << "," << p.shear_force * 3.5e4 / 300.0 << "\n";
    }
    const CalibrationDefinition d = friction_calibration(dir, true);
    DemCalibrationOptions o;
    o.out_dir = (dir / "out").string();
    o.run.cache_dir = ro.cache_dir;
    o.run.jobs = 2;
    o.run.quiet = true;
    const DemCalibrationReport r = run_dem_calibration(d, o);
    ASSERT_EQ(r.result.parameters.size(), 1u);
    const ParameterEstimate& p = r.result.parameters[0];
    EXPECT_LE(r.result.points_used, 14u);
    EXPECT_LE(p.lower, truth) << "estimate " << p.value << " [" << p.lower << ", " << p.upper << "]";
    EXPECT_GE(p.upper, truth) << "estimate " << p.value << " [" << p.lower << ", " << p.upper << "]";
    // Identified or not is the data's call: on ~150 spheres the seed scatter
    // of the misfit is large (sd of ln S about 1 between packings at one
    // point), and the fit then reports the friction as not identified rather
    // than a false value. An interval it calls identified must be narrow.
    if (p.unit.identified) EXPECT_LT(p.upper - p.lower, 0.3) << "interval " << p.lower << " .. " << p.upper;
    else EXPECT_GT(p.upper - p.lower, 0.6 * (0.9 - 0.3)) << "not identified, yet a narrow interval";
    const nlohmann::json out = load_json_file((dir / "out" / "calibration.json").string());
    EXPECT_TRUE(out.contains("tests"));
    EXPECT_LT(out["tests"][0]["nrmse"].get<double>(), 0.25);
    // the estimate on a bound of the search is flagged as such, else null
    const nlohmann::json& pj = out["parameters"][0];
    const double lo = pj["bounds"][0].get<double>(), hi = pj["bounds"][1].get<double>();
    const nlohmann::json expect_bound =
        p.value <= lo ? nlohmann::json("lower") : p.value >= hi ? nlohmann::json("upper") : nlohmann::json(nullptr);
    EXPECT_EQ(pj["estimate_at_bound"], expect_bound) << pj.dump();

    // The held-out test that cannot run: each of its 3 replicates failed, was
    // run once more with another seed (runs/best_retry, attempt 3), failed
    // again, and the calibration finished all the same, saying so.
    ASSERT_EQ(out["tests"].size(), 2u);
    EXPECT_EQ(out["tests"][1]["replicates"].get<int>(), 0) << out["tests"][1].dump();
    EXPECT_TRUE(out["tests"][1].contains("error")) << out["tests"][1].dump();
    EXPECT_EQ(out["tests"][0]["replicates"].get<int>(), 3);
    for (int k = 0; k < 3; ++k) {
        const std::string id = "e900" + std::to_string(k) + "_a3_crushing";
        const nlohmann::json rec =
            load_json_file((dir / "out" / "runs" / "best_retry" / "cases" / (id + ".json")).string());
        EXPECT_NE(rec.value("status", ""), "ok") << id;
        EXPECT_FALSE(fs::exists(dir / "out" / "runs" / "best_retry" / "cases" / ("e900" + std::to_string(k) +
                                                                                  "_a3_synthetic.json")))
            << "a replicate that ran was run again";
    }

    // resume: the same calibration in the same folder runs nothing new
    const auto stamp = fs::last_write_time(dir / "out" / "runs" / "batch_000" / "study.json");
    const DemCalibrationReport again = run_dem_calibration(d, o);
    EXPECT_EQ(fs::last_write_time(dir / "out" / "runs" / "batch_000" / "study.json"), stamp);
    EXPECT_DOUBLE_EQ(again.result.parameters[0].value, p.value);

    std::error_code ec;
    if (!HasFailure()) fs::remove_all(dir, ec);  // kept for a look when the test fails
}


// A stop (SIGTERM, Ctrl-C) ends the calibration before its next batch: no
// batch after it is started (the runner forgets a stop when the next batch's
// study begins, so the calibration itself must not call it), its runs are not
// taken for failures, and nothing that looks like a result is written. Here
// the stop comes before the first batch, so nothing at all runs.
TEST(DemCalibration, AStopRunsNoFurtherBatchAndWritesNoResult) {
    const test::TempDir tmp("demcal_stop");
    const fs::path dir = tmp.path();
    {
        std::ofstream f(dir / "tiny.json");
        f << tiny_case().dump(2);
        std::ofstream m(dir / "measured.csv");
        m << "horizontal_displacement_mm,shear_force_N\n";
        for (int i = 0; i <= 40; ++i) m << 0.1 * i << "," << 100.0 * (1.0 - std::exp(-0.1 * i)) << "\n";
    }
    const CalibrationDefinition d = friction_calibration(dir);
    DemCalibrationOptions o;
    o.out_dir = (dir / "out").string();
    o.run.cache_dir = (dir / "cache").string();
    o.run.quiet = true;
    request_study_stop();
    const DemCalibrationReport r = run_dem_calibration(d, o);
    const bool still_stopped = study_stop_requested();
    clear_study_stop();  // the tests after this one in the same process run normally
    EXPECT_TRUE(r.interrupted);
    EXPECT_TRUE(still_stopped);  // the calibration did not start a study, which would have forgotten it
    EXPECT_FALSE(fs::exists(dir / "out" / "calibration.json"));
    EXPECT_FALSE(fs::exists(dir / "out" / "history.csv"));
    EXPECT_FALSE(fs::exists(dir / "out" / "runs" / "batch_000"));  // not a batch started
    EXPECT_FALSE(fs::exists(dir / "cache"));                        // not a packing settled
}

}  // namespace
}  // namespace shearlab
