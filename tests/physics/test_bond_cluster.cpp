// Bonded clusters in the full Simulation: rigid motion produces no bond load,
// a dropped cluster stays intact below its strength and breaks above it, and
// the results are bit-identical for 1 and 2 threads.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <vector>

#include "bond_block.hpp"
#include "bond_rig.hpp"
#include "core/wall.hpp"

namespace shearlab {
namespace {

using bondtest::Rig;

constexpr double k_r = 1e-3, k_gap = 1e-6, k_dt = 1e-7;

// 2 x 2 x 2 simple-cubic cluster, face neighbours 1 um apart (12 bonds).
void add_cube(Rig& rig, const Vec3& origin, const Vec3& v = Vec3::Zero(), bool fixed = false) {
    const double s = 2 * k_r + k_gap;
    for (int a = 0; a < 2; ++a)
        for (int b = 0; b < 2; ++b)
            for (int c = 0; c < 2; ++c) rig.add(k_r, origin + s * Vec3(a, b, c), v, Vec3::Zero(), fixed);
}

Eigen::Matrix3d rotation(const Vec3& th) {
    const double t = th.norm();
    return t == 0.0 ? Eigen::Matrix3d::Identity() : Eigen::AngleAxisd(t, th / t).toRotationMatrix();
}

double max_load(const BondModel& m, double f_scale, double m_scale) {
    double e = 0.0;
    for (const BondState& s : m.bonds().state)
        e = std::max({e, std::abs(s.fn) / f_scale, s.ft.norm() / f_scale, std::abs(s.mn) / m_scale,
                      s.mt.norm() / m_scale});
    return e;
}

// Prescribed rigid motion (translation + rotation at 1e-3 rad per step about a
// generic axis, 1.1 turns): no bond load beyond round-off, measured against
// the load at the strength used elsewhere (5 MPa on R_B = 0.5 mm). The residue,
// ~6e-10, is the round-off of the prescribed chord velocities (eps |x| / dt per
// step) accumulated over 7000 steps; tolerance 1e-8.
TEST(BondCluster, RigidMotionProducesNoLoad) {
    Rig rig(bondtest::strong_params(0.5e-3), k_dt);
    add_cube(rig, Vec3(0.3e-3, -0.2e-3, 0.1e-3), Vec3::Zero(), true);
    const std::size_t n = rig.sim.particles.size();
    const Vec3 centre = rig.sim.particles.x[0] + Vec3(1e-3, 1e-3, 1e-3);
    std::vector<Vec3> arm(n);
    for (std::size_t k = 0; k < n; ++k) arm[k] = rig.sim.particles.x[k] - centre;
    const Vec3 W = Vec3(0.3, -0.8, 0.5).normalized() * 1e4;  // rad/s
    const Vec3 V(0.4, 0.1, -0.3);                            // m/s
    rig.sim.add_controller([&](Simulation& s) {
        const double t0 = static_cast<double>(s.steps()) * k_dt;
        const Eigen::Matrix3d R0 = rotation(W * t0), R1 = rotation(W * (t0 + k_dt));
        for (std::size_t k = 0; k < n; ++k) {
            s.particles.v[k] = V + (R1 - R0) * arm[k] / k_dt;  // chord: the exact rigid positions
            s.particles.omega[k] = W;
        }
    }, Simulation::ControllerReach::free_particles);  // sets the particles' motion
    rig.start();
    rig.sim.run(7000);
    ASSERT_EQ(rig.bonds->counts().intact, 12u);
    const BondSection sec = bond_section(0.5e-3);
    const double err = max_load(*rig.bonds, 5e6 * sec.area, 5e6 * sec.polar / 0.5e-3);
    std::printf("[bond] rigid rotation of a cube, 7000 steps: max load / load at 5 MPa = %.2e\n", err);
    EXPECT_LT(err, 1e-8);
}

// A free cluster drifting at constant velocity: loads stay exactly zero and
// the cluster does not deform (no drift over many steps).
TEST(BondCluster, FreeTranslationStaysExactlyUnloaded) {
    Rig rig(bondtest::strong_params(0.5e-3), k_dt);
    const Vec3 V(0.7, -0.2, 0.4);
    add_cube(rig, Vec3::Zero(), V);
    const std::vector<Vec3> x0 = rig.sim.particles.x;
    rig.start();
    rig.sim.run(5000);
    EXPECT_EQ(max_load(*rig.bonds, 1.0, 1.0), 0.0);
    const Vec3 shift = rig.sim.particles.x[0] - x0[0];
    for (std::size_t k = 0; k < x0.size(); ++k)
        EXPECT_LT((rig.sim.particles.x[k] - x0[k] - shift).norm(), 1e-15) << k;
    EXPECT_NEAR(shift.norm(), V.norm() * 5000 * k_dt, 1e-12);
}

struct DropResult {
    double peak_sigma = 0.0, peak_tau = 0.0;
    std::size_t broken = 0;
    double energy_in = 0.0, energy_out = 0.0;  // KE + mgz before and at the end, J
    bool finite = true;
};

DropResult drop(double v0, double sigma_max, double tau_max) {
    BondParams p = bondtest::strong_params(0.5e-3);
    p.normal_strength = sigma_max;
    p.shear_strength = tau_max;
    Rig rig(p, k_dt);
    rig.sim.gravity = Vec3(0, 0, -9.81);
    rig.sim.walls.push_back(make_plane("floor", 0, Vec3::Zero(), Vec3::UnitZ()));
    add_cube(rig, Vec3(0, 0, k_r + 1e-5), Vec3(0, 0, -v0));
    // tilt the impact a little so that the bonds see shear and bending too
    for (std::size_t k = 0; k < rig.sim.particles.size(); ++k) rig.sim.particles.v[k].x() += 0.2 * v0;
    auto energy = [&]() {
        const Particles& pp = rig.sim.particles;
        double e = pp.kinetic_energy() + rig.bonds->elastic_energy();
        for (std::size_t k = 0; k < pp.size(); ++k) e += pp.mass[k] * 9.81 * pp.x[k].z();
        return e;
    };
    rig.start();
    DropResult r;
    r.energy_in = energy();
    rig.sim.run(2500);  // the impact lasts ~2.5e-5 s; 2.5e-4 s covers it and the rebound
    r.peak_sigma = rig.bonds->peak_tensile_stress();
    r.peak_tau = rig.bonds->peak_shear_stress();
    r.broken = rig.bonds->counts().broken;
    r.energy_out = energy();
    for (const Vec3& x : rig.sim.particles.x) r.finite = r.finite && x.allFinite();
    return r;
}

// Drop at 0.3 and 3 m/s with unbreakable bonds to find the peak bond stresses,
// then with a strength between the two: the slow drop stays intact, the fast
// one breaks bonds, and no run ends with more energy than it started with.
TEST(BondCluster, DropStaysIntactBelowStrengthAndBreaksAbove) {
    const DropResult slow = drop(0.3, 1e30, 1e30), fast = drop(3.0, 1e30, 1e30);
    ASSERT_GT(fast.peak_sigma, slow.peak_sigma);
    ASSERT_GT(fast.peak_tau, slow.peak_tau);
    const double sigma = std::sqrt(slow.peak_sigma * fast.peak_sigma), tau = std::sqrt(slow.peak_tau * fast.peak_tau);
    const DropResult a = drop(0.3, sigma, tau), b = drop(3.0, sigma, tau);
    std::printf("[bond] drop: peaks slow %.3e/%.3e Pa, fast %.3e/%.3e Pa; strength %.3e/%.3e Pa -> broken %zu, %zu\n",
                slow.peak_sigma, slow.peak_tau, fast.peak_sigma, fast.peak_tau, sigma, tau, a.broken, b.broken);
    EXPECT_EQ(a.broken, 0u);
    EXPECT_GT(b.broken, 0u);
    for (const DropResult* d : {&slow, &fast, &a, &b}) {
        EXPECT_TRUE(d->finite);
        EXPECT_LE(d->energy_out, d->energy_in);
    }
}

// 4 x 4 x 4 block of unequal spheres with weak bonds hitting the floor: 1 and
// 2 threads must give the same bits (positions, spins, bond loads, break log).
// 120 steps: the start of the impact, where the first bonds break. (With
// OpenMP on an oversubscribed machine each 2-thread step can cost milliseconds
// of barrier waits; tests/slow/test_bond_threads.cpp runs the whole impact.)
TEST(BondCluster, ThreadInvariance) { bondtest::expect_thread_invariance(120); }

}  // namespace
}  // namespace shearlab
