// Chung & Ooi (2011) normal-impact benchmarks (tests 1-3, different sizes and
// materials) against Hertz theory and the input restitution. The cases are
// those of `shearlab verify` (study/verify/verify_impacts.cpp); the bounds are
// this test's own (testing_util::RowBound), each with its reason.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "study/verify/verify.hpp"
#include "verify_test_util.hpp"

namespace shearlab {
namespace {

using Impacts = testing_util::OneThread;
using testing_util::expect_rows_within;
using testing_util::RowBound;

// The elastic Hertz impact at 100 steps per contact (the cases' step). The
// Hertz impact ODE is scale free: at a fixed number of steps per contact its
// relative discretisation error is the same for every material, size and
// speed, and velocity Verlet makes it second order. The step convergence case
// measures it: 3.5e-3 (contact time) and 5.3e-3 (force) at 12.5 steps, so
// ~(12.5/100)^2 of that, <= 1e-4, at 100 steps. 1e-3 leaves a factor 10 and
// still catches an E* wrong by 0.5 % (t_c ~ E*^-2/5 and F_max ~ E*^2/5 move by 0.2 %).
// The rebound of an e = 1 contact: the free flight after the contact is exact,
// so the energy error is what the last, partly overlapping step leaves,
// O((dt/t_c)^(5/2)) = 1e-5 at 100 steps per contact; 1e-4 fails a damping
// leak as small as e = 0.9998.
std::vector<RowBound> hertz_bounds() {
    return {{"contact duration", 1e-3},
            {"maximum overlap", 1e-3},
            {"maximum normal force", 1e-3},
            {"rebound velocity ratio (e = 1)", 1e-4}};
}

TEST_F(Impacts, HertzTheoryMatchesChungOoiClosedForm) {
    // t_c = 2.87 (m*^2 / (R* E*^2 v))^(1/5) (the paper's rounded constant):
    // the exact constant 2 I_c (15/16)^(2/5) is 2.8682, 0.06 % below 2.87.
    const double es = 2.5e10, rs = 0.005, ms = 0.00586, v = 20.0;
    const HertzImpact h = hertz_impact_theory(es, rs, ms, v);
    const double tc_paper = 2.87 * std::pow(ms * ms / (rs * es * es * v), 0.2);
    EXPECT_NEAR(h.contact_time / tc_paper, 1.0, 1e-3);
    EXPECT_NEAR(h.max_force, 4.0 / 3.0 * es * std::sqrt(rs) * std::pow(h.max_overlap, 1.5), 1e-9 * h.max_force);
}

TEST_F(Impacts, Test1GlassTwoSpheres) { expect_rows_within(case_two_sphere_impact("glass"), hertz_bounds(), 4); }
TEST_F(Impacts, Test1LimestoneTwoSpheres) {
    expect_rows_within(case_two_sphere_impact("limestone"), hertz_bounds(), 4);
}
TEST_F(Impacts, Test2AluminiumAlloyWall) {
    expect_rows_within(case_sphere_wall_impact("aluminium_alloy"), hertz_bounds(), 4);
}
TEST_F(Impacts, Test2MagnesiumAlloyWall) {
    expect_rows_within(case_sphere_wall_impact("magnesium_alloy"), hertz_bounds(), 4);
}

TEST_F(Impacts, DifferentSizesAndMaterials) {
    // Hertz rows as above (R*, m* and E* mixed from both spheres). Sphere a's
    // rebound velocity against the elastic two-body result, relative to the
    // impact speed of each pair (va' may be near zero): exact up to the same
    // O((dt/t_c)^(5/2)) ~ 1e-5 as the rebound ratio, bound 1e-4.
    std::vector<RowBound> b = {{"contact duration", 1e-3}, {"maximum overlap", 1e-3}, {"maximum normal force", 1e-3}};
    b.push_back({"rebound velocity of a", 1e-4, 10.0, "glass R=10mm"});
    b.push_back({"rebound velocity of a", 1e-4, 0.2, "aluminium_alloy R=100mm"});
    b.push_back({"rebound velocity of a", 1e-4, 3.9, "alumina R=2.5mm"});
    expect_rows_within(case_mixed_impacts(), b, 12);
}

// The damped rebound converges at first order in the step (the damping acts
// on the half-step velocity and the contact ends inside a step while pulling;
// StepConvergence measures the order, 0.97-1.0), so its error is c(e) dt/t_c.
// At 100 steps per contact c(e)/100 is largest for strong damping: 1.7e-2 at
// e = 0.1, below 1e-3 for e >= 0.3. Bounds: 2.5e-2 for e = 0.1, 2e-3 above; a
// damping coefficient off by 1 % moves e = 0.5 by about 0.7 % and fails.
std::vector<RowBound> restitution_bounds() {
    return {{"rebound velocity ratio, e = 0.10", 2.5e-2}, {"rebound velocity ratio, e = 0.30", 2e-3},
            {"rebound velocity ratio, e = 0.50", 2e-3},  {"rebound velocity ratio, e = 0.70", 2e-3},
            {"rebound velocity ratio, e = 0.90", 2e-3},  {"rebound velocity ratio, e = 0.99", 2e-3}};
}
TEST_F(Impacts, Test3RestitutionSphereSphere) { expect_rows_within(case_restitution(false), restitution_bounds(), 6); }
TEST_F(Impacts, Test3RestitutionSphereWall) { expect_rows_within(case_restitution(true), restitution_bounds(), 6); }

TEST_F(Impacts, RestitutionIndependentOfSpeed) {
    // e = 0.5 at three speeds over two decades: each as the restitution rows
    // (2e-3). The damping grows as delta^(1/4) like sqrt(Sn), so the contact
    // ODE is scale free and e cannot depend on the speed: the spread max - min
    // of the three ratios, relative to e, must stay below 1e-3 (a dashpot
    // without the delta^(1/4), a speed-dependent e, spreads it by > 10 %).
    expect_rows_within(case_restitution_speed(),
                       {{"rebound velocity ratio at", 2e-3}, {"spread max-min of the ratio", 1e-3, 0.5}}, 4);
}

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
