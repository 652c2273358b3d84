// Chung & Ooi (2011) test 4: oblique impact on a plane over 0-85 degrees,
// sliding regime against the Coulomb-impulse closed form, sticking regime
// against the reduced-coordinate RK4 reference (study/verify/verify_oblique.cpp).
#include <gtest/gtest.h>

#include <cmath>

#include "core/vec.hpp"
#include "study/verify/verify.hpp"
#include "verify_test_util.hpp"

namespace shearlab {
namespace {

using Oblique = testing_util::OneThread;

TEST_F(Oblique, Test4Alumina) { testing_util::expect_rows_pass(case_oblique_impact("alumina")); }
TEST_F(Oblique, Test4AluminiumAlloy) { testing_util::expect_rows_pass(case_oblique_impact("aluminium_alloy")); }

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

}  // namespace
}  // namespace shearlab
