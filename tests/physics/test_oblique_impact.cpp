// Chung & Ooi (2011) test 4: oblique impact on a plane over 0-85 degrees,
// sliding regime against the Coulomb-impulse closed form, sticking regime
// against the reduced-coordinate RK4 reference (study/verify/verify_oblique.cpp).
// The bounds are this test's own (testing_util::RowBound).
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <utility>

#include "core/vec.hpp"
#include "study/verify/verify.hpp"
#include "verify_test_util.hpp"

namespace shearlab {
namespace {

using Oblique = testing_util::OneThread;
using testing_util::format_g;
using testing_util::RowBound;

// Test 4: R = 2.5 mm, V = 3.9 m/s, mu = 0.092, e = 1, angles 0-85 degrees.
// Rigid-body gross sliding needs tan(theta) >= 7/2 mu (1 + e) = 0.644; the
// closed form is used from 1.25 times that (theta >= 38.8 deg: 40-85 here),
// the RK4 reference below it (0-30).
//   sliding, v_t': the tangential impulse is mu times the normal impulse for
//     the whole contact, and the normal rebound is exact to ~1e-5 (e = 1), so
//     v_t' = v_t - 2 mu v_n holds to that; bound 1e-4 (a friction coefficient
//     off by 0.1 % moves v_t' at 40 deg by 2.8e-4).
//   sliding, omega': the engine's lever is R - delta/2 (mid-lens) where the
//     closed form takes R: delta_max/R <= 0.7 %, so omega' is up to 0.35 % low,
//     plus the O(dt^2) error (< 1e-4 at 100 steps per contact); bound 5e-3.
//   sticking, relative to the incident v_t (v_t/R for the spin), since v_t'
//     passes through zero: the stick-slip switches are resolved to one step
//     (1 % of t_c) by the engine and to 0.005 % by the reference; bound 2e-2.
//     A Mindlin stiffness wrong by 20 % moves v_t' by 1.3-3.8 % of v_t and
//     omega' by 3-9 % of v_t/R (5-20 deg), beyond it.
std::vector<RowBound> oblique_bounds() {
    const double V = 3.9, R = 0.0025;
    std::vector<RowBound> b;
    for (double a : {0.0, 2.0, 5.0, 10.0, 20.0, 30.0}) {
        const double vt = a > 0.0 ? V * std::sin(a * k_pi / 180.0) : V;
        b.push_back({"v_t' at " + format_g("%g", a) + " deg, stick", 2e-2, vt});
        b.push_back({"omega' at " + format_g("%g", a) + " deg, stick", 2e-2, vt / R});
    }
    for (double a : {40.0, 50.0, 60.0, 70.0, 80.0, 85.0}) {
        b.push_back({"v_t' at " + format_g("%g", a) + " deg, sliding", 1e-4});
        b.push_back({"omega' at " + format_g("%g", a) + " deg, sliding", 5e-3});
    }
    return b;
}

TEST_F(Oblique, Test4Alumina) { testing_util::expect_rows_within(case_oblique_impact("alumina"), oblique_bounds(), 24); }
TEST_F(Oblique, Test4AluminiumAlloy) {
    testing_util::expect_rows_within(case_oblique_impact("aluminium_alloy"), oblique_bounds(), 24);
}

TEST_F(Oblique, ReferenceAgreesWithClosedFormWhenSliding) {
    // The reference itself must reproduce the rigid-body sliding result
    // (e = 1): v_t' = v_t - 2 mu v_n, omega' = 5 mu v_n / R, up to the lever
    // R - delta (delta/R ~ 3e-3) in the spin; and conserve the normal energy.
    const Material a = benchmark_material("alumina");
    const Material w = stiffer(a, 1000.0, "rigid_alumina");
    const double mu = 0.092, V = 3.9, R = 0.0025;
    for (double deg : {45.0, 60.0, 80.0}) {
        const double th = deg * k_pi / 180.0;
        const ObliqueRebound r = oblique_reference(a, w, R, V, deg, mu);
        EXPECT_NEAR(r.v_t, V * std::sin(th) - 2.0 * mu * V * std::cos(th), 1e-4 * V) << deg;
        EXPECT_NEAR(r.omega, 5.0 * mu * V * std::cos(th) / R, 5e-3 * 5.0 * mu * V / R) << deg;
        EXPECT_NEAR(r.v_n, V * std::cos(th), 1e-5 * V) << deg;
    }
}

TEST_F(Oblique, ReferenceShowsTangentialComplianceWhenSticking) {
    // At small angles the contact sticks and the Mindlin spring makes the
    // rebound depart from the rigid no-slip result v_t' = 5/7 v_t (Maw et al.
    // 1976): the reference must not collapse to either rigid-body limit.
    const Material a = benchmark_material("alumina");
    const Material w = stiffer(a, 1000.0, "rigid_alumina");
    const double vt = 3.9 * std::sin(5.0 * k_pi / 180.0);
    const ObliqueRebound r = oblique_reference(a, w, 0.0025, 3.9, 5.0, 0.092);
    EXPECT_GT(std::abs(r.v_t - 5.0 / 7.0 * vt), 0.05 * vt);
    EXPECT_GT(std::abs(r.v_t - (vt - 2.0 * 0.092 * 3.9 * std::cos(5.0 * k_pi / 180.0))), 0.05 * vt);
}

// With damping (e < 1) the sliding rebound departs from the textbook impulse
// v_t' = v_t - mu (1 + e) v_n: near separation the dashpot pulls (fn < 0),
// and that tensile end is cut from the Coulomb limit, mu max(fn, 0), while
// the normal impulse keeps it. The friction impulse is then mu times the
// compressive part of the normal impulse, larger than mu (1 + e) m v_n by mu
// times the tensile part. Measured (alumina, 40-80 deg, the same at every
// angle in the sliding regime): +3.374 % at e = 0.5, +0.119 % at e = 0.9,
// 1.5e-7 at e = 1 (no dashpot, nothing to cut). Bounds: within 10 % of the
// measured size at e < 1 (the tensile end is resolved to one step of the
// 100 per contact), below 1e-5 at e = 1.
TEST_F(Oblique, DampedSlidingImpulseExceedsTheTextbookByTheCutTensileEnd) {
    const double V = 3.9, mu = 0.092;
    for (double a : {40.0, 60.0, 80.0}) {
        const double th = a * k_pi / 180.0, vn = V * std::cos(th), vt = V * std::sin(th);
        for (const auto& [e, measured] : {std::pair{0.5, 0.03374}, std::pair{0.9, 0.001191}, std::pair{1.0, 0.0}}) {
            const ObliqueRebound r = oblique_engine_rebound("alumina", a, e);
            const double jt = vt - r.v_t;  // per unit mass
            const double dev = jt / (mu * (1.0 + e) * vn) - 1.0;
            std::printf("angle %g deg e %g: v_n'/v_n %.5f, friction impulse / (mu (1+e) m v_n) - 1 = %.4g\n", a, e,
                        r.v_n / vn, dev);
            if (e < 1.0) {
                EXPECT_NEAR(dev, measured, 0.1 * measured) << a << " " << e;
            } else {
                EXPECT_LT(std::abs(dev), 1e-5) << a;
            }
        }
    }
}

}  // namespace
}  // namespace shearlab
