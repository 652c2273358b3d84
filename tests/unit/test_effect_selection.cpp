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

#include <cmath>
#include <cstdint>
#include <cstdio>
#include <fstream>
#include <numbers>
#include <random>
#include <string>
#include <utility>
#include <vector>

#include "study/calibration/effect_selection.hpp"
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

enum class Extra { none, ripple, step };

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
    for (const double x : t.model.x_m) {
        double f = at(truth, x) + k_noise * g();
        if (extra == Extra::ripple) f += 10.0 * std::sin(2.0 * std::numbers::pi * x / 0.5e-3);
        if (extra == Extra::step && x > 2.5e-3) f += 25.0;
        t.measured.x_m.push_back(x);
        t.measured.force_N.push_back(f);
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

std::vector<const EffectDefinition*> apparatus() {
    std::vector<const EffectDefinition*> a;
    for (const EffectDefinition& e : effect_registry())
        if (e.site == EffectSite::apparatus) a.push_back(&e);
    return a;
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
    // The dem rows were listed but not fitted (no DEM refit given).
    std::size_t unfitted = 0;
    for (const CandidateResult& c : r.candidates)
        if (c.site == "dem") {
            EXPECT_FALSE(c.fitted);
            ++unfitted;
        }
    EXPECT_EQ(unfitted, 3u);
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

TEST(EffectSelection, ConfusionMatrix) {
    // 20 cases: every apparatus effect twice (14), noise only (3), a ripple
    // (2), a mid-curve step (1). Right: the hidden effect named; `none` for
    // noise only; anything but `effect` outside the catalogue. >= 90 % (18).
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
        log += std::string(x == Extra::ripple ? "ripple" : "step") + " -> " + r.decision + " " + r.effect.value_or("") + "\n";
    }
    EXPECT_EQ(total, 20u);
    EXPECT_GE(right, 18u) << log;
    // Parameter within two reported standard errors in >= 80 % of the named
    // cases (a 2-sigma interval holds the truth 95 % of the time when the
    // errors are right; 80 % allows for 14 cases and for the linearisation).
    EXPECT_GE(static_cast<double>(recovered), 0.8 * static_cast<double>(named)) << log;
    std::printf("confusion: %zu/%zu right, parameter within 2 se in %zu/%zu named\n%s", right, total, recovered, named,
                log.c_str());
}

}  // namespace
}  // namespace shearlab
