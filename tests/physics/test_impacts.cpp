// Chung & Ooi (2011) normal-impact benchmarks (tests 1-3, different sizes and
// materials) against Hertz theory and the input restitution; the rows and their
// tolerances are those of `shearlab verify` (study/verify/verify_impacts.cpp).
#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "study/verify/verify.hpp"
#include "verify_test_util.hpp"

namespace shearlab {
namespace {

using Impacts = testing_util::OneThread;
using testing_util::expect_rows_pass;

TEST_F(Impacts, HertzTheoryMatchesChungOoiClosedForm) {
    // t_c = 2.87 (m*^2 / (R* E*^2 v))^(1/5) (the paper's rounded constant):
    // the exact constant 2 I_c (15/16)^(2/5) is 2.8682, 0.06 % below 2.87.
    const double es = 2.5e10, rs = 0.005, ms = 0.00586, v = 20.0;
    const HertzImpact h = hertz_impact_theory(es, rs, ms, v);
    const double tc_paper = 2.87 * std::pow(ms * ms / (rs * es * es * v), 0.2);
    EXPECT_NEAR(h.contact_time / tc_paper, 1.0, 1e-3);
    EXPECT_NEAR(h.max_force, 4.0 / 3.0 * es * std::sqrt(rs) * std::pow(h.max_overlap, 1.5), 1e-9 * h.max_force);
}

TEST_F(Impacts, Test1GlassTwoSpheres) { expect_rows_pass(case_two_sphere_impact("glass")); }
TEST_F(Impacts, Test1LimestoneTwoSpheres) { expect_rows_pass(case_two_sphere_impact("limestone")); }
TEST_F(Impacts, Test2AluminiumAlloyWall) { expect_rows_pass(case_sphere_wall_impact("aluminium_alloy")); }
TEST_F(Impacts, Test2MagnesiumAlloyWall) { expect_rows_pass(case_sphere_wall_impact("magnesium_alloy")); }
TEST_F(Impacts, DifferentSizesAndMaterials) { expect_rows_pass(case_mixed_impacts()); }
TEST_F(Impacts, Test3RestitutionSphereSphere) { expect_rows_pass(case_restitution(false)); }
TEST_F(Impacts, Test3RestitutionSphereWall) { expect_rows_pass(case_restitution(true)); }
TEST_F(Impacts, RestitutionIndependentOfSpeed) { expect_rows_pass(case_restitution_speed()); }

TEST_F(Impacts, WrongTheoryWouldFail) {
    // Negative control: the same measurement against a theory with the wall
    // taken as the sphere's own material (E* halved) is far off, and an e = 0.9
    // contact is far from the elastic rebound, so these rows can fail.
    const Material al = benchmark_material("aluminium_alloy");
    ImpactSpec s;
    s.a = al;
    s.r_a = 0.1;
    s.v_a = 0.2;
    s.b = stiffer(al, 1000.0, "rigid");
    const ImpactMeasurement m = measure_normal_impact(s);
    ImpactSpec wrong = s;
    wrong.b = al;
    const VerifyRow r = make_row("control", "contact duration", m.contact_time, theory_for(wrong).contact_time, "s", 0.01);
    EXPECT_FALSE(r.pass());
    s.restitution = 0.9;
    EXPECT_FALSE(make_row("control", "rebound", measure_normal_impact(s).rebound_ratio, 1.0, "-", 1e-3).pass());
}

TEST(VerifyRows, NanOrUndefinedReferenceFails) {
    EXPECT_FALSE(make_row("c", "q", std::numeric_limits<double>::quiet_NaN(), 1.0, "-", 0.1).pass());
    EXPECT_FALSE(make_row("c", "q", 0.0, 0.0, "-", 0.1).pass());  // zero analytic without a scale
    EXPECT_TRUE(make_row("c", "q", 0.001, 0.0, "-", 0.01, 1.0).pass());
}

TEST(VerifyRows, ApproachingSpheresRequired) {
    ImpactSpec s;
    s.a = benchmark_material("glass");
    s.r_a = 0.01;
    s.v_a = -1.0;
    EXPECT_THROW((void)measure_normal_impact(s), std::invalid_argument);
    EXPECT_THROW((void)benchmark_material("unobtainium"), std::invalid_argument);
}

}  // namespace
}  // namespace shearlab
