// The divergence and nonsense checks of the step loop (core/health.hpp): a
// diverging scene is stopped with the named check, step and particle; normal
// runs are not stopped.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <string>

#include "contact/registry.hpp"
#include "core/simulation.hpp"

namespace shearlab {
namespace {

Simulation two_spheres(double gap, double speed) {
    Simulation sim;
    const int m = sim.materials.add(Material{"soil", 1.488e7, 0.25, 1800.0});
    InteractionProps pp;
    pp.restitution = 0.5;
    pp.friction = 0.5;
    sim.materials.set_interaction(m, m, pp);
    sim.set_contact_model(make_contact_model(LawSpec{}));
    const double r = 1e-3;
    sim.particles.add(1, m, r, 1800.0, Vec3(0.0, 0.0, 0.0), Vec3(speed, 0.0, 0.0));
    sim.particles.add(2, m, r, 1800.0, Vec3(2.0 * r + gap, 0.0, 0.0), Vec3(-speed, 0.0, 0.0));
    return sim;
}

// Returns the check that stopped the run ("" if none).
std::string stopped_by(Simulation& sim, std::uint64_t steps, DivergenceError* out = nullptr) {
    try {
        sim.run(steps);
    } catch (const DivergenceError& e) {
        if (out) *out = e;
        return e.check();
    }
    return "";
}

// Two spheres meeting at 1 m/s: with a step of 0.2 of the Rayleigh step they
// bounce, checked every step (the largest overlap of this impact is a few %
// of the radius, the speed stays at 1 m/s against a bound of 14 m/s, a
// tenth of the wave speed); with 40 Rayleigh steps per step the first step
// throws them apart at ~2 km/s and the speed check stops the run, naming
// the step and the particle.
TEST(Health, NormalImpactRunsAndHugeTimeStepIsStopped) {
    Simulation ok = two_spheres(1e-4, 1.0);
    ok.set_time_step_fraction(0.2);
    ok.health.every = 1;
    EXPECT_EQ(stopped_by(ok, 4000), "");
    EXPECT_GT(ok.health_report().checks, 3000u);
    EXPECT_LT(ok.health_report().largest_speed_ratio, 0.2);
    EXPECT_GT(ok.health_report().largest_overlap_ratio, 0.0);  // the contact was seen
    EXPECT_LT(ok.health_report().largest_overlap_ratio, 0.2);
    EXPECT_LT(ok.particles.v[0].x(), 0.0);  // it bounced

    Simulation bad = two_spheres(1e-4, 1.0);
    bad.set_time_step_fraction(1.0);
    bad.set_time_step(40.0 * bad.dt(), true);
    bad.health.every = 1;
    DivergenceError e("", 0, 0, "");
    EXPECT_EQ(stopped_by(bad, 200, &e), "speed");
    EXPECT_LT(e.step(), 10u);
    EXPECT_TRUE(e.particle() == 1 || e.particle() == 2);
    const std::string what = e.what();
    EXPECT_NE(what.find("step " + std::to_string(e.step())), std::string::npos) << what;
    EXPECT_NE(what.find("check 'speed'"), std::string::npos) << what;
    EXPECT_NE(what.find("particle " + std::to_string(e.particle())), std::string::npos) << what;
}

// Spheres placed overlapping by 1.2 of a radius (above the limit of 1) are
// stopped by the overlap check at the first check (here after the first
// step, before the overlap has been pushed out); 0.6 is allowed.
TEST(Health, OverlapAboveTheLimitIsStoppedAtTheFirstCheck) {
    Simulation sim = two_spheres(-1.2e-3, 0.0);
    sim.set_time_step_fraction(0.1);
    sim.health.every = 1;
    EXPECT_EQ(stopped_by(sim, 200), "overlap");
    Simulation below = two_spheres(-0.6e-3, 0.0);  // 0.6: allowed, pushed apart
    below.set_time_step_fraction(0.1);
    below.health.every = 1;
    EXPECT_EQ(stopped_by(below, 200), "");
}

// A non-finite velocity is named with the particle's id.
TEST(Health, NonFiniteStateIsNamed) {
    Simulation sim = two_spheres(1e-3, 0.1);
    sim.set_time_step_fraction(0.2);
    sim.initialize();
    sim.particles.v[1].y() = std::numeric_limits<double>::quiet_NaN();
    DivergenceError e("", 0, 0, "");
    EXPECT_EQ(stopped_by(sim, 100, &e), "finite");
    EXPECT_EQ(e.particle(), 2);
}

// With no input, kinetic energy above 10 x the initial budget is refused
// (velocities x 5: KE x 25, every speed still below the speed bound of
// 10 x the initial 2 m/s, above the floor of 0.1 x the wave speed,
// 14 m/s); x 2 (KE x 4) passes. A particle at 12 x the initial speed is
// stopped by the speed check.
TEST(Health, EnergyGrowthWithoutInputAndSpeedAboveTheBound) {
    for (const double k : {2.0, 5.0}) {
        Simulation sim = two_spheres(5e-3, 2.0);
        sim.set_time_step_fraction(0.2);
        sim.initialize();
        for (Vec3& v : sim.particles.v) v *= k;
        std::string check;
        try {
            sim.check_health();
        } catch (const DivergenceError& e) {
            check = e.check();
        }
        EXPECT_EQ(check, k > 4.0 ? "energy" : "") << k;
    }
    Simulation sim = two_spheres(5e-3, 2.0);
    sim.set_time_step_fraction(0.2);
    sim.initialize();
    sim.particles.v[1] *= 12.0;
    DivergenceError e("", 0, 0, "");
    try {
        sim.check_health();
    } catch (const DivergenceError& err) {
        e = err;
    }
    EXPECT_EQ(e.check(), "speed");
    EXPECT_EQ(e.particle(), 2);
}

}  // namespace
}  // namespace shearlab
