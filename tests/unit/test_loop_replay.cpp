// The effect selection replayed on DEM-made "measured" curves: three cases of
// scripts/loop_confusion_dem.py --sample enschede --loads 300 600 1000
// (about 1,125 spheres grown to a solid fraction of 0.62; one measured
// packing per load, never used by the fit; 6 seed replicates of the
// calibrated model; data/replays/README.md). Each file holds what `shearlab
// explain` hands to the selection: per test the measured force after the
// preparation and the six replicates' forces on the same points.
//
// The measured specimens are other packings than the model's, so each is
// stronger or weaker than the model's mean by a level of its own. In the
// compliance case that scatter fits the residual better, in BIC, than the
// compliance with one force scale: the first form of the level-per-test
// condition refuses the effect that is there. Its nested form (the
// compliance added to a level of its own for every test, against those
// levels alone) names it. The two other cases hold no effect of the
// catalogue that the specimens' scatter does not hide (a gain, which the
// calibrated friction takes, and no effect at all): the nested form must
// not name anything there.
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <map>
#include <sstream>
#include <string>
#include <vector>

#include "study/calibration/effect_selection.hpp"
#include "tests/unit/apparatus_effects.hpp"

namespace shearlab {
namespace {

std::vector<LoopTest> read_loop_replay(const std::string& path) {
    std::ifstream in(path);
    EXPECT_TRUE(in.good()) << path;
    std::string line;
    std::getline(in, line);  // header
    std::vector<LoopTest> tests;
    std::map<std::string, std::size_t> at;
    while (std::getline(in, line)) {
        std::stringstream ss(line);
        std::string cell;
        std::vector<std::string> c;
        while (std::getline(ss, cell, ',')) c.push_back(cell);
        if (c.size() < 6) continue;
        if (!at.count(c[0])) {
            at[c[0]] = tests.size();
            LoopTest t;
            t.name = c[0];
            t.context = {0.06, std::stod(c[1])};
            t.model_replicates_N.resize(c.size() - 4);
            tests.push_back(t);
        }
        LoopTest& t = tests[at[c[0]]];
        const double x = std::stod(c[2]);
        t.measured.x_m.push_back(x);
        t.measured.force_N.push_back(std::stod(c[3]));
        double sum = 0.0;
        std::vector<double> f;
        for (std::size_t k = 4; k < c.size(); ++k) {
            f.push_back(std::stod(c[k]));
            sum += f.back();
            t.model_replicates_N[k - 4].push_back(f.back());
        }
        const double mean = sum / static_cast<double>(f.size());
        double ss2 = 0.0;
        for (const double v : f) ss2 += (v - mean) * (v - mean);
        t.model.x_m.push_back(x);
        t.model.force_N.push_back(mean);
        t.model_sd_N.push_back(std::sqrt(ss2 / static_cast<double>(f.size() - 1)));
    }
    return tests;
}

using test::apparatus;

std::string replay(const char* name) { return std::string(SHEARLAB_DATA_DIR) + "/replays/" + name; }

}  // namespace

TEST(LoopReplay, ASharedComplianceIsNamedBeyondTheSpecimensLevels) {
    const std::vector<LoopTest> tests = read_loop_replay(replay("loop_dem_compliance.csv"));
    ASSERT_EQ(tests.size(), 3u);
    for (const LoopTest& t : tests) {
        ASSERT_EQ(t.model_replicates_N.size(), 6u);
        ASSERT_GT(t.measured.x_m.size(), 90u);
    }
    const double truth = 9.62059925736487e-07;  // m/N, the hidden compliance
    const SelectionReport r = select_effect(tests, apparatus());
    ASSERT_EQ(r.decision, "effect") << r.reason;
    ASSERT_TRUE(r.effect.has_value());
    EXPECT_EQ(*r.effect, "load_train_compliance");
    const CandidateResult* c = nullptr;
    for (const CandidateResult& k : r.candidates)
        if (k.name == "load_train_compliance") c = &k;
    ASSERT_NE(c, nullptr);
    // the first form refuses it, the nested form passes it
    EXPECT_LT(c->delta_bic_vs_levels, 0.0);
    EXPECT_GE(c->delta_bic_beyond_levels, r.options.bic_threshold);
    ASSERT_FALSE(r.effect_parameters.empty());
    const FittedParameter& p = r.effect_parameters.front();
    EXPECT_EQ(p.name, "load_train_compliance.compliance");
    EXPECT_LE(std::abs(p.value - truth), 2.0 * p.stderr_value) << p.value << " +- " << p.stderr_value;
    EXPECT_LT(r.error_after.nrmse, 0.6 * r.error_before.nrmse);

    SelectionOptions flat;
    flat.level_per_test_nested = false;
    const SelectionReport f = select_effect(tests, apparatus(), flat);
    EXPECT_NE(f.decision, "effect") << *f.effect;
}

TEST(LoopReplay, TheNestedLevelTestNamesNothingWithoutAnEffectItCanSee) {
    // a hidden gain of 1.235 (taken by the calibrated friction), and none
    for (const char* name : {"loop_dem_gain.csv", "loop_dem_none.csv"}) {
        const std::vector<LoopTest> tests = read_loop_replay(replay(name));
        ASSERT_EQ(tests.size(), 3u) << name;
        const SelectionReport r = select_effect(tests, apparatus());
        EXPECT_NE(r.decision, "effect") << name << ": " << (r.effect ? *r.effect : std::string()) << "; " << r.reason;
        // and at least one candidate was put to the nested test
        bool nested = false;
        for (const CandidateResult& c : r.candidates) nested = nested || std::isfinite(c.delta_bic_beyond_levels);
        EXPECT_TRUE(nested) << name;
    }
}

}  // namespace shearlab
