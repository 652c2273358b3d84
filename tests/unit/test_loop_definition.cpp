// The loop file (`shearlab explain`): a calibration definition plus the
// effects to try. Each bad entry is refused before any run with the file and
// the JSON path in the message; the effects resolve to the catalogue's rows.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <string>
#include <utility>

#include <nlohmann/json.hpp>

#include "study/calibration/explain.hpp"
#include "study/io/json_reader.hpp"
#include "tests/temp_dir.hpp"

namespace shearlab {
namespace {

// The scratch folder of these tests, with a measured curve that peaks at 1 mm.
struct Scratch {
    test::TempDir dir{"loopdef"};
    Scratch() {
        std::ofstream f(dir / "lab.csv");
        f << "d_mm,F_N\n";
        for (int i = 0; i < 60; ++i) {
            const double x = 0.05 * i;
            f << x << "," << 300.0 * x / (1.0 + x * x) << "\n";
        }
    }
};

const test::TempDir& scratch() {
    static const Scratch s;
    return s.dir;
}

nlohmann::json good() {
    return {{"base_case", std::string(SHEARLAB_DATA_DIR) + "/cases/enschede_sand.json"},
            {"tests",
             {{{"name", "lab"},
               {"file", "lab.csv"},
               {"format", "csv"},
               {"columns", {{"displacement", "d_mm"}, {"shear_force", "F_N"}}},
               {"normal_load", 441.0}}}},
            {"parameters", {{{"name", "friction"}, {"path", "contact.friction"}, {"min", 0.2}, {"max", 0.9}}}},
            {"budget", {{"points", 12}, {"batch", 2}, {"replicates", 3}}},
            {"effects", {"load_train_compliance", "seating_slack", "wall_friction"}}};
}

LoopDefinition read(const nlohmann::json& j) { return read_loop(j, "loop.json", scratch().path().string()); }

std::string error_of(const nlohmann::json& j) {
    try {
        (void)read(j);
    } catch (const SpecError& e) {
        return e.what();
    }
    return "";
}

TEST(LoopDefinition, ReadsTheCalibrationAndTheEffects) {
    const LoopDefinition l = read(good());
    ASSERT_EQ(l.effects.size(), 3u);
    EXPECT_EQ(l.effects[0]->name, "load_train_compliance");
    EXPECT_EQ(l.effects[2]->site, EffectSite::dem);
    ASSERT_EQ(l.calibration.parameters.size(), 1u);
    EXPECT_EQ(l.calibration.parameters[0].name, "friction");
    nlohmann::json all = good();
    all["effects"] = "all";
    all["selection"] = {{"bic_threshold", 12.0}, {"force_scale", false}, {"require_noise_after", false}};
    const LoopDefinition a = read(all);
    EXPECT_EQ(a.effects.size(), effect_registry().size());
    EXPECT_DOUBLE_EQ(a.selection.bic_threshold, 12.0);
    EXPECT_FALSE(a.selection.force_scale);
    EXPECT_FALSE(a.selection.require_noise_after);
}

TEST(LoopDefinition, BadEntriesNameTheFileAndPath) {
    auto expect = [](nlohmann::json j, const std::string& path, const std::string& what) {
        const std::string e = error_of(j);
        EXPECT_NE(e.find("loop.json"), std::string::npos) << e;
        EXPECT_NE(e.find(path), std::string::npos) << "expected path " << path << " in: " << e;
        EXPECT_NE(e.find(what), std::string::npos) << "expected '" << what << "' in: " << e;
    };
    nlohmann::json j = good();
    j.erase("effects");
    expect(j, "/effects", "effect names");
    j = good();
    j["effects"] = {"load_train_compliance", "grain_crushing"};
    expect(j, "/effects", "grain_crushing");
    j = good();
    j["effects"] = 3;
    expect(j, "/effects", "expected \"all\" or an array");
    j = good();
    j["selection"] = {{"bic_treshold", 10}};
    expect(j, "/selection", "bic_treshold");
    j = good();
    j["selection"] = {{"min_error_reduction", 1.5}};
    expect(j, "/selection/min_error_reduction", "1.5");
    j = good();
    // wall_friction adds 1 parameter to the calibrated 1: the refit needs at
    // least max(4 * 2, 2 + 3) = 8 initial points, 3 refinement steps and 3
    // replicates
    j["dem_refit"] = {{"points", 13}};
    expect(j, "/dem_refit", "points >= 14");
    j = good();
    j["dem_refit"] = {{"points", 14}, {"sweeps", 2}};
    expect(j, "/dem_refit", "sweeps");
    // a re-simulated effect whose runs at its bounds are not a valid case: the
    // ring gap at its 2 mm bound raises the shear plane above a specimen that
    // is high enough at the case's 0.5 mm
    j = good();
    j["set"] = {{"sample.height", 0.0185}};
    j["effects"] = {"load_train_compliance", "ring_gap"};
    expect(j, "/effects", "effect 'ring_gap' cannot be refitted");
    j["effects"] = {"load_train_compliance"};
    EXPECT_EQ(error_of(j), "");
    // "all" among names, and an unknown key at the top (the loop's own keys listed)
    j = good();
    j["effects"] = {"all", "seating_slack"};
    expect(j, "/effects", "\"all\" stands alone");
    j = good();
    j["effect"] = "all";
    expect(j, "/effect", "did you mean 'effects'");
    // a calibration entry is still checked by the calibration's reader
    j = good();
    j["budget"] = {{"points", 12}, {"replicaets", 3}};
    expect(j, "/budget", "replicaets");
    EXPECT_EQ(error_of(good()), "");
}

// The shipped loop files read (they name the measured Enschede files, which
// are not part of the repository: skipped, saying so, where they are absent)
// and hold the calibration they start from unchanged, so that `--from` a
// calibration made with it reuses its runs.
TEST(LoopDefinition, ShippedEnschedeLoopsMatchTheirCalibration) {
    const std::string dir = std::string(SHEARLAB_DATA_DIR) + "/calibrations/";
    const std::string measured = std::string(SHEARLAB_SOURCE_DIR) + "/../shared/research/measured/enschede_sand_utwente_ASM";
    if (!std::filesystem::exists(measured))
        GTEST_SKIP() << "the measured Enschede files are not at " << measured
                     << " (../shared/research/measured is not part of the repository)";
    const std::pair<const char*, const char*> loops[] = {
        {"enschede_loose_loop.json", "enschede_loose.json"},
        {"enschede_loose_loop_apparatus.json", "enschede_loose.json"},
        {"enschede_loose_dense_loop_apparatus.json", "enschede_loose_dense.json"},
        {"enschede_loose_dense_loop.json", "enschede_loose_dense.json"},
        {"enschede_loose_dense_loop_lid.json", "enschede_loose_dense.json"},
        {"enschede_loose_medium_loop_apparatus.json", "enschede_loose_medium.json"},
        {"enschede_loose_dense_wide_loop_apparatus.json", "enschede_loose_dense_wide.json"},
    };
    for (const auto& [name, calibration] : loops) {
        const LoopDefinition l = load_loop(dir + name);
        EXPECT_FALSE(l.effects.empty()) << name;
        nlohmann::json doc = load_json_file(dir + name);
        for (const char* k : {"effects", "selection", "dem_refit", "description"}) doc.erase(k);
        nlohmann::json c = load_json_file(dir + calibration);
        c.erase("description");
        EXPECT_EQ(doc, c) << name << ": the calibration part differs from " << calibration;
    }
    EXPECT_EQ(load_loop(dir + "enschede_loose_loop.json").effects.size(), effect_registry().size());
    EXPECT_EQ(load_loop(dir + "enschede_loose_dense_loop.json").effects.size(), effect_registry().size());
}

}  // namespace
}  // namespace shearlab

