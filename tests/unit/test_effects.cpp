// Each apparatus effect of the catalogue against numbers worked by hand, and
// the table's own rules (names unique, neutral values inside the bounds, the
// identity at the neutral values, every dem row with one case key per
// parameter).
#include <gtest/gtest.h>

#include <cmath>
#include <set>
#include <string>
#include <vector>

#include "study/calibration/effects.hpp"

namespace shearlab {
namespace {

const EffectDefinition& row(const std::string& name) { return *select_effects({name}).front(); }

// x = 0, 0.1, 0.2 mm; F = 0, 100, 200 N; v = 0, -0.01, 0.02 mm.
SignalCurve ramp() { return {{0.0, 1e-4, 2e-4}, {0.0, 100.0, 200.0}, {0.0, -1e-5, 2e-5}}; }

TEST(Effects, TableRules) {
    const auto& t = effect_registry();
    ASSERT_GE(t.size(), 6u);
    std::set<std::string> names;
    std::size_t dem = 0;
    for (const EffectDefinition& e : t) {
        EXPECT_TRUE(names.insert(e.name).second) << e.name;
        EXPECT_FALSE(e.description.empty() || e.mechanism.empty() || e.signature.empty()) << e.name;
        ASSERT_FALSE(e.parameters.empty()) << e.name;
        for (const EffectParameter& p : e.parameters) {
            EXPECT_LT(p.lower, p.upper) << e.name;
            EXPECT_GE(p.neutral, p.lower) << e.name;
            EXPECT_LE(p.neutral, p.upper) << e.name;
            EXPECT_FALSE(p.unit.empty()) << e.name;
        }
        if (e.site == EffectSite::dem) {
            ++dem;
            EXPECT_EQ(e.case_keys.size(), e.parameters.size()) << e.name;
            EXPECT_EQ(e.apply, nullptr) << e.name;
        } else {
            ASSERT_NE(e.apply, nullptr) << e.name;
            std::vector<double> neutral;
            for (const EffectParameter& p : e.parameters) neutral.push_back(p.neutral);
            const SignalCurve o = apply_effect(e, ramp(), neutral, {});
            EXPECT_EQ(o.x_m, ramp().x_m) << e.name << " is not the identity at its neutral values";
            EXPECT_EQ(o.force_N, ramp().force_N) << e.name;
            EXPECT_EQ(o.vertical_m, ramp().vertical_m) << e.name;
        }
    }
    EXPECT_GE(dem, 2u);
}

TEST(Effects, SelectAllUnknownAndTwice) {
    EXPECT_EQ(select_effects({"all"}).size(), effect_registry().size());
    EXPECT_EQ(select_effects({"logger_lag", "load_cell_offset"}).front()->name, "logger_lag");
    EXPECT_THROW((void)select_effects({"lid_magic"}), std::invalid_argument);
    EXPECT_THROW((void)select_effects({"logger_lag", "logger_lag"}), std::invalid_argument);
    EXPECT_THROW((void)select_effects({}), std::invalid_argument);
}

TEST(Effects, ComplianceAddsForceOverStiffness) {
    // C = 1e-6 m/N (k = 1 kN/mm): x' = x + C F = 0, 0.2, 0.4 mm.
    const SignalCurve o = apply_effect(row("load_train_compliance"), ramp(), {1e-6}, {});
    ASSERT_EQ(o.x_m.size(), 3u);
    EXPECT_NEAR(o.x_m[1], 2e-4, 1e-15);
    EXPECT_NEAR(o.x_m[2], 4e-4, 1e-15);
    EXPECT_EQ(o.force_N, ramp().force_N);
    // A snap-back: F = 0, 200, 50 gives x' = 0, 0.3, 0.25 mm; the third point
    // cannot be recorded (the transducer does not go back) and is dropped.
    const SignalCurve drop{{0.0, 1e-4, 2e-4}, {0.0, 200.0, 50.0}, {}};
    const SignalCurve d = apply_effect(row("load_train_compliance"), drop, {1e-6}, {});
    ASSERT_EQ(d.x_m.size(), 2u);
    EXPECT_NEAR(d.x_m[1], 3e-4, 1e-15);
}

TEST(Effects, LoadCellOffsetAndGain) {
    const SignalCurve a = apply_effect(row("load_cell_offset"), ramp(), {-1.8}, {});
    EXPECT_DOUBLE_EQ(a.force_N[0], -1.8);
    EXPECT_DOUBLE_EQ(a.force_N[2], 198.2);
    const SignalCurve g = apply_effect(row("load_cell_gain"), ramp(), {1.1}, {});
    EXPECT_DOUBLE_EQ(g.force_N[1], 110.0);
    EXPECT_EQ(g.x_m, ramp().x_m);
}

TEST(Effects, SeatingSlackHoldsTheStart) {
    // s = 0.15 mm: (0, F0) held, then the curve from x' = 0.15 mm on.
    const SignalCurve o = apply_effect(row("seating_slack"), ramp(), {1.5e-4}, {});
    ASSERT_EQ(o.x_m.size(), 4u);
    EXPECT_DOUBLE_EQ(o.x_m[0], 0.0);
    EXPECT_DOUBLE_EQ(o.x_m[1], 1.5e-4);
    EXPECT_NEAR(o.x_m[3], 3.5e-4, 1e-15);
    EXPECT_EQ(o.force_N, (std::vector<double>{0.0, 0.0, 100.0, 200.0}));
    EXPECT_EQ(o.vertical_m, (std::vector<double>{0.0, 0.0, -1e-5, 2e-5}));
}

TEST(Effects, DisplacementOffsetShiftsX) {
    const SignalCurve o = apply_effect(row("displacement_offset"), ramp(), {-5e-5}, {});
    EXPECT_NEAR(o.x_m[0], -5e-5, 1e-18);
    EXPECT_NEAR(o.x_m[2], 1.5e-4, 1e-18);
    EXPECT_EQ(o.force_N, ramp().force_N);
}

TEST(Effects, LoadCellDriftGrowsLinearlyFromTheZero) {
    // r = 2000 N/m: +0.2 N at 0.1 mm, +0.4 N at 0.2 mm, nothing at x = 0.
    const SignalCurve o = apply_effect(row("load_cell_drift"), ramp(), {2000.0}, {});
    EXPECT_EQ(o.x_m, ramp().x_m);
    EXPECT_DOUBLE_EQ(o.force_N[0], 0.0);
    EXPECT_NEAR(o.force_N[1], 100.2, 1e-12);
    EXPECT_NEAR(o.force_N[2], 200.4, 1e-12);
    EXPECT_EQ(o.vertical_m, ramp().vertical_m);
    // The same newtons at any force level: a drift is not a gain.
    const SignalCurve big{{0.0, 1e-4, 2e-4}, {0.0, 1000.0, 2000.0}, {}};
    const SignalCurve b = apply_effect(row("load_cell_drift"), big, {-2000.0}, {});
    EXPECT_NEAR(b.force_N[2] - 2000.0, o.force_N[2] - 200.0 - 0.8, 1e-9);
}

TEST(Effects, ApparatusFrictionIsMobilisedThenAFractionOfTheNormalLoad) {
    // mu = 0.05 under 400 N: 20 N once mobilised. x_m = 0.05 mm: at 0.1 mm
    // 20 (1 - 1/e^2) = 17.293294 N, at 0.2 mm 20 (1 - 1/e^4) = 19.633687 N,
    // nothing at the first point.
    const SignalCurve o = apply_effect(row("apparatus_friction"), ramp(), {0.05, 0.05e-3}, {0.06, 400.0});
    EXPECT_EQ(o.x_m, ramp().x_m);
    EXPECT_DOUBLE_EQ(o.force_N[0], 0.0);
    EXPECT_NEAR(o.force_N[1], 117.293294, 1e-6);
    EXPECT_NEAR(o.force_N[2], 219.633687, 1e-6);
    EXPECT_EQ(o.vertical_m, ramp().vertical_m);
    // x_m = 0: the whole 20 N from the second point on; under 800 N twice it.
    const SignalCurve a = apply_effect(row("apparatus_friction"), ramp(), {0.05, 0.0}, {0.06, 800.0});
    EXPECT_DOUBLE_EQ(a.force_N[0], 0.0);
    EXPECT_DOUBLE_EQ(a.force_N[1], 140.0);
    EXPECT_DOUBLE_EQ(a.force_N[2], 240.0);
}

TEST(Effects, AreaCorrectionOfASquareBox) {
    // W = 60 mm, lambda = 1, x = 3 mm, F = 100 N: 100 * 60 / 57 = 105.2631579 N.
    const SignalCurve c{{0.0, 3e-3}, {50.0, 100.0}, {}};
    const SignalCurve o = apply_effect(row("area_correction"), c, {1.0}, {0.06, 450.0});
    EXPECT_DOUBLE_EQ(o.force_N[0], 50.0);
    EXPECT_NEAR(o.force_N[1], 100.0 * 60.0 / 57.0, 1e-12);
    // lambda = -1: 100 * 60 / 63.
    EXPECT_NEAR(apply_effect(row("area_correction"), c, {-1.0}, {0.06, 450.0}).force_N[1], 100.0 * 60.0 / 63.0,
                1e-12);
}

TEST(Effects, LoggerLagIsAFirstOrderFilter) {
    // A step to 100 N at the second point, l = one step (0.1 mm): the output
    // follows 100 (1 - exp(-j)) j steps after the step.
    const SignalCurve c{{0.0, 1e-4, 2e-4, 3e-4}, {0.0, 100.0, 100.0, 100.0}, {}};
    const SignalCurve o = apply_effect(row("logger_lag"), c, {1e-4}, {});
    EXPECT_DOUBLE_EQ(o.force_N[0], 0.0);
    EXPECT_NEAR(o.force_N[1], 100.0 * (1.0 - std::exp(-1.0)), 1e-12);
    EXPECT_NEAR(o.force_N[2], 100.0 * (1.0 - std::exp(-2.0)), 1e-12);
    EXPECT_NEAR(o.force_N[3], 100.0 * (1.0 - std::exp(-3.0)), 1e-12);
}

TEST(Effects, RefusesBadUse) {
    EXPECT_THROW((void)apply_effect(row("logger_lag"), ramp(), {1.0}, {}), std::invalid_argument);  // out of bounds
    EXPECT_THROW((void)apply_effect(row("logger_lag"), ramp(), {}, {}), std::invalid_argument);
    EXPECT_THROW((void)apply_effect(row("wall_friction"), ramp(), {0.3}, {}), std::invalid_argument);  // dem
    SignalCurve bad = ramp();
    bad.x_m[2] = bad.x_m[1];
    EXPECT_THROW((void)apply_effect(row("load_cell_offset"), bad, {1.0}, {}), std::invalid_argument);
}

}  // namespace
}  // namespace shearlab
