// `shearlab explain` end to end on the tiny sample of the DEM calibration test
// (about 150 spheres, ~2 s a run): a "measured" curve made by shearlab at a
// known friction (a packing seed the fit never uses), recorded through a
// seating slack of 0.4 mm (the box travels 0.4 mm before the shear plane is
// engaged) with 2 % noise. The loop calibrates the friction, finds the
// residual's structure and must name the slack among three apparatus
// candidates, with the slack recovered within two of its standard errors (or
// 0.1 mm, one record spacing, whichever is larger: the slack is read off a
// curve sampled every 0.1 mm) and the error after below the error before. report.json, report.md and curves.csv
// are read back; a second run in the same folder reuses every DEM run.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <random>
#include <iterator>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "study/calibration/dem_calibration.hpp"
#include "study/calibration/effects.hpp"
#include "study/calibration/explain.hpp"
#include "study/io/json_reader.hpp"
#include "study/io/shear_case.hpp"
#include "study/protocol/direct_shear.hpp"
#include "study/protocol/study_runner.hpp"
#include "tests/temp_dir.hpp"

#include "tests/slow/tiny_enschede.hpp"

namespace shearlab {
namespace {

namespace fs = std::filesystem;

nlohmann::json tiny_case() { return test::tiny_enschede_case(0.005); }

const EffectDefinition& effect(const std::string& name) {
    for (const EffectDefinition& e : effect_registry())
        if (e.name == name) return e;
    throw std::runtime_error("no effect " + name);
}

TEST(Explain, NamesAHiddenSeatingSlackAndReportsTheErrorBeforeAndAfter) {
    const test::TempDir dir("explain");
    const double slack = 0.4e-3;  // m, within the catalogue's bounds (0 .. 0.5 mm)
    nlohmann::json m = tiny_case();
    m["contact"]["friction"] = 0.6;
    m["sample"]["seed"] = 99;
    {
        std::ofstream f(dir / "tiny.json");
        f << tiny_case().dump(2);
    }
    ShearRunOptions ro;
    ro.quiet = true;
    ro.cache_dir = (dir / "cache").string();
    const ShearResult meas = run_direct_shear(read_shear_case(m, "measured"), ro);
    SignalCurve truth;
    for (const CurvePoint& p : meas.curve) {
        truth.x_m.push_back(p.displacement);
        truth.force_N.push_back(p.shear_force);
    }
    const SignalCurve recorded = apply_effect(effect("seating_slack"), truth, {slack}, ApparatusContext{0.06, 300.0});
    double fmax = 0;
    for (double f : recorded.force_N) fmax = std::max(fmax, f);
    std::mt19937_64 gen(11);
    std::normal_distribution<double> noise(0.0, 0.02 * fmax);
    {
        std::ofstream f(dir / "measured.csv");
        f << "horizontal_displacement_mm,shear_force_N\n";
        for (std::size_t i = 0; i < recorded.x_m.size(); ++i)
            if (recorded.x_m[i] <= 0.005) f << recorded.x_m[i] * 1e3 << "," << recorded.force_N[i] + noise(gen) << "\n";
    }
    const nlohmann::json loop = {
        {"base_case", "tiny.json"},
        {"tests", {{{"name", "synthetic"}, {"file", "measured.csv"}, {"format", "csv"}, {"normal_load", 300.0}}}},
        {"preparation", {{"zero_force_points", 0}, {"displacement_origin", false}}},
        // friction from 0.1: the slack delays the rise, which the calibration
        // partly takes as a lower friction; with a lower bound of 0.3 the
        // estimate ended on it (truth 0.6), and an estimate on a bound
        // withholds every name (docs/loop.md, "Withheld")
        {"parameters", {{{"name", "friction"}, {"path", "contact.friction"}, {"min", 0.1}, {"max", 0.9}}}},
        // 6 replicates: the seed band of this sample is correlated over the
        // whole record, and from 3 replicates it has too few degrees of
        // freedom (2-7) for the loop to tell a slack from one more packing
        // (docs/loop.md, DEM-made curves)
        {"seeds", {{"first", 1}, {"pool", 6}}},
        {"budget", {{"points", 17}, {"batch", 2}, {"replicates", 6}}},
        {"effects", {"load_train_compliance", "seating_slack", "load_cell_offset"}}};
    const LoopDefinition l = read_loop(loop, (dir / "loop.json").string(), dir.path().string());
    ExplainOptions o;
    o.out_dir = (dir / "out").string();
    o.run.cache_dir = ro.cache_dir;
    o.run.jobs = 2;
    o.run.quiet = true;
    const ExplainReport r = run_explain(l, o);
    ASSERT_FALSE(r.interrupted);
    const SelectionReport& s = r.selection;
    ASSERT_EQ(s.decision, "effect") << s.reason;
    ASSERT_TRUE(s.effect.has_value());
    EXPECT_EQ(*s.effect, "seating_slack") << s.reason;
    bool found = false;
    for (const FittedParameter& p : s.effect_parameters)
        if (p.name == "seating_slack.slack") {
            found = true;
            const double tol = std::max(2.0 * p.stderr_value, 0.1e-3);
            EXPECT_NEAR(p.value, slack, tol) << "stderr " << p.stderr_value;
            std::printf("seating slack %.4g mm (stderr %.3g mm, truth %.4g mm); NRMSE %.4g %% -> %.4g %%\n",
                        p.value * 1e3, p.stderr_value * 1e3, slack * 1e3, 100 * s.error_before.nrmse,
                        100 * s.error_after.nrmse);
        }
    EXPECT_TRUE(found) << "no seating_slack.slack among the effect's parameters";
    EXPECT_LT(s.error_after.nrmse, s.error_before.nrmse);

    // the files say the same
    const nlohmann::json j = load_json_file((dir / "out" / "report.json").string());
    EXPECT_EQ(j.at("decision"), "effect");
    EXPECT_EQ(j.at("effect"), "seating_slack");
    EXPECT_DOUBLE_EQ(j.at("error_before").at("nrmse").get<double>(), s.error_before.nrmse);
    EXPECT_DOUBLE_EQ(j.at("error_after").at("nrmse").get<double>(), s.error_after.nrmse);
    EXPECT_EQ(j.at("calibration").at("parameters")[0].at("name"), "friction");
    std::ifstream csv(dir / "out" / "curves.csv");
    std::string line;
    std::getline(csv, line);
    EXPECT_EQ(line.rfind("test,shear_displacement_mm,measured_shear_force_N,model_before_shear_force_N,", 0), 0u);
    std::size_t rows = 0;
    while (std::getline(csv, line)) ++rows;
    ASSERT_EQ(s.curves.size(), 1u);
    EXPECT_EQ(rows, s.curves[0].x_m.size());
    std::ifstream md(dir / "out" / "report.md");
    const std::string text((std::istreambuf_iterator<char>(md)), std::istreambuf_iterator<char>());
    EXPECT_NE(text.find("Decision: effect"), std::string::npos);

    // resume: nothing re-run, the same decision
    const auto stamp = fs::last_write_time(dir / "out" / "calibration" / "runs" / "batch_000" / "study.json");
    const ExplainReport again = run_explain(l, o);
    EXPECT_EQ(fs::last_write_time(dir / "out" / "calibration" / "runs" / "batch_000" / "study.json"), stamp);
    EXPECT_EQ(again.selection.decision, s.decision);
    EXPECT_DOUBLE_EQ(again.selection.error_after.nrmse, s.error_after.nrmse);

    // --from: the finished calibration is read, its files are not rewritten
    const fs::path cal_dir = dir / "out" / "calibration";
    const auto slurp = [](const fs::path& f) {
        std::ifstream in(f, std::ios::binary);
        return std::string((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    };
    std::vector<std::string> before;
    std::vector<fs::file_time_type> times;
    for (const char* name : {"calibration.json", "fit.csv", "history.csv"}) {
        before.push_back(slurp(cal_dir / name));
        times.push_back(fs::last_write_time(cal_dir / name));
    }
    ExplainOptions from = o;
    from.out_dir = (dir / "out_from").string();
    from.from_dir = cal_dir.string();
    const ExplainReport replay = run_explain(l, from);
    EXPECT_EQ(replay.selection.decision, s.decision);
    EXPECT_DOUBLE_EQ(replay.selection.error_before.nrmse, s.error_before.nrmse);
    std::size_t k = 0;
    for (const char* name : {"calibration.json", "fit.csv", "history.csv"}) {
        EXPECT_EQ(slurp(cal_dir / name), before[k]) << name;
        EXPECT_EQ(fs::last_write_time(cal_dir / name), times[k]) << name;
        ++k;
    }
    // nor its runs' tables, and the report names the loop's own file
    EXPECT_EQ(fs::last_write_time(cal_dir / "runs" / "batch_000" / "study.json"), stamp);
    const auto table = cal_dir / "runs" / "best" / "results.csv";
    const auto table_time = fs::last_write_time(table);
    (void)run_explain(l, from);
    EXPECT_EQ(fs::last_write_time(table), table_time);
    EXPECT_EQ(load_json_file((dir / "out_from" / "report.json").string()).at("loop"), (dir / "loop.json").string());

    // A DEM refit whose directory holds another refit stops the loop (it was
    // reported as "not fitted", and the report rewritten, exit 0), before the
    // report is written.
    nlohmann::json with_dem = loop;
    with_dem["effects"] = {"seating_slack", "rolling_resistance"};
    const LoopDefinition ld = read_loop(with_dem, (dir / "loop.json").string(), dir.path().string());
    ExplainOptions dem_from = from;
    dem_from.out_dir = (dir / "out_dem").string();
    const fs::path foreign = dir / "out_dem" / "dem" / "rolling_resistance" / "runs" / "batch_000";
    fs::create_directories(foreign);
    {
        std::ofstream f(foreign / "study.json");
        f << R"({"study": {"description": "another refit"}})" << "\n";
    }
    try {
        (void)run_explain(ld, dem_from);
        ADD_FAILURE() << "a refit directory holding another study was accepted";
    } catch (const StudyDirectoryMismatch& e) {
        EXPECT_NE(std::string(e.what()).find("the DEM refit of 'rolling_resistance'"), std::string::npos) << e.what();
    }
    EXPECT_FALSE(fs::exists(dir / "out_dem" / "report.json"));
    // calibrate into such a directory: the error names the definition
    DemCalibrationOptions co;
    co.out_dir = (dir / "out_dem" / "dem" / "rolling_resistance").string();
    co.run = o.run;
    try {
        (void)run_dem_calibration(l.calibration, co);
        ADD_FAILURE() << "a calibration directory holding another study was accepted";
    } catch (const StudyDirectoryMismatch& e) {
        const std::string w = e.what();
        EXPECT_NE(w.find((dir / "loop.json").string() + ": " + co.out_dir + " holds a calibration made from another definition"),
                  std::string::npos) << w;
    }

    // --from a calibration with a damaged record is refused (it was read as a
    // failed run, and the replay moved the intervals), and nothing is run there
    {
        fs::path rec;
        for (const auto& e : fs::directory_iterator(cal_dir / "runs" / "batch_000" / "cases")) {
            rec = e.path();
            break;
        }
        ASSERT_FALSE(rec.empty());
        const std::string whole = slurp(rec);
        std::ofstream(rec, std::ios::trunc) << whole.substr(0, whole.size() / 2);
        from.out_dir = (dir / "out_damaged").string();
        try {
            (void)run_explain(l, from);
            ADD_FAILURE() << "--from a calibration with a damaged record was accepted";
        } catch (const std::runtime_error& e) {
            EXPECT_NE(std::string(e.what()).find(rec.string() + " (or its curve) cannot be read"), std::string::npos)
                << e.what();
        }
        EXPECT_FALSE(fs::exists(dir / "out_damaged" / "report.json"));
        std::ofstream(rec, std::ios::trunc) << whole;
    }

    // --from an unfinished calibration is refused, and nothing is run there
    const fs::path best_cases = cal_dir / "runs" / "best" / "cases";
    fs::path removed;
    for (const auto& e : fs::directory_iterator(best_cases)) {
        removed = e.path();
        break;
    }
    ASSERT_FALSE(removed.empty());
    fs::remove(removed);
    from.out_dir = (dir / "out_unfinished").string();
    try {
        (void)run_explain(l, from);
        ADD_FAILURE() << "--from a calibration with a run missing was accepted";
    } catch (const std::runtime_error& e) {
        EXPECT_NE(std::string(e.what()).find("the calibration there is not finished"), std::string::npos) << e.what();
    }
    EXPECT_FALSE(fs::exists(removed)) << "the missing run was run into the --from directory";
}

}  // namespace
}  // namespace shearlab