namespace shearlab {
namespace {

TEST(LoopReport, SaysWhenTheCalibrationEndsOnABound) {
    // A calibrated estimate on a bound of its search leaves the bound's misfit
    // in the residual, which an effect may then stand in for: report.md says
    // so, and says nothing for an estimate inside its bounds.
    SelectionReport r;
    r.decision = "none";
    r.reason = "no candidate supported";
    const auto cal = [](const nlohmann::json& at) {
        return nlohmann::json{{"parameters",
                               {{{"name", "friction"},
                                 {"unit", "-"},
                                 {"value", 0.9},
                                 {"interval_90", {0.5, 0.9}},
                                 {"identified", true},
                                 {"estimate_at_bound", at}}}}};
    };
    const std::string on = loop_report_markdown(r, cal("upper"));
    EXPECT_NE(on.find("The calibrated friction sits on the upper bound of its search"), std::string::npos) << on;
    EXPECT_NE(on.find("none is named while it lasts"), std::string::npos) << on;
    const std::string inside = loop_report_markdown(r, cal(nullptr));
    EXPECT_EQ(inside.find("sits on the"), std::string::npos) << inside;
    // the level-per-test condition is stated when it took part, in the form used
    EXPECT_EQ(inside.find("A level of its own for every test"), std::string::npos) << inside;
    r.level_per_test_reference = CandidateResult{};
    r.level_per_test_reference->bic = -120.0;
    std::string md = loop_report_markdown(r, cal(nullptr));
    EXPECT_NE(md.find("A level of its own for every test (the specimens' scatter, BIC -120)"), std::string::npos) << md;
    EXPECT_NE(md.find("added to those levels, beat them by Delta BIC >= 10"), std::string::npos) << md;
    r.options.level_per_test_nested = false;
    md = loop_report_markdown(r, cal(nullptr));
    EXPECT_EQ(md.find("added to those levels"), std::string::npos) << md;
}

TEST(LoopReport, EstimatesOnABoundAreListed) {
    // The guard of run_explain: which calibrated estimates sit on a bound.
    CalibrationDefinition d;
    d.parameters = {{"friction", {"contact.friction"}, 0.3, 0.9, false, "-"},
                    {"shear_modulus", {"material.shear_modulus"}, 5e7, 6e8, true, "Pa"}};
    CalibrationResult r;
    r.parameters.resize(2);
    r.parameters[0].name = "friction";
    r.parameters[1].name = "shear_modulus";
    r.parameters[0].value = 0.3;
    r.parameters[1].value = 1.5e8;
    std::vector<std::string> at = calibration_estimates_at_bound(d, r);
    ASSERT_EQ(at.size(), 1u);
    EXPECT_EQ(at[0], "friction = 0.3 on its lower bound");
    r.parameters[0].value = 0.45;
    EXPECT_TRUE(calibration_estimates_at_bound(d, r).empty());
    r.parameters[1].value = 6e8;
    at = calibration_estimates_at_bound(d, r);
    ASSERT_EQ(at.size(), 1u);
    EXPECT_EQ(at[0], "shear_modulus = 6e+08 Pa on its upper bound");
    // near a bound: friction 0.3015 is 0.25 % of its search from 0.3; the
    // modulus at 5.6e8 Pa is 2.8 % of its log search from 6e8
    r.parameters[0].value = 0.3015;
    r.parameters[1].value = 5.6e8;
    EXPECT_TRUE(calibration_estimates_at_bound(d, r).empty());
    at = calibration_estimates_at_bound(d, r, 0.01);
    ASSERT_EQ(at.size(), 1u);
    EXPECT_EQ(at[0], "friction = 0.3015 within 1 % of the search from its lower bound");
    r.parameters[1].value = 5.9e8;  // 0.65 % of the log search
    EXPECT_EQ(calibration_estimates_at_bound(d, r, 0.01).size(), 2u);
}

TEST(LoopReport, AForceFactorIsWithheldWhileTheLevelIsNotIdentified) {
    // A gain named after a calibration whose friction is not identified (its
    // 90 % interval most of the range) is the level the calibration could not
    // pin, not the load cell's: withheld. With the friction identified, or for
    // an effect that is not a force factor, nothing is withheld; a pair that
    // holds the gain is withheld too.
    CalibrationDefinition d;
    d.parameters = {{"friction", {"contact.friction"}, 0.3, 0.9, false, "-"}};
    CalibrationResult r;
    r.parameters.resize(1);
    r.parameters[0].name = "friction";
    r.parameters[0].value = 0.55;
    r.parameters[0].lower = 0.33;
    r.parameters[0].upper = 0.87;
    r.parameters[0].unit.identified = false;
    SelectionReport s;
    s.decision = "effect";
    s.effect = "load_cell_gain";
    // the candidates the selection reports, each with its rows
    for (const std::vector<std::string>& rows : std::vector<std::vector<std::string>>{
             {"load_cell_gain"}, {"load_cell_offset", "load_cell_gain"}, {"load_train_compliance"}}) {
        CandidateResult c;
        c.effects = rows;
        c.name = rows.size() == 1 ? rows[0] : rows[0] + "+" + rows[1];
        s.candidates.push_back(c);
    }
    const SelectionOptions opt;
    const std::string why = withhold_reason(d, r, s, opt);
    EXPECT_NE(why.find("did not identify friction (90 % interval 0.33 to 0.87)"), std::string::npos) << why;
    s.effect = "load_cell_offset+load_cell_gain";
    EXPECT_FALSE(withhold_reason(d, r, s, opt).empty());
    s.effect = "load_train_compliance";
    EXPECT_TRUE(withhold_reason(d, r, s, opt).empty());
    s.effect = "load_cell_gain";
    r.parameters[0].unit.identified = true;
    EXPECT_TRUE(withhold_reason(d, r, s, opt).empty());
    // the bound rule comes first, and applies to any effect, also just short of the bound
    r.parameters[0].value = 0.8985;
    s.effect = "load_train_compliance";
    EXPECT_NE(withhold_reason(d, r, s, opt).find("within 1 % of the search from its upper bound"), std::string::npos);
    r.parameters[0].value = 0.9;
    s.effect = "load_train_compliance";
    EXPECT_NE(withhold_reason(d, r, s, opt).find("on its upper bound"), std::string::npos);
    SelectionOptions no_bound;
    no_bound.withhold_at_calibration_bound = false;
    EXPECT_TRUE(withhold_reason(d, r, s, no_bound).empty());
    s.decision = "none";
    s.effect.reset();
    EXPECT_TRUE(withhold_reason(d, r, s, opt).empty());
}

}  // namespace
}  // namespace shearlab
