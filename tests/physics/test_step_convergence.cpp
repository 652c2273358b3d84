// The error of the Hertz quantities shrinks as the step shrinks, at the
// second order of velocity Verlet (study/verify/verify_impacts.cpp).
#include <gtest/gtest.h>

#include "study/verify/verify.hpp"
#include "verify_test_util.hpp"

namespace shearlab {
namespace {

using StepConvergence = testing_util::OneThread;

TEST_F(StepConvergence, HertzErrorsShrinkWithTheStep) {
    const Material g = benchmark_material("glass");
    ImpactSpec s;
    s.a = g;
    s.r_a = 0.01;
    s.v_a = 10.0;
    s.b = g;
    s.r_b = 0.01;
    s.v_b = -10.0;
    const std::vector<ConvergencePoint> c = hertz_convergence(s, {20.0, 40.0, 80.0});
    ASSERT_EQ(c.size(), 3u);
    for (std::size_t k = 0; k + 1 < c.size(); ++k) {
        EXPECT_NEAR(c[k + 1].dt, 0.5 * c[k].dt, 1e-12 * c[k].dt);
        // Second order: halving dt divides the error by ~4; > 3 rules out
        // first order (2) with margin.
        EXPECT_GT(c[k].err_contact_time, 3.0 * c[k + 1].err_contact_time) << "at " << c[k].steps_per_contact;
        EXPECT_GT(c[k].err_max_overlap, 3.0 * c[k + 1].err_max_overlap) << "at " << c[k].steps_per_contact;
        EXPECT_GT(c[k].err_max_force, 3.0 * c[k + 1].err_max_force) << "at " << c[k].steps_per_contact;
    }
    // The bound: <= 1 % at a small enough step (here already at 20).
    EXPECT_LT(c.back().err_contact_time, 0.01);
    EXPECT_LT(c.back().err_max_overlap, 0.01);
    EXPECT_LT(c.back().err_max_force, 0.01);
}

// The rows of `shearlab verify`'s step convergence case, against this test's
// own bounds: every Hertz error <= 1 % at 12.5-100 steps per contact (the
// issue's bound: the O(dt^2) error is 0.5 % at 12.5 steps), and the observed
// order p = log2(err(dt)/err(dt/2)) of the elastic impact within 0.5 of 2
// (velocity Verlet; a force lagging one step gives p ~ 1 and fails), of the
// damped rebound (e = 0.1) within 0.25 of 1 (the damping's first-order
// error, which vanishes with the step as the restitution bounds assume).
TEST_F(StepConvergence, VerifyRows) {
    testing_util::expect_rows_within(case_step_convergence(),
                                     {{"contact duration, ", 1e-2},
                                      {"maximum overlap, ", 1e-2},
                                      {"maximum force, ", 1e-2},
                                      {"observed order, rebound ratio e=0.1", 0.25, 1.0},
                                      {"observed order, ", 0.5, 1.0}},
                                     12 + 6 + 2);
}

}  // namespace
}  // namespace shearlab
