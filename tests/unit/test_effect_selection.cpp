// The selection on synthetic curves: a fixed smooth "model" curve, and a
// "measured" one made from it with one hidden apparatus effect (parameter
// drawn within its bounds from a fixed seed) plus white noise, or with noise
// only, or with an effect the catalogue does not hold (a ripple, a mid-curve
// step). The selection is told nothing of what was put in.
//
// Numbers: the model peaks at 300 N at 1.2 mm (F = 300 (x/b) exp(1 - x/b))
// on 0..4 mm every 0.02 mm (201 points); noise sd 3 N (1 % of the peak), and
// the seed band given as that sd. Hidden parameters are drawn between 50 %
// and 100 % of the way from the neutral value to a bound: closer to neutral
// the weaker effects (area correction: lambda F x / W is 1.6 % of the force at
// the peak for lambda = 0.5) sink into the noise, where `none` is the right
// answer and not a miss.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <numbers>
#include <random>
#include <string>
#include <tuple>
#include <utility>
#include <vector>

#include "study/calibration/effect_selection.hpp"
#include "study/calibration/explain.hpp"
#include "tests/unit/apparatus_effects.hpp"
#include "study/io/measured_curve.hpp"
#include "tests/temp_dir.hpp"

namespace shearlab {
namespace {

constexpr double k_noise = 3.0;

class Gauss {
public:
    explicit Gauss(std::uint64_t seed) : g_(seed) {}
    double uniform() { return (static_cast<double>(g_() >> 11) + 0.5) * 0x1.0p-53; }
    double operator()() {
        const double a = uniform(), b = uniform();
        return std::sqrt(-2.0 * std::log(a)) * std::cos(2.0 * std::numbers::pi * b);
    }

private:
    std::mt19937_64 g_;
};

SignalCurve model_curve(double peak = 300.0) {
    SignalCurve c;
    for (std::size_t i = 0; i <= 200; ++i) {
        const double x = 2e-5 * static_cast<double>(i), t = x / 1.2e-3;
        c.x_m.push_back(x);
        c.force_N.push_back(peak * t * std::exp(1.0 - t));
    }
    return c;
}

// y of curve c at x, extrapolated linearly beyond its ends.
double at(const SignalCurve& c, double x) {
    const std::size_t n = c.x_m.size();
    std::size_t j = 0;
    while (j + 2 < n && c.x_m[j + 1] < x) ++j;
    return c.force_N[j] + (x - c.x_m[j]) / (c.x_m[j + 1] - c.x_m[j]) * (c.force_N[j + 1] - c.force_N[j]);
}

// outside the catalogue: a ripple, a mid-record step, and a displacement
// transducer 15 % high (the record at x reads the truth at x / 1.15); and,
// for the sweep of what the catalogue does not hold: noise correlated along
// the record (AR(1), 0.9 per 0.02 mm, the same 3 N sd), five spikes of
// +-40 N, a load cell that saturates at 92 % of the peak, a force read to
// 5 N steps, and friction in the apparatus (4 % of the normal load,
// mobilised over 0.1 mm)
enum class Extra { none, ripple, step, stretch, red_noise, spikes, saturation, quantised, machine_friction };

// A test whose measured curve is the model with `effect` at `params` (none
// when empty), an optional out-of-catalogue extra, and noise of `seed`.
LoopTest make_test(const std::string& effect, const std::vector<double>& params, std::uint64_t seed,
                   Extra extra = Extra::none, double peak = 300.0) {
    LoopTest t;
    t.name = std::string("t") + std::to_string(seed);
    t.model = model_curve(peak);
    t.model_sd_N.assign(t.model.x_m.size(), k_noise);
    t.context = {0.06, peak * 1.5};
    SignalCurve truth = t.model;
    if (!effect.empty()) truth = apply_effect(*select_effects({effect}).front(), t.model, params, t.context);
    Gauss g(seed);
    const double top = *std::max_element(truth.force_N.begin(), truth.force_N.end());
    double red = 0.0;
    for (const double x : t.model.x_m) {
        const double white = g();
        red = x == 0.0 ? k_noise * white : 0.9 * red + std::sqrt(1.0 - 0.81) * k_noise * white;
        double f = at(truth, extra == Extra::stretch ? x / 1.15 : x);
        if (extra == Extra::saturation) f = std::min(f, 0.92 * top);
        if (extra == Extra::machine_friction) f += 0.04 * t.context.normal_load_N * (1.0 - std::exp(-x / 0.1e-3));
        f += extra == Extra::red_noise ? red : k_noise * white;
        if (extra == Extra::ripple) f += 10.0 * std::sin(2.0 * std::numbers::pi * x / 0.5e-3);
        if (extra == Extra::step && x > 2.5e-3) f += 25.0;
        if (extra == Extra::quantised) f = 5.0 * std::round(f / 5.0);
        t.measured.x_m.push_back(x);
        t.measured.force_N.push_back(f);
    }
    if (extra == Extra::spikes)
        for (int k = 0; k < 5; ++k) {
            const auto i = static_cast<std::size_t>(g.uniform() * static_cast<double>(t.measured.x_m.size() - 1));
            t.measured.force_N[i] += (k % 2 ? -40.0 : 40.0);
        }
    return t;
}

// A parameter 50-100 % of the way from neutral to a bound (either side when
// both exist).
std::vector<double> draw(const EffectDefinition& e, Gauss& g) {
    std::vector<double> p;
    for (const EffectParameter& q : e.parameters) {
        const double u = 0.5 + 0.5 * g.uniform();
        const bool up = q.neutral <= q.lower || (q.neutral < q.upper && g.uniform() < 0.5);
        p.push_back(up ? q.neutral + u * (q.upper - q.neutral) : q.neutral - u * (q.neutral - q.lower));
    }
    return p;
}

using test::apparatus;

// The sweeps' candidates: the apparatus rows, less the one named by the
// environment variable SWEEP_WITHOUT (to sweep the same cases as the
// catalogue holds without that row).
std::vector<const EffectDefinition*> sweep_candidates() {
    const char* without = std::getenv("SWEEP_WITHOUT");
    std::vector<const EffectDefinition*> c;
    for (const EffectDefinition* e : apparatus())
        if (!without || e->name != without) c.push_back(e);
    return c;
}

const FittedParameter* find(const std::vector<FittedParameter>& ps, const std::string& name) {
    for (const FittedParameter& p : ps)
        if (p.name == name) return &p;
    return nullptr;
}

// Error after halved, or down to the noise (1.25 x its NRMSE share: the fit
// cannot go below the noise, and for a weak effect half the error before is
// below it).
void expect_error_drop(const SelectionReport& r) {
    const double noise_nrmse = std::sqrt(r.misfit_noise);
    EXPECT_LE(r.error_after.nrmse, std::max(0.5 * r.error_before.nrmse, 1.25 * noise_nrmse))
        << "before " << r.error_before.nrmse << " after " << r.error_after.nrmse;
}

TEST(EffectSelection, NamesAHiddenOffsetAndRecoversIt) {
    const SelectionReport r = select_effect({make_test("load_cell_offset", {-12.0}, 3)}, apparatus());
    ASSERT_EQ(r.decision, "effect") << r.reason;
    ASSERT_EQ(*r.effect, "load_cell_offset");
    const FittedParameter* p = find(r.effect_parameters, "load_cell_offset.offset");
    ASSERT_NE(p, nullptr);
    EXPECT_LE(std::abs(p->value + 12.0), 2.0 * p->stderr_value) << p->value << " +- " << p->stderr_value;
    EXPECT_LT(p->stderr_value, 2.0);  // 3 N noise over 201 points: well below a newton
    expect_error_drop(r);
    EXPECT_LE(r.error_after.nrmse, 0.5 * r.error_before.nrmse);
}

TEST(EffectSelection, NamesApparatusFrictionAndTellsItFromAnOffset) {
    // mu = 0.04, mobilised over 0.03 mm, at peaks of 150, 300 and 500 N
    // (normal loads 225, 450 and 750 N): 9, 18 and 30 N. One coefficient for
    // the three; a load-cell offset would be the same newtons at each.
    std::vector<LoopTest> tests;
    for (const double peak : {150.0, 300.0, 500.0})
        tests.push_back(make_test("apparatus_friction", {0.04, 0.03e-3}, 40 + static_cast<std::uint64_t>(peak),
                                  Extra::none, peak));
    const SelectionReport r = select_effect(tests, apparatus());
    ASSERT_EQ(r.decision, "effect") << r.reason;
    EXPECT_EQ(*r.effect, "apparatus_friction") << r.reason;
    const FittedParameter* p = find(r.effect_parameters, "apparatus_friction.coefficient");
    ASSERT_NE(p, nullptr);
    EXPECT_LE(std::abs(p->value - 0.04), 2.0 * p->stderr_value) << p->value << " +- " << p->stderr_value;
    expect_error_drop(r);
    // A 20 N offset of the load cell on the same three: the offset, not the friction.
    std::vector<LoopTest> off;
    for (const double peak : {150.0, 300.0, 500.0})
        off.push_back(make_test("load_cell_offset", {20.0}, 50 + static_cast<std::uint64_t>(peak), Extra::none, peak));
    const SelectionReport o = select_effect(off, apparatus());
    ASSERT_EQ(o.decision, "effect") << o.reason;
    EXPECT_EQ(*o.effect, "load_cell_offset") << o.reason;
}

// With no effect named, report.md says what sizes of each apparatus effect
// the data cannot exclude (its fit within 2 standard errors, inside the
// bounds), and report.json has the range per parameter. A weak offset of 2 N
// under 3 N of noise is not named, and its range holds it (a 2-sigma range
// holds the truth 95 % of the time: at least 5 of 6 asked); the noise-only
// records' ranges hold the neutral value. A named effect has no such section.
TEST(EffectSelection, SaysWhatTheDataCannotExclude) {
    const nlohmann::json cal{{"parameters", nlohmann::json::array()}};
    std::size_t unnamed = 0, held = 0, neutral_held = 0, noise_cases = 0;
    for (std::uint64_t k = 0; k < 6; ++k) {
        const SelectionReport r = select_effect({make_test("load_cell_offset", {0.5}, 700 + k)}, apparatus());
        if (r.decision == "effect") continue;
        ++unnamed;
        for (const CandidateResult& c : r.candidates)
            if (c.name == "load_cell_offset") {
                ASSERT_FALSE(c.parameters.empty());
                const FittedParameter& p = c.parameters.front();
                EXPECT_EQ(p.lower, -30.0);
                EXPECT_EQ(p.upper, 30.0);
                EXPECT_LT(p.range_high() - p.range_low(), 20.0) << "a range as wide as the bounds says nothing";
                held += (p.range_low() <= 0.5 && 0.5 <= p.range_high()) ? 1 : 0;
            }
        const std::string md = loop_report_markdown(r, cal);
        EXPECT_NE(md.find("## What the data cannot exclude"), std::string::npos) << md;
        EXPECT_NE(md.find("| load_cell_offset | offset |"), std::string::npos) << md;
        const nlohmann::json j = to_json(r);
        for (const auto& c : j["candidates"])
            if (c["name"] == "load_cell_offset") {
                EXPECT_TRUE(c["parameters"]["load_cell_offset.offset"].contains("range_2se")) << c.dump();
                EXPECT_FALSE(c["parameters"]["force_scale"].contains("range_2se")) << c.dump();
            }
    }
    EXPECT_GE(unnamed, 5u);
    EXPECT_GE(held, unnamed - 1) << held << " of " << unnamed;
    for (std::uint64_t k = 0; k < 4; ++k) {
        const SelectionReport r = select_effect({make_test("", {}, 720 + k)}, apparatus());
        ASSERT_EQ(r.decision, "none") << r.reason;
        for (const CandidateResult& c : r.candidates) {
            if (c.effects.size() != 1 || c.parameters.empty()) continue;
            ++noise_cases;
            const FittedParameter& p = c.parameters.front();
            const double n = select_effects({c.effects.front()}).front()->parameters.front().neutral;
            neutral_held += (p.range_low() <= n && n <= p.range_high()) ? 1 : 0;
        }
    }
    EXPECT_GE(static_cast<double>(neutral_held), 0.9 * static_cast<double>(noise_cases))
        << neutral_held << " of " << noise_cases;
    const SelectionReport named = select_effect({make_test("load_cell_offset", {-12.0}, 3)}, apparatus());
    ASSERT_EQ(named.decision, "effect");
    EXPECT_EQ(loop_report_markdown(named, cal).find("cannot exclude"), std::string::npos);
}

TEST(EffectSelection, NamesHiddenComplianceOverSeveralLoads) {
    // Three normal loads, one compliance for all: pooled.
    std::vector<LoopTest> tests;
    for (const double peak : {150.0, 300.0, 500.0})
        tests.push_back(make_test("load_train_compliance", {6e-7}, static_cast<std::uint64_t>(peak), Extra::none, peak));
    const SelectionReport r = select_effect(tests, select_effects({"all"}));
    ASSERT_EQ(r.decision, "effect") << r.reason;
    ASSERT_EQ(*r.effect, "load_train_compliance");
    const FittedParameter* p = find(r.effect_parameters, "load_train_compliance.compliance");
    ASSERT_NE(p, nullptr);
    EXPECT_LE(std::abs(p->value - 6e-7), 2.0 * p->stderr_value);
    EXPECT_LE(r.error_after.nrmse, 0.5 * r.error_before.nrmse);
    // one compliance for every load: fitted on two tests it predicts the third
    bool checked = false;
    for (const CandidateResult& c : r.candidates)
        if (c.name == "load_train_compliance") {
            ASSERT_TRUE(std::isfinite(c.cv_misfit));
            EXPECT_TRUE(c.cv_passes);
            EXPECT_LT(c.cv_misfit, 0.25 * r.cv_misfit_before);
            checked = true;
        }
    EXPECT_TRUE(checked);
    // The dem rows were listed but not fitted (no DEM refit given).
    std::size_t unfitted = 0, dem_rows = 0;
    for (const CandidateResult& c : r.candidates)
        if (c.site == "dem") {
            EXPECT_FALSE(c.fitted);
            ++unfitted;
        }
    for (const EffectDefinition& e : effect_registry()) dem_rows += e.site == EffectSite::dem ? 1 : 0;
    EXPECT_GE(dem_rows, 2u);  // the issue's floor: two re-simulated candidates at least
    EXPECT_EQ(unfitted, dem_rows);
}

TEST(EffectSelection, AnEffectInOneTestOfThreeFailsCrossValidation) {
    // Three normal loads; only the 300 N record carries the effect (an
    // artefact of one test). One parameter for every test cannot carry over
    // from that test to the others, and the left-out tests show it; and that
    // test's own level explains it as well. With the default thresholds the
    // in-sample conditions already refuse these; with permissive ones (Delta
    // BIC 2, no structure or error condition) the cross-validation and the
    // level per test stand between the artefact and a name, each alone.
    struct Case {
        const char* effect;
        double value;
    };
    const Case cases[] = {{"seating_slack", 0.4e-3}, {"displacement_offset", 0.25e-3}, {"load_cell_offset", 25.0},
                          {"load_cell_gain", 1.2}, {"load_train_compliance", 8e-7}, {"area_correction", 0.8}};
    SelectionOptions loose;
    loose.bic_threshold = 2.0;
    loose.min_structure_removed = 0.0;
    loose.min_error_reduction = 0.0;
    loose.require_noise_after = false;  // the two guards under test, each alone
    SelectionOptions loose_no_cv = loose;
    loose_no_cv.cross_validation = false;
    loose_no_cv.level_per_test_nested = false;  // the level per test in its first form alone
    SelectionOptions loose_nested_no_cv = loose;
    loose_nested_no_cv.cross_validation = false;
    SelectionOptions loose_neither = loose_no_cv;
    loose_neither.level_per_test = false;
    SelectionOptions loose_cv_only = loose;
    loose_cv_only.level_per_test = false;
    std::size_t named_without_cv = 0, named_without_either = 0, named_cv_only = 0, named_nested_no_cv = 0;
    for (const Case& k : cases)
        for (const std::uint64_t seed : {11u, 12u}) {
            std::vector<LoopTest> tests;
            for (const double peak : {150.0, 300.0, 500.0}) {
                const bool carries = peak == 300.0;
                tests.push_back(make_test(carries ? k.effect : "", carries ? std::vector<double>{k.value}
                                                                           : std::vector<double>{},
                                          seed * 1000 + static_cast<std::uint64_t>(peak), Extra::none, peak));
            }
            const SelectionReport r = select_effect(tests, apparatus());
            EXPECT_NE(r.decision, "effect") << k.effect << " seed " << seed << ": " << r.reason;
            ASSERT_TRUE(std::isfinite(r.cv_misfit_before));
            const SelectionReport c = select_effect(tests, apparatus(), loose);
            EXPECT_NE(c.decision, "effect") << k.effect << " seed " << seed << ", permissive: " << c.reason;
            const SelectionReport w = select_effect(tests, apparatus(), loose_no_cv);
            EXPECT_FALSE(std::isfinite(w.cv_misfit_before));
            if (w.decision == "effect") ++named_without_cv;
            const SelectionReport n = select_effect(tests, apparatus(), loose_nested_no_cv);
            if (n.decision == "effect") ++named_nested_no_cv;
            const SelectionReport u = select_effect(tests, apparatus(), loose_cv_only);
            if (u.decision == "effect") ++named_cv_only;
            const SelectionReport v = select_effect(tests, apparatus(), loose_neither);
            EXPECT_FALSE(v.level_per_test_reference.has_value());
            if (v.decision == "effect") ++named_without_either;
        }
    // Without the cross-validation and the level per test the permissive
    // selection names 4 of the 12 (load_cell_gain twice for a gain, once for
    // an offset, area_correction once). Each of the two conditions refuses
    // them alone: an effect in one test is explained as well by that test's
    // own level.
    EXPECT_GE(named_without_either, 3u);
    EXPECT_EQ(named_without_cv, 0u);  // the level per test alone, its first form
    EXPECT_EQ(named_cv_only, 0u);     // the cross-validation alone
    // The nested form of the level per test (an effect added to a level of
    // its own for every test) guards against a level artefact, not against a
    // shape in one record: alone, with these permissive thresholds, it lets
    // one-test area corrections (and an offset as a pair) through. The
    // cross-validation refuses them (the permissive run with both on, above).
    EXPECT_GE(named_nested_no_cv, 1u);
}

TEST(EffectSelection, LevelPerTestStandsForIndependentSpecimens) {
    // Three loads, no effect, but the 500 N specimen 15 % weaker than the
    // model (a packing far out in the band, as a DEM-made test had). Each
    // test's own level fits that (scales 1, 1, 0.85 within the noise,
    // inside the scale's bounds 0.8-1.25); a gain or an offset shared by the tests cannot, yet with the
    // reference off the permissive selection supports them. With it on, no
    // candidate is supported.
    // The same three tests with a real gain of 1.2 in all of them: the gain
    // passes the reference (one parameter against three that fit no better).
    SelectionOptions loose;
    loose.bic_threshold = 2.0;
    loose.min_structure_removed = 0.0;
    loose.min_error_reduction = 0.0;
    loose.cross_validation = false;
    loose.require_noise_after = false;
    SelectionOptions loose_off = loose;
    loose_off.level_per_test = false;
    std::vector<LoopTest> weak, gained;
    for (const double peak : {150.0, 300.0, 500.0}) {
        LoopTest t = make_test("", {}, 40 + static_cast<std::uint64_t>(peak), Extra::none, peak);
        if (peak == 500.0)
            for (double& f : t.measured.force_N) f *= 0.85;
        weak.push_back(t);
        gained.push_back(make_test("load_cell_gain", {1.2}, 60 + static_cast<std::uint64_t>(peak), Extra::none, peak));
    }
    const SelectionReport on = select_effect(weak, apparatus(), loose);
    ASSERT_TRUE(on.level_per_test_reference.has_value());
    const std::vector<FittedParameter>& lv = on.level_per_test_reference->parameters;
    ASSERT_EQ(lv.size(), 3u);
    EXPECT_NEAR(lv[0].value, 1.0, 0.03);  // 3 N of noise on peaks of 150-500 N
    EXPECT_NEAR(lv[1].value, 1.0, 0.03);
    EXPECT_NEAR(lv[2].value, 0.85, 0.03);
    for (const FittedParameter& q : lv) EXPECT_FALSE(q.at_bound) << q.name;
    const auto supported = [](const SelectionReport& r) {
        std::size_t n = 0;
        for (const CandidateResult& c : r.candidates) n += c.supported ? 1 : 0;
        return n;
    };
    EXPECT_NE(on.decision, "effect") << on.reason;
    EXPECT_EQ(supported(on), 0u);
    const SelectionReport off = select_effect(weak, apparatus(), loose_off);
    EXPECT_FALSE(off.level_per_test_reference.has_value());
    EXPECT_GE(supported(off), 1u) << off.reason;  // what the reference refuses (an offset, a gain)
    const nlohmann::json j = to_json(on);
    EXPECT_TRUE(j["criterion"].contains("level_per_test_reference"));
    EXPECT_TRUE(j["candidates"][0]["criterion"].contains("delta_bic_vs_level_per_test"));

    const SelectionReport g = select_effect(gained, apparatus());
    EXPECT_EQ(g.decision, "effect") << g.reason;
    ASSERT_TRUE(g.effect.has_value());
    EXPECT_EQ(*g.effect, "load_cell_gain");
    for (const CandidateResult& c : g.candidates)
        if (c.name == "load_cell_gain") {
            EXPECT_TRUE(c.beats_levels);
            EXPECT_GE(c.delta_bic_vs_levels, 0.0);
        }
}

// A drift of the load cell's zero, the same newtons in every test (not a
// level: it grows from zero along the record), over three loads: named, its
// rate recovered within two standard errors, the error halved.
TEST(EffectSelection, NamesAHiddenDriftOverSeveralLoads) {
    std::vector<LoopTest> tests;
    for (const double peak : {150.0, 300.0, 500.0})
        tests.push_back(make_test("load_cell_drift", {-3500.0}, 70 + static_cast<std::uint64_t>(peak), Extra::none, peak));
    const SelectionReport r = select_effect(tests, apparatus());
    ASSERT_EQ(r.decision, "effect") << r.reason;
    EXPECT_EQ(*r.effect, "load_cell_drift");
    const FittedParameter* f = find(r.effect_parameters, "load_cell_drift.rate");
    ASSERT_NE(f, nullptr);
    EXPECT_LE(std::abs(f->value + 3500.0), 2.0 * f->stderr_value) << f->value << " +- " << f->stderr_value;
    expect_error_drop(r);
}

// Adequacy: a candidate is named only when what it leaves passes the noise
// check. A mid-record step (outside the catalogue) over three loads is taken
// in large part by a drift, and without the condition the drift is named in
// some seeds; with it, never, and the reason says that structure remains.
// The same for a hidden drift when the drift is not among the candidates:
// without the condition a shared load-cell offset is named for it.
TEST(EffectSelection, AnEffectThatLeavesStructureIsNotNamed) {
    SelectionOptions off;
    off.require_noise_after = false;
    std::vector<const EffectDefinition*> no_drift;
    for (const EffectDefinition* e : apparatus())
        if (e->name != "load_cell_drift") no_drift.push_back(e);
    std::size_t step_named_off = 0, drift_named_off = 0;
    std::string log;
    for (std::uint64_t k = 0; k < 6; ++k) {
        std::vector<LoopTest> step, drift;
        for (const double peak : {300.0, 150.0, 500.0}) {
            const auto seed = 1950 + 3 * k + static_cast<std::uint64_t>(peak);
            step.push_back(make_test("", {}, seed, Extra::step, peak));
            drift.push_back(make_test("load_cell_drift", {k % 2 ? -4000.0 : 4000.0}, seed + 7, Extra::none, peak));
        }
        const SelectionReport s_on = select_effect(step, apparatus());
        const SelectionReport s_off = select_effect(step, apparatus(), off);
        const SelectionReport d_on = select_effect(drift, no_drift);
        const SelectionReport d_off = select_effect(drift, no_drift, off);
        EXPECT_NE(s_on.decision, "effect") << "step, seed " << k << ": " << s_on.reason;
        EXPECT_NE(d_on.decision, "effect") << "drift without its row, seed " << k << ": " << d_on.reason;
        step_named_off += s_off.decision == "effect" ? 1 : 0;
        drift_named_off += d_off.decision == "effect" ? 1 : 0;
        log += "step: " + s_off.decision + " " + s_off.effect.value_or("") + " | drift without its row: " +
               d_off.decision + " " + d_off.effect.value_or("") + "\n";
        bool noted = false;
        for (const CandidateResult& c : s_on.candidates) noted = noted || !c.adequate;
        EXPECT_TRUE(noted) << "no candidate marked as leaving structure, seed " << k;
        // where the named one of the permissive run passed every other condition, the reason says so
        if (s_off.decision == "effect") {
            EXPECT_NE(s_on.reason.find("passes every condition but leaves structure"), std::string::npos) << s_on.reason;
        }
    }
    // what the condition stands between (with it off): names for both
    EXPECT_GE(step_named_off, 2u) << log;
    EXPECT_GE(drift_named_off, 3u) << log;
}

// Noise-free records (a synthetic curve made without noise), with the seed
// band at 3 N or at zero: the model exactly is `none`, a compliance or an
// offset applied exactly is named. A residual fitted to round-off has long
// runs of nothing, and ln S of a misfit near zero would reward whichever fit
// stopped closest to it; both are read as what they are (below the noise, and
// S floored at an NRMSE of 0.01 %).
TEST(EffectSelection, NoiseFreeRecordsAreJudgedToo) {
    for (const double sd : {3.0, 0.0})
        for (const std::string effect : {"", "load_train_compliance", "load_cell_offset"}) {
            LoopTest t;
            t.name = "exact";
            t.model = model_curve();
            t.context = {0.06, 450.0};
            t.model_sd_N.assign(t.model.x_m.size(), sd);
            const std::vector<double> p{effect == "load_cell_offset" ? 10.0 : 5e-7};
            const SignalCurve truth =
                effect.empty() ? t.model : apply_effect(*select_effects({effect}).front(), t.model, p, t.context);
            for (const double x : t.model.x_m) {
                t.measured.x_m.push_back(x);
                t.measured.force_N.push_back(at(truth, x));
            }
            const SelectionReport r = select_effect({t}, apparatus());
            if (effect.empty()) {
                EXPECT_EQ(r.decision, "none") << "band " << sd << ": " << r.reason;
            } else {
                ASSERT_EQ(r.decision, "effect") << effect << ", band " << sd << ": " << r.reason;
                EXPECT_EQ(*r.effect, effect);
                const FittedParameter* f = find(r.effect_parameters, effect + "." + (effect == "load_cell_offset" ? "offset" : "compliance"));
                ASSERT_NE(f, nullptr);
                EXPECT_NEAR(f->value, p[0], 0.01 * p[0]);
            }
        }
}

// With a vertical channel in the record and the model, the loop's curves
// carry it before and after: a hidden compliance moves the vertical
// displacement along x with the force, and the named effect's curve is
// closer to the measured one than the model's before it.
TEST(EffectSelection, CurvesCarryTheVerticalChannel) {
    LoopTest t = make_test("", {}, 21);
    for (const double x : t.model.x_m) t.model.vertical_m.push_back(0.3e-3 * std::tanh(x / 1.5e-3) - 0.02e-3 * x / 1e-3);
    const SignalCurve truth = apply_effect(*select_effects({"load_train_compliance"}).front(), t.model, {8e-7}, t.context);
    Gauss g(22);
    t.measured = {};
    for (const double x : t.model.x_m) {
        t.measured.x_m.push_back(x);
        t.measured.force_N.push_back(at(truth, x) + k_noise * g());
        // the vertical of the truth at x, linearly
        std::size_t j = 0;
        while (j + 2 < truth.x_m.size() && truth.x_m[j + 1] < x) ++j;
        const double w = (x - truth.x_m[j]) / (truth.x_m[j + 1] - truth.x_m[j]);
        t.measured.vertical_m.push_back(truth.vertical_m[j] + w * (truth.vertical_m[j + 1] - truth.vertical_m[j]));
    }
    const SelectionReport r = select_effect({t}, apparatus());
    ASSERT_EQ(r.decision, "effect") << r.reason;
    EXPECT_EQ(*r.effect, "load_train_compliance");
    ASSERT_EQ(r.curves.size(), 1u);
    const LoopCurves& c = r.curves[0];
    ASSERT_EQ(c.measured_v_m.size(), c.x_m.size());
    ASSERT_EQ(c.before_v_m.size(), c.x_m.size());
    ASSERT_EQ(c.after_v_m.size(), c.x_m.size());
    double before = 0.0, after = 0.0;
    for (std::size_t i = 0; i < c.x_m.size(); ++i) {
        before += std::pow(c.measured_v_m[i] - c.before_v_m[i], 2);
        after += std::pow(c.measured_v_m[i] - c.after_v_m[i], 2);
    }
    EXPECT_LT(after, 0.25 * before) << "vertical misfit before " << before << ", after " << after;
    // without a vertical channel in the record, none in the curves
    const SelectionReport n = select_effect({make_test("load_train_compliance", {8e-7}, 23)}, apparatus());
    ASSERT_FALSE(n.curves.empty());
    EXPECT_TRUE(n.curves[0].measured_v_m.empty());
}

// A seed band of zero (a calibration with one replicate, or none) is no
// noise level: the record's own point-to-point noise stands in for it, as in
// the decision `none`. A 20 N offset in 3 N of white noise is then named, and
// the record without it is `none`.
TEST(EffectSelection, AZeroSeedBandFallsBackToTheRecordsOwnNoise) {
    LoopTest t = make_test("load_cell_offset", {20.0}, 24);
    t.model_sd_N.assign(t.model.x_m.size(), 0.0);
    const SelectionReport r = select_effect({t}, apparatus());
    ASSERT_EQ(r.decision, "effect") << r.reason;
    EXPECT_EQ(*r.effect, "load_cell_offset");
    EXPECT_GT(r.misfit_noise, 0.0);
    LoopTest n = make_test("", {}, 25);
    n.model_sd_N.assign(n.model.x_m.size(), 0.0);
    EXPECT_EQ(select_effect({n}, apparatus()).decision, "none");
}

TEST(EffectSelection, NamesAHiddenPair) {
    // Compliance 5e-7 m/N and a -12 N load-cell offset together: the offset
    // alone explains little (the force scale takes part of it), so the pair
    // is found by pairing the best single with every other one.
    LoopTest t = make_test("", {}, 7);
    SignalCurve truth = apply_effect(*select_effects({"load_train_compliance"}).front(), t.model, {5e-7}, t.context);
    truth = apply_effect(*select_effects({"load_cell_offset"}).front(), truth, {-12.0}, t.context);
    Gauss g(57);
    for (std::size_t i = 0; i < t.measured.x_m.size(); ++i) t.measured.force_N[i] = at(truth, t.measured.x_m[i]) + k_noise * g();
    const SelectionReport r = select_effect({t}, apparatus());
    ASSERT_EQ(r.decision, "effect") << r.reason;
    ASSERT_EQ(*r.effect, "load_train_compliance+load_cell_offset");
    const FittedParameter* c = find(r.effect_parameters, "load_train_compliance.compliance");
    const FittedParameter* o = find(r.effect_parameters, "load_cell_offset.offset");
    ASSERT_TRUE(c != nullptr && o != nullptr);
    EXPECT_LE(std::abs(c->value - 5e-7), 2.0 * c->stderr_value) << c->value << " +- " << c->stderr_value;
    EXPECT_LE(std::abs(o->value + 12.0), 2.0 * o->stderr_value) << o->value << " +- " << o->stderr_value;
    EXPECT_LE(r.error_after.nrmse, 0.5 * r.error_before.nrmse);
}

TEST(EffectSelection, NoiseOnlyIsNone) {
    for (std::uint64_t seed : {21u, 22u, 23u}) {
        const SelectionReport r = select_effect({make_test("", {}, seed)}, apparatus());
        EXPECT_EQ(r.decision, "none") << "seed " << seed << ": " << r.reason;
        EXPECT_FALSE(r.effect.has_value());
    }
}

TEST(EffectSelection, OutsideTheCatalogueIsNeverNamed) {
    const SelectionReport ripple = select_effect({make_test("", {}, 31, Extra::ripple)}, apparatus());
    EXPECT_NE(ripple.decision, "effect") << *ripple.effect << ": " << ripple.reason;
    EXPECT_EQ(ripple.decision, "unexplained");
    // The description names the ripple's wavelength: 0.5 mm.
    EXPECT_NEAR(ripple.residual_before.tests[0].spectrum.dominant_wavelength_m, 0.5e-3, 0.05e-3);
    const SelectionReport step = select_effect({make_test("", {}, 32, Extra::step)}, apparatus());
    EXPECT_NE(step.decision, "effect") << *step.effect << ": " << step.reason;
}

TEST(EffectSelection, DemCandidateThroughTheCallback) {
    // The measured curve has 8 % more force than the model; the fake DEM
    // refit of wall_friction returns exactly that curve: it must be named,
    // with the callback's values; without the callback it is not fitted.
    LoopTest t = make_test("load_cell_gain", {1.08}, 41);
    const DemRefit refit = [&t](const EffectDefinition& e) {
        DemRefitResult r;
        if (e.name != "wall_friction") return r;
        r.ok = true;
        r.values = {0.42};
        r.stderrs = {0.03};
        SignalCurve m = t.model;
        for (double& f : m.force_N) f *= 1.08;
        r.model = {m};
        r.runs = 12;
        return r;
    };
    const SelectionReport r = select_effect({t}, select_effects({"wall_friction"}), {}, refit);
    ASSERT_EQ(r.decision, "effect") << r.reason;
    EXPECT_EQ(*r.effect, "wall_friction");
    EXPECT_DOUBLE_EQ(find(r.effect_parameters, "wall_friction.wall_friction")->value, 0.42);
    EXPECT_EQ(r.candidates[0].dem_runs, 12u);
    const SelectionReport n = select_effect({t}, select_effects({"wall_friction"}));
    EXPECT_FALSE(n.candidates[0].fitted);
    EXPECT_NE(n.decision, "effect");
    // a refit that made no run was not attempted (its key calibrated already,
    // say): "not re-simulated", and one that ran and failed "failed"
    for (const std::size_t runs : {0u, 5u}) {
        const DemRefit broken = [runs](const EffectDefinition&) {
            DemRefitResult b;
            b.error = "the reason";
            b.runs = runs;
            return b;
        };
        const SelectionReport f = select_effect({t}, select_effects({"wall_friction"}), {}, broken);
        EXPECT_FALSE(f.candidates[0].fitted);
        EXPECT_EQ(f.candidates[0].note, runs == 0 ? "not re-simulated: the reason" : "DEM refit failed: the reason");
    }
}

TEST(EffectSelection, ReportJsonHasTheIssueKeys) {
    const SelectionReport r = select_effect({make_test("logger_lag", {0.15e-3}, 5)}, apparatus());
    const nlohmann::json j = to_json(r);
    for (const char* k : {"decision", "effect", "effect_parameters", "error_before", "error_after", "candidates",
                          "residual_structure"})
        EXPECT_TRUE(j.contains(k)) << k;
    EXPECT_EQ(j["decision"], "effect");
    EXPECT_EQ(j["effect"], "logger_lag");
    EXPECT_TRUE(j["effect_parameters"]["logger_lag.lag_length"].contains("stderr"));
    EXPECT_EQ(j["effect_parameters"]["logger_lag.lag_length"]["unit"], "m");
    for (const char* k : {"nrmse", "peak_error_rel", "tests"}) EXPECT_TRUE(j["error_after"].contains(k)) << k;
    EXPECT_TRUE(j["candidates"][0]["criterion"].contains("delta_bic"));
}

TEST(EffectSelection, AWithheldEffectIsNotNamed) {
    // withhold_effect (explain: a calibrated estimate on a bound): the
    // decision becomes unexplained, the effect is kept aside with the reason,
    // and the error and curves after are those before.
    SelectionReport r = select_effect({make_test("logger_lag", {0.15e-3}, 5)}, apparatus());
    ASSERT_EQ(r.decision, "effect");
    withhold_effect(r, "the calibration ended with friction = 0.3 on its lower bound");
    EXPECT_EQ(r.decision, "unexplained");
    EXPECT_FALSE(r.effect.has_value());
    ASSERT_TRUE(r.withheld_effect.has_value());
    EXPECT_EQ(*r.withheld_effect, "logger_lag");
    EXPECT_TRUE(r.effect_parameters.empty());
    EXPECT_EQ(r.error_after.nrmse, r.error_before.nrmse);
    for (const LoopCurves& c : r.curves) EXPECT_EQ(c.after_N, c.before_N);
    const nlohmann::json j = to_json(r);
    EXPECT_TRUE(j["effect"].is_null());
    EXPECT_EQ(j["withheld"]["effect"], "logger_lag");
    EXPECT_NE(r.reason.find("not named: logger_lag"), std::string::npos) << r.reason;
    // another decision is left as it is
    SelectionReport n = select_effect({make_test("", {}, 8)}, apparatus());
    const std::string before = n.decision;
    withhold_effect(n, "x");
    EXPECT_EQ(n.decision, before);
    EXPECT_FALSE(n.withheld_effect.has_value());
}

TEST(EffectSelection, ReportFileReadsBack) {
    // report.json as written is the JSON of the report, and says the same
    // (nulls for non-finite numbers: an unfitted dem row has no criterion).
    // Seed 8 has runs z = +3.02 (too many runs, a 0.1 % event for white
    // noise): it must still be `none`, the runs check is one-sided.
    const test::TempDir dir("effect_report");
    const SelectionReport r = select_effect({make_test("", {}, 8)}, select_effects({"load_cell_offset", "ring_gap"}));
    const std::string path = (dir / "report.json").string();
    write_selection_report(r, path);
    std::ifstream in(path);
    const nlohmann::json j = nlohmann::json::parse(in);
    EXPECT_EQ(j, to_json(r));
    EXPECT_EQ(j["decision"], "none") << r.reason << " runs z " << r.residual_before.runs_z;
    EXPECT_TRUE(j["effect"].is_null());
    EXPECT_TRUE(j["effect_parameters"].empty());
    EXPECT_FALSE(j["candidates"][1]["fitted"]);
    EXPECT_EQ(j["error_before"]["nrmse"], j["error_after"]["nrmse"]);
}

// The F quantile against closed forms and a Monte Carlo one. F(2, n2) has
// P(F > f) = (1 + 2 f / n2)^(-n2 / 2), so its upper quantile at tail p is
// (n2 / 2) (p^(-2 / n2) - 1): to 1e-9 relative, also at the few degrees of
// freedom where Paulson's normal approximation has no finite value.
// F(1, n2) = t(n2)^2, and t(1) is Cauchy: P(|t| > q) = 1 - (2/pi) atan q.
// Against 400,000 ratios of chi-squares (quantile standard error about 1 %
// at n2 >= 7.5, a few % in the heavier tail of n2 = 3): within 4 % and 10 %.
TEST(EffectSelection, FQuantileMatchesClosedFormsAndMonteCarlo) {
    const double tail = 0.5 * std::erfc(3.0 / std::sqrt(2.0));  // z = 3
    for (const double n2 : {2.0, 2.43, 5.0, 20.0}) {
        const double exact = 0.5 * n2 * (std::pow(tail, -2.0 / n2) - 1.0);
        EXPECT_NEAR(f_quantile_upper(2.0, n2, 3.0) / exact, 1.0, 1e-9) << n2;
    }
    const double cauchy = std::tan(0.5 * std::numbers::pi * (1.0 - tail));  // P(|t| > q) = tail
    EXPECT_NEAR(f_quantile_upper(1.0, 1.0, 3.0) / (cauchy * cauchy), 1.0, 1e-9);
    std::mt19937_64 g(77);
    for (const auto& [n1, n2, tol] : std::vector<std::tuple<double, double, double>>{
             {1.0, 8.0, 0.04}, {2.0, 20.0, 0.04}, {51.0, 7.5, 0.04}, {200.0, 60.0, 0.04}, {3.0, 3.0, 0.10}}) {
        std::gamma_distribution<double> a(0.5 * n1, 2.0), b(0.5 * n2, 2.0);
        std::vector<double> v(400000);
        for (double& x : v) x = (a(g) / n1) / (b(g) / n2);
        const std::size_t k = static_cast<std::size_t>(0.99865 * static_cast<double>(v.size()));
        std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(k), v.end());
        const double mc = v[k], q = f_quantile_upper(n1, n2, 3.0);
        EXPECT_NEAR(q / mc, 1.0, tol) << "F(" << n1 << ", " << n2 << "): " << q << " vs " << mc;
    }
    EXPECT_TRUE(std::isinf(f_quantile_upper(5.0, 0.0, 3.0)));
}

// Correlated seed noise, the way DEM packings scatter: each replicate (and
// the "measured" packing) is the true curve plus an AR(1) process along x
// with coefficient 0.97 per 0.02 mm step (correlation length 0.66 mm) and sd
// 12 N (4 % of the peak), plus, on the measured one only, 3 N of white
// measurement noise. The model is the mean of R = 3 replicates, the seed band
// their sample sd. Such a residual has runs and a variance ratio far from
// white noise even with no effect in it.
struct CorrelatedNoise {
    double phi = 0.97, sd_N = 12.0, white_N = 3.0;
    std::size_t replicates = 3;
};

std::vector<double> ar1(Gauss& g, std::size_t n, double phi, double sd) {
    std::vector<double> v(n);
    double e = sd * g();
    for (std::size_t i = 0; i < n; ++i) {
        if (i > 0) e = phi * e + sd * std::sqrt(1.0 - phi * phi) * g();
        v[i] = e;
    }
    return v;
}

LoopTest make_correlated_test(const std::string& effect, const std::vector<double>& params, std::uint64_t seed,
                              const CorrelatedNoise& cn = {}, bool with_replicates = true) {
    LoopTest t;
    t.name = std::string("c") + std::to_string(seed);
    const SignalCurve truth = model_curve();
    const std::size_t n = truth.x_m.size();
    t.context = {0.06, 450.0};
    Gauss g(seed);
    t.model = truth;
    std::vector<std::vector<double>> reps;
    for (std::size_t r = 0; r < cn.replicates; ++r) {
        const std::vector<double> e = ar1(g, n, cn.phi, cn.sd_N);
        std::vector<double> y(n);
        for (std::size_t i = 0; i < n; ++i) y[i] = truth.force_N[i] + e[i];
        reps.push_back(std::move(y));
    }
    const double nr = static_cast<double>(cn.replicates);
    t.model_sd_N.assign(n, 0.0);
    for (std::size_t i = 0; i < n; ++i) {
        double m = 0.0, ss = 0.0;
        for (const auto& y : reps) m += y[i] / nr;
        for (const auto& y : reps) ss += (y[i] - m) * (y[i] - m);
        t.model.force_N[i] = m;
        t.model_sd_N[i] = std::sqrt(ss / (nr - 1.0));
    }
    if (with_replicates) t.model_replicates_N = reps;
    SignalCurve packing = truth;
    const std::vector<double> e = ar1(g, n, cn.phi, cn.sd_N);
    for (std::size_t i = 0; i < n; ++i) packing.force_N[i] += e[i];
    const SignalCurve rec =
        effect.empty() ? packing : apply_effect(*select_effects({effect}).front(), packing, params, t.context);
    for (const double x : truth.x_m) {
        t.measured.x_m.push_back(x);
        t.measured.force_N.push_back(at(rec, x) + cn.white_N * g());
    }
    return t;
}

// No effect, correlated seed noise: with the replicates the check whitens the
// residual and answers `none`; read as white noise (the same seed band, no
// replicates) the same residuals look like structure. 12 seeds: `none` in
// >= 11 with the replicates (a 3-sigma check with an approximate bound: at
// most one miss), and the white reading must get fewer right, or the
// correlated check would not be needed.
TEST(EffectSelection, CorrelatedSeedNoiseIsNone) {
    std::size_t none_corr = 0, none_white = 0;
    std::string log;
    for (std::uint64_t seed = 400; seed < 412; ++seed) {
        const SelectionReport c = select_effect({make_correlated_test("", {}, seed)}, apparatus());
        const SelectionReport w = select_effect({make_correlated_test("", {}, seed, {}, false)}, apparatus());
        none_corr += c.decision == "none" ? 1 : 0;
        none_white += w.decision == "none" ? 1 : 0;
        EXPECT_EQ(c.noise_check.model, "correlated");
        EXPECT_EQ(w.noise_check.model, "white");
        log += std::to_string(seed) + ": " + c.decision + " (Q " + std::to_string(c.noise_check.q) + " <= " +
               std::to_string(c.noise_check.q_bound) + ", phi " + std::to_string(c.noise_check.phi) + "; " + c.reason +
               ") | white: " + w.decision + " " + w.effect.value_or("") + "\n";
    }
    EXPECT_GE(none_corr, 11u) << log;
    EXPECT_LT(none_white, none_corr) << log;
    std::printf("correlated noise only: none %zu/12 with replicates, %zu/12 read as white\n%s", none_corr, none_white,
                log.c_str());
}

// Effects are still named through correlated seed noise when they stand out
// of it, and no wrong one is named: each apparatus effect at 80 % of the way
// to a bound, 2 seeds each. A 24 N offset or an area correction of 0.8 (5 %
// of the force at 4 mm) is a level change within about 2 sd of one packing's
// (12 N, correlated over 0.66 mm), and `none` is the honest answer there; a
// 0.4 mm slack and a 0.24 mm displacement offset move the rising limb by
// 100-200 N and must be named every time.
// Two replicates of one test give the correlated seed band about 2.4
// degrees of freedom (phi = 0.97 over 201 points). Paulson's approximation of
// the F quantile gives 2e8 there for one parameter, which no candidate can
// pass ("< inf" in the notes). The F quantile is finite (about 300), and every
// fitted candidate's threshold and the whitened bound are finite numbers.
TEST(EffectSelection, FewReplicatesStillGiveFiniteBounds) {
    CorrelatedNoise two;
    two.replicates = 2;
    const SelectionReport r = select_effect({make_correlated_test("seating_slack", {0.4e-3}, 811, two)}, apparatus());
    EXPECT_GT(r.noise_check.band_dof, 2.0);
    EXPECT_LT(r.noise_check.band_dof, 3.0);
    EXPECT_TRUE(std::isfinite(r.noise_check.q_bound));
    EXPECT_LT(r.noise_check.q_bound, 1e3);
    std::size_t judged = 0;
    for (const CandidateResult& c : r.candidates)
        if (c.fitted && c.k > 0) {
            ++judged;
            EXPECT_TRUE(std::isfinite(c.whitened_threshold)) << c.name;
            EXPECT_LT(c.whitened_threshold, 5e3) << c.name;
            EXPECT_EQ(c.note.find("inf"), std::string::npos) << c.name << ": " << c.note;
        }
    EXPECT_GT(judged, 0u);
    EXPECT_EQ(r.reason.find("inf"), std::string::npos) << r.reason;
}

TEST(EffectSelection, NamesEffectsThroughCorrelatedSeedNoise) {
    const auto cands = apparatus();
    std::size_t right = 0, total = 0, wrong = 0, strong = 0;
    std::string log;
    for (const EffectDefinition* e : cands)
        for (std::uint64_t k = 0; k < 2; ++k) {
            std::vector<double> ps;
            for (const EffectParameter& q : e->parameters) {
                const double bound = (q.upper - q.neutral) >= (q.neutral - q.lower) ? q.upper : q.lower;
                ps.push_back(q.neutral + 0.8 * (bound - q.neutral));
            }
            const double p = ps[0];
            const SelectionReport r = select_effect({make_correlated_test(e->name, ps, 500 + total)}, cands);
            ++total;
            const bool ok = r.decision == "effect" && *r.effect == e->name;
            right += ok ? 1 : 0;
            wrong += r.decision == "effect" && !ok ? 1 : 0;
            if (ok && (e->name == "seating_slack" || e->name == "displacement_offset")) ++strong;
            log += e->name + " (" + std::to_string(p) + ") -> " + r.decision + " " + r.effect.value_or("") + ": " +
                   r.reason + "\n";
        }
    std::printf("correlated noise with an effect: %zu/%zu named, %zu wrong names\n%s", right, total, wrong, log.c_str());
    EXPECT_EQ(wrong, 0u) << log;
    EXPECT_EQ(strong, 4u) << log;
    EXPECT_GE(right, 6u) << log;
}

TEST(EffectSelection, ConfusionMatrix) {
    // 22 cases: every apparatus effect twice (16), noise only (3), a ripple
    // (2), a mid-curve step (1). Right: the hidden effect named; `none` for
    // noise only; anything but `effect` outside the catalogue. >= 90 % (20).
    const auto cands = apparatus();
    Gauss g(2024);
    std::size_t right = 0, total = 0, recovered = 0, named = 0;
    std::string log;
    for (std::size_t rep = 0; rep < 2; ++rep)
        for (const EffectDefinition* e : cands) {
            const std::vector<double> p = draw(*e, g);
            const SelectionReport r = select_effect({make_test(e->name, p, 100 + total)}, cands);
            ++total;
            const bool ok = r.decision == "effect" && *r.effect == e->name;
            right += ok ? 1 : 0;
            log += e->name;
            log += " (" + std::to_string(p[0]) + ") -> ";
            log += r.decision;
            log += ' ';
            log += ok ? r.effect.value_or("") : r.reason;
            log += '\n';
            if (ok) {
                ++named;
                const FittedParameter* f = find(r.effect_parameters, e->name + "." + e->parameters[0].name);
                if (f && std::abs(f->value - p[0]) <= 2.0 * f->stderr_value) ++recovered;
                expect_error_drop(r);
            }
        }
    for (std::uint64_t s = 0; s < 3; ++s) {
        const SelectionReport r = select_effect({make_test("", {}, 200 + s)}, cands);
        ++total;
        right += r.decision == "none" ? 1 : 0;
        log += "none -> " + r.decision + " " + r.effect.value_or("") + "\n";
    }
    for (const Extra x : {Extra::ripple, Extra::ripple, Extra::step}) {
        const SelectionReport r = select_effect({make_test("", {}, 300 + total, x)}, cands);
        ++total;
        right += r.decision != "effect" ? 1 : 0;
        log += std::string(x == Extra::ripple ? "ripple" : "step") + " -> " + r.decision + " " + r.effect.value_or("") + " " + r.reason + "\n";
    }
    EXPECT_EQ(total, 2 * cands.size() + 6);
    EXPECT_GE(static_cast<double>(right), 0.9 * static_cast<double>(total)) << log;
    // Parameter within two reported standard errors in >= 80 % of the named
    // cases (a 2-sigma interval holds the truth 95 % of the time when the
    // errors are right; 80 % allows for 14 cases and for the linearisation).
    EXPECT_GE(static_cast<double>(recovered), 0.8 * static_cast<double>(named)) << log;
    std::printf("confusion: %zu/%zu right, parameter within 2 se in %zu/%zu named\n%s", right, total, recovered, named,
                log.c_str());
}


// The sweeps' count: the hidden effect named (and its parameter within two
// reported standard errors), or another one named (printed).
struct SweepTally {
    std::size_t wrong = 0, recovered = 0, named = 0;
    bool add(const SelectionReport& r, const EffectDefinition& e, double truth) {
        if (r.decision == "effect" && *r.effect == e.name) {
            ++named;
            const FittedParameter* f = find(r.effect_parameters, e.name + "." + e.parameters[0].name);
            if (f && std::abs(f->value - truth) <= 2.0 * f->stderr_value) ++recovered;
            return true;
        }
        if (r.decision == "effect") {
            ++wrong;
            std::printf("    %s named %s\n", e.name.c_str(), r.effect->c_str());
        }
        return false;
    }
};

// A sweep for docs/loop.md, not part of the suite (run with
// --gtest_also_run_disabled_tests): three loads (300, 150, 500 N) sharing one
// hidden effect, 20 cases per kind, as the selection is, without the
// cross-validation, and without the adequacy condition (require_noise_after).
TEST(EffectSelection, DISABLED_ThreeLoadSweep) {
    const auto all = apparatus();
    const auto cands = sweep_candidates();
    std::vector<const EffectDefinition*> no_drift;
    for (const EffectDefinition* e : cands)
        if (e->name != "load_cell_drift") no_drift.push_back(e);
    SelectionOptions no_cv, no_adequacy;
    no_cv.cross_validation = false;
    no_adequacy.require_noise_after = false;
    for (const SelectionOptions& opt : {SelectionOptions{}, no_cv, no_adequacy}) {
        Gauss g(77);
        std::size_t seed = 5000;
        SweepTally tally;
        std::printf("cross-validation %s, require_noise_after %s\n", opt.cross_validation ? "on" : "off",
                    opt.require_noise_after ? "on" : "off");
        const auto three = [&](const std::string& effect, const std::vector<double>& p, Extra x,
                               const std::vector<const EffectDefinition*>& c) {
            std::vector<LoopTest> tests;
            for (const double peak : {300.0, 150.0, 500.0}) tests.push_back(make_test(effect, p, ++seed, x, peak));
            return select_effect(tests, c, opt);
        };
        for (const EffectDefinition* e : all) {
            std::size_t right = 0;
            for (int k = 0; k < 20; ++k) {
                const std::vector<double> p = draw(*e, g);
                right += tally.add(three(e->name, p, Extra::none, cands), *e, p[0]) ? 1 : 0;
            }
            std::printf("  %s: %zu/20\n", e->name.c_str(), right);
        }
        for (const auto& [label, x] : {std::pair{"none", Extra::none}, std::pair{"ripple", Extra::ripple},
                                       std::pair{"step", Extra::step}, std::pair{"stretch", Extra::stretch}}) {
            std::size_t right = 0;
            for (int k = 0; k < 20; ++k) {
                const SelectionReport r = three("", {}, x, cands);
                right += (x == Extra::none ? r.decision == "none" : r.decision != "effect") ? 1 : 0;
                if (r.decision == "effect") ++tally.wrong;
            }
            std::printf("  %s: %zu/20\n", label, right);
        }
        // a drift of the load cell against the catalogue without its row: outside it
        std::size_t outside_right = 0;
        for (int k = 0; k < 20; ++k) {
            const double rate = (k % 2 ? -1.0 : 1.0) * (2500.0 + 2500.0 * g.uniform());
            const SelectionReport r = three("load_cell_drift", {rate}, Extra::none, no_drift);
            outside_right += r.decision != "effect" ? 1 : 0;
            if (r.decision == "effect") ++tally.wrong;
        }
        std::printf("  drift_outside: %zu/20\n", outside_right);
        std::printf("  wrong names %zu; parameter within 2 se %zu/%zu\n", tally.wrong, tally.recovered, tally.named);
    }
}


// A sweep for docs/loop.md, not part of the suite: one test, 20 cases per
// kind, with and without the adequacy condition (require_noise_after); the
// kinds outside the catalogue are the ripple, the step, and a drift of the
// load cell tried against the catalogue without its row.
TEST(EffectSelection, DISABLED_OneTestSweep) {
    const auto all = apparatus();
    const auto cands = sweep_candidates();
    std::vector<const EffectDefinition*> no_drift;
    for (const EffectDefinition* e : cands)
        if (e->name != "load_cell_drift") no_drift.push_back(e);
    for (const bool adequacy : {true, false}) {
        SelectionOptions opt;
        opt.require_noise_after = adequacy;
        Gauss g(91);
        std::uint64_t seed = 9000;
        SweepTally tally;
        std::printf("require_noise_after %s\n", adequacy ? "on" : "off");
        for (const EffectDefinition* e : all) {
            std::size_t right = 0;
            for (int k = 0; k < 20; ++k) {
                const std::vector<double> p = draw(*e, g);
                right += tally.add(select_effect({make_test(e->name, p, ++seed)}, cands, opt), *e, p[0]) ? 1 : 0;
            }
            std::printf("  %s: %zu/20\n", e->name.c_str(), right);
        }
        for (const char* label : {"none", "ripple", "step", "stretch", "drift_outside"}) {
            const std::string l = label;
            std::size_t right = 0;
            for (int k = 0; k < 20; ++k) {
                SelectionReport r;
                if (l == "drift_outside") {
                    const double rate = (k % 2 ? -1.0 : 1.0) * (2500.0 + 2500.0 * g.uniform());
                    r = select_effect({make_test("load_cell_drift", {rate}, ++seed)}, no_drift, opt);
                } else {
                    const Extra x = l == "ripple"    ? Extra::ripple
                                    : l == "step"    ? Extra::step
                                    : l == "stretch" ? Extra::stretch
                                                     : Extra::none;
                    r = select_effect({make_test("", {}, ++seed, x)}, cands, opt);
                }
                right += (l == "none" ? r.decision == "none" : r.decision != "effect") ? 1 : 0;
                if (r.decision == "effect") {
                    ++tally.wrong;
                    std::printf("    %s named %s\n", label, r.effect->c_str());
                }
            }
            std::printf("  %s: %zu/20\n", label, right);
        }
        std::printf("  wrong names %zu; parameter within 2 se %zu/%zu\n", tally.wrong, tally.recovered, tally.named);
    }
}

// A sweep for docs/loop.md, not part of the suite: what the catalogue does
// not hold (see Extra), on one test and on three loads, 20 cases each. Right
// is anything but `effect`; every name is printed.
TEST(EffectSelection, DISABLED_OutsideTheCatalogueSweep) {
    const auto cands = sweep_candidates();
    const std::vector<std::pair<const char*, Extra>> kinds{
        {"red_noise", Extra::red_noise}, {"spikes", Extra::spikes}, {"saturation", Extra::saturation},
        {"quantised", Extra::quantised}, {"machine_friction", Extra::machine_friction}};
    for (const bool three : {false, true}) {
        std::uint64_t seed = three ? 21000 : 20000;
        std::printf("%s\n", three ? "three loads (300, 150, 500 N)" : "one test");
        for (const auto& [label, x] : kinds) {
            std::size_t right = 0;
            std::string names;
            for (int k = 0; k < 20; ++k) {
                std::vector<LoopTest> tests;
                if (three)
                    for (const double peak : {300.0, 150.0, 500.0}) tests.push_back(make_test("", {}, ++seed, x, peak));
                else
                    tests.push_back(make_test("", {}, ++seed, x));
                const SelectionReport r = select_effect(tests, cands);
                right += r.decision != "effect" ? 1 : 0;
                names += " " + (r.decision == "effect" ? *r.effect : r.decision);
                if (k == 0 && std::getenv("SWEEP_REASONS")) std::printf("    [%s] %s\n", label, r.reason.c_str());
            }
            std::printf("  %s: %zu/20 not named;%s\n", label, right, names.c_str());
        }
    }
}

}  // namespace
}  // namespace shearlab
