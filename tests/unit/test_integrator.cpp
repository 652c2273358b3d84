// The particle loops of Simulation (kick, drift, orientation): the vectorised
// chunk loops (no local damping, every particle active and free) against the
// particle-by-particle loops (taken as soon as one particle is fixed) and
// against free flight in closed form.
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "contact/registry.hpp"
#include "core/simulation.hpp"

namespace shearlab {
namespace {

// 37 spheres (two chunks of 16 and a partial one of 5) far apart, each with
// its own velocity and spin, under gravity; `fixed_extra` adds a fixed sphere
// 3 cm beyond them, which sends the whole system down the particle-by-particle
// path.
Simulation free_flight(bool fixed_extra) {
    Simulation sim;
    const int m = sim.materials.add(Material{"soil", 1.488e7, 0.25, 1800.0});
    InteractionProps pp;
    pp.restitution = 0.5;
    pp.friction = 0.5;
    sim.materials.set_interaction(m, m, pp);
    sim.set_contact_model(make_contact_model(LawSpec{}));
    sim.gravity = Vec3(0.0, 0.0, -9.81);
    std::mt19937_64 rng(7);
    std::uniform_real_distribution<double> u(-1.0, 1.0);
    for (int k = 0; k < 37; ++k) {
        const Vec3 x(0.02 * (k % 6), 0.02 * ((k / 6) % 6), 0.02 * (k / 36));
        sim.particles.add(k, m, 1e-3 * (1.0 + 0.2 * u(rng)), 1800.0, x, Vec3(u(rng), u(rng), u(rng)),
                          300.0 * Vec3(u(rng), u(rng), u(rng)));
    }
    if (fixed_extra) {
        sim.particles.add(99, m, 1e-3, 1800.0, Vec3(0.13, 0.13, 0.06));
        sim.particles.fixed.back() = 1;
    }
    sim.set_time_step(5e-6);
    return sim;
}

double rel(double a, double b) { return std::abs(a - b) / std::max(1.0, std::max(std::abs(a), std::abs(b))); }

// The two paths are the same statements; only FMA contraction may differ
// (one rounding per operation, 200 steps): 1e-12 of the value (or absolute
// below 1). With GCC 12 they agree to the bit (checked once with ==), but
// another compiler may contract the scalar and the vector code differently.
// A mixed-up component or a lost padded particle is off by O(1).
TEST(Integrator, ChunkLoopsMatchTheParticleLoops) {
    Simulation a = free_flight(false), b = free_flight(true);
    a.run(200);
    b.run(200);
    for (std::size_t i = 0; i < 37; ++i) {
        const Particles &pa = a.particles, &pb = b.particles;
        for (int c = 0; c < 3; ++c) {
            EXPECT_LT(rel(pa.x[i][c], pb.x[i][c]), 1e-12) << "x of " << i;
            EXPECT_LT(rel(pa.v[i][c], pb.v[i][c]), 1e-12) << "v of " << i;
            EXPECT_LT(rel(pa.omega[i][c], pb.omega[i][c]), 1e-12) << "w of " << i;
        }
        EXPECT_LT(rel(pa.qw[i], pb.qw[i]) + rel(pa.qx[i], pb.qx[i]) + rel(pa.qy[i], pb.qy[i]) + rel(pa.qz[i], pb.qz[i]),
                  1e-12)
            << "orientation of " << i;
    }
    // the fixed sphere stayed where it was
    EXPECT_EQ(b.particles.x.back(), Vec3(0.13, 0.13, 0.06));
    EXPECT_EQ(b.particles.v.back(), Vec3::Zero());
}

// Free flight: velocity Verlet is exact for a constant force (x = x0 + v0 t +
// g t^2 / 2 to rounding: 1e-12 m over 1 ms); the spin stays as it is, and
// the orientation turns about w. The update q <- (q + (dt/2) (0, w) q) / |.|
// turns by exactly 2 atan(|w| dt / 2) a step (|w| dt less (|w| dt)^3 / 12:
// 1.5e-9 rad with |w| dt <= 2.6e-3 here, 3e-7 rad over the 200 steps, the
// integrator's truncation error); against that angle the result must agree
// to rounding (1e-12 rad), and with |w| t to the truncation bound.
TEST(Integrator, FreeFlightInClosedForm) {
    Simulation sim = free_flight(false);
    std::vector<Vec3> x0 = sim.particles.x, v0 = sim.particles.v, w0 = sim.particles.omega;
    const int steps = 200;
    sim.run(steps);
    const double t = steps * 5e-6;
    const Particles& p = sim.particles;
    for (std::size_t i = 0; i < p.size(); ++i) {
        const Vec3 x = x0[i] + v0[i] * t + 0.5 * sim.gravity * t * t;
        EXPECT_LT((p.x[i] - x).norm(), 1e-12) << i;
        EXPECT_LT((p.v[i] - (v0[i] + sim.gravity * t)).norm(), 1e-12) << i;
        EXPECT_EQ(p.omega[i], w0[i]) << i;
        const double wdt = w0[i].norm() * 5e-6;
        const Quat scheme(Eigen::AngleAxisd(steps * 2.0 * std::atan(0.5 * wdt), w0[i].normalized()));
        EXPECT_LT(p.orientation(i).angularDistance(scheme), 1e-12) << i;
        const Quat exact(Eigen::AngleAxisd(w0[i].norm() * t, w0[i].normalized()));
        EXPECT_LT(p.orientation(i).angularDistance(exact), 1.01 * steps * wdt * wdt * wdt / 12.0) << i;
        EXPECT_NEAR(p.orientation(i).norm(), 1.0, 1e-14) << i;
    }
}

}  // namespace
}  // namespace shearlab
