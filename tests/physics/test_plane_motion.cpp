// Spheres on a plane (static Hertz overlap, spinning sphere reaching rolling,
// rolling resistance) and energy conservation, at the study's step
// (study/verify/verify_plane.cpp). The bounds are this test's own
// (testing_util::RowBound), each with its reason. A soil sphere of R = 2 mm on
// steel, dt = 5e-6 s; its static overlap is delta/R ~ 2e-4.
#include <gtest/gtest.h>

#include "study/verify/verify.hpp"
#include "verify_test_util.hpp"

namespace shearlab {
namespace {

using PlaneMotion = testing_util::OneThread;
using testing_util::expect_rows_within;

TEST_F(PlaneMotion, StaticHertzOverlap) {
    // Settled for 40 ms with e = 0.3: the oscillation decays by e every half
    // period (~0.5 ms), to 0.3^80 of its start, so the state is velocity
    // Verlet's fixed point, the exact equilibrium F(delta) = m g, to round-off.
    // Overlap: 1e-6 (round-off of delta from F^(2/3) is ~1e-15; a wrong E*
    // mixing or exponent is off by far more); force on the plane: the weight,
    // 1e-9.
    expect_rows_within(case_static_overlap(),
                       {{"Hertz static overlap", 1e-6}, {"normal force on the plane (weight m g)", 1e-9}}, 2);
}

TEST_F(PlaneMotion, SpinningSphereReachesRolling) {
    // While sliding the friction is the Coulomb cap mu Fn with Fn = m g, so
    // v(t) is exactly linear and its fitted slope is mu g to round-off: 1e-6.
    // The final velocity follows from the angular momentum about the contact
    // point, whatever the friction law: 2/7 w0 R up to the lever R - delta
    // (2e-4) and the ringing of the tangential spring after the stick: 1e-3
    // for the velocity and for R w. The time to rolling is the crossing of the
    // slip velocity, late by up to ~1 % because the tangential damping
    // exceeds mu Fn while sliding (the truncated spring then leaves the cap
    // while the contact still slips at ~1 % of the initial slip): 1e-2.
    expect_rows_within(case_spinning_sphere(),
                       {{"acceleration while sliding (mu g)", 1e-6},
                        {"time to rolling", 1e-2},
                        {"rolling velocity 2/7 w0 R", 1e-3},
                        {"rolling spin (v = R w)", 1e-3}},
                       4);
}

TEST_F(PlaneMotion, EnergyConservedElasticFrictionless) {
    // e = 1, mu = 0: velocity Verlet is symplectic, its energy error
    // oscillates during contacts, O((dt/t_c)^2) = 6e-4 of the energy in a
    // contact (t_c ~ 40 steps here), and does not drift. Bounds: 5e-3 of the
    // total at any instant, 1e-3 at the end (a leak of 3e-5 per impact, over the
    // ~50 wall and pair impacts of the run, exceeds it). Both kinds of contact
    // must have occurred (exact rows).
    expect_rows_within(case_energy_conservation(),
                       {{"total energy, worst instant", 5e-3},
                        {"total energy at the end", 1e-3},
                        {"sphere-sphere contacts occurred", 0.0},
                        {"sphere-wall contacts occurred", 0.0}},
                       4);
}

TEST_F(PlaneMotion, RollingResistanceConstantTorque) {
    // mu_r = 0.1, v0 = 0.05 m/s: the rolling torque mu_r Fn R is constant
    // (Fn = m g, settled), so dv/dt = -5/7 mu_r g exactly, up to the lever
    // R - delta (2e-4) and the ringing of the tangential spring at the start:
    // 1e-3. Stopping time and distance are resolved to one step (5e-6 s of
    // 7e-2 s, 7e-5) on top of that: 1e-3.
    expect_rows_within(case_rolling_constant_torque(),
                       {{"deceleration 5/7 mu_r g", 1e-3},
                        {"stopping time", 1e-3},
                        {"stopping distance", 1e-3}},
                       3);
}

TEST_F(PlaneMotion, RollingResistanceEpsd) {
    // The EPSD spring saturates within a few steps, so the deceleration is the
    // constant torque's (1e-3, as above); the distance adds the elastic
    // wind-up M_max/k_r ~ 6e-4 rad, 1e-6 m of the 1.8 mm, 5.6e-4: 2e-3. The cap
    // is an exact rescaling, so the largest |M_r| is mu_r R* Fn to round-off:
    // 1e-6 (the subtraction of the friction torque).
    expect_rows_within(case_rolling_epsd(),
                       {{"deceleration 5/7 mu_r g", 1e-3},
                        {"stopping distance", 2e-3},
                        {"max |M_r| / (mu_r R* Fn)", 1e-6}},
                       3);
}

}  // namespace
}  // namespace shearlab
