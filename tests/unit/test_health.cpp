// The divergence and nonsense checks of the step loop (core/health.hpp): a
// diverging scene is stopped with the named check, step and particle; normal
// runs are not stopped.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <memory>
#include <string>

#include "contact/registry.hpp"
#include "core/contact_model.hpp"
#include "core/simulation.hpp"

namespace shearlab {
namespace {

// An empty simulation with the soil material (its index in `m`) and the
// default contact law.
Simulation soil_simulation(int& m) {
    Simulation sim;
    m = sim.materials.add(Material{"soil", 1.488e7, 0.25, 1800.0});
    InteractionProps pp;
    pp.restitution = 0.5;
    pp.friction = 0.5;
    sim.materials.set_interaction(m, m, pp);
    sim.set_contact_model(make_contact_model(LawSpec{}));
    return sim;
}

Simulation two_spheres(double gap, double speed) {
    int m = 0;
    Simulation sim = soil_simulation(m);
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

// With no input, energy above 2 x the initial budget is refused (velocities
// x 2: KE x 4, every speed still below the speed bound of 10 x the initial
// 2 m/s); x 1.2 (KE x 1.44) passes. A particle at 12 x the initial speed is
// stopped by the speed check.
TEST(Health, EnergyGrowthWithoutInputAndSpeedAboveTheBound) {
    for (const double k : {1.2, 2.0}) {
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
        EXPECT_EQ(check, k > 1.5 ? "energy" : "") << k;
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

// A plane wall moving at 1 m/s hits a sphere at rest (no gravity): the
// sphere leaves at (1 + e) 1 m/s with e = 0.5, kinetic energy 2.25 x m/2 out
// of nothing the budget had; the wall's work, (1 + e) m x 1 m/s = 3 x m/2,
// counted every step, keeps it within the bound (energy / bound = 2.25 /
// (2 x 3) = 0.375 at the end).
TEST(Health, TheWorkOfAMovingWallIsCounted) {
    int m = 0;
    Simulation sim = soil_simulation(m);
    const double r = 1e-3;
    sim.particles.add(1, m, r, 1800.0, Vec3(0.0, 0.0, 0.0), Vec3::Zero());
    Wall w;
    w.name = "piston";
    w.material = m;
    w.origin = Vec3(-1.2 * r, 0.0, 0.0);
    w.normal = Vec3::UnitX();
    w.velocity = Vec3(1.0, 0.0, 0.0);
    sim.walls.push_back(w);
    sim.set_time_step_fraction(0.2);
    sim.health.every = 1;
    EXPECT_EQ(stopped_by(sim, 3000), "");
    EXPECT_NEAR(sim.particles.v[0].x(), 1.5, 0.15);  // it was hit and left
    const HealthReport& h = sim.health_report();
    EXPECT_NEAR(h.input_work, 1.5 * sim.particles.mass[0], 0.15 * sim.particles.mass[0]);
    EXPECT_GT(h.largest_energy_ratio, 0.3);
    EXPECT_LT(h.largest_energy_ratio, 0.45);
}

// A force source that pumps energy into the free particles (F = 50/s x m v,
// the kinetic energy growing as exp(100 t)) while it says it is passive is
// stopped by the energy check when the energy has doubled, long before the
// speed check would (the floor of 14 m/s); undeclared (not passive) the
// energy check is off and 8,000 steps (0.06 s, the speed x 20) run; without
// the pump they run too.
class Pump final : public ForceSource {
public:
    explicit Pump(bool passive) : passive_(passive) {}
    void add_forces(Particles& p, const Domain&, double) override {
        for (std::size_t i = 0; i < p.size(); ++i) p.f[i] += 50.0 * p.mass[i] * p.v[i];
    }
    [[nodiscard]] bool passive() const override { return passive_; }

private:
    bool passive_;
};

TEST(Health, AnEnergyPumpIsCaught) {
    for (const int pump : {0, 1, 2}) {  // none, undeclared, declared passive
        Simulation sim = two_spheres(5e-3, -0.1);  // moving apart: they never touch
        if (pump > 0) sim.add_force_source(std::make_shared<Pump>(pump == 2));
        sim.set_time_step_fraction(0.2);
        DivergenceError e("", 0, 0, "");
        EXPECT_EQ(stopped_by(sim, 8000, &e), pump == 2 ? "energy" : "") << pump;
        if (pump == 2) {
            const double t = static_cast<double>(e.step()) * sim.dt();
            EXPECT_GT(t, 0.005);  // energy x 2 at ln 2 / 100 s = 6.9 ms, checked every 64 steps
            EXPECT_LT(t, 0.009);
            EXPECT_NE(std::string(e.what()).find("check 'energy'"), std::string::npos) << e.what();
        }
    }
}

}  // namespace
}  // namespace shearlab
