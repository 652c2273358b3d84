// Two bonded spheres driven at constant rates through the full Simulation
// (velocity Verlet, contacts, BondModel as a force source): the bond load
// grows as the analytic law says and the bond breaks within one step of the
// time at which the PC2004 stress reaches the strength.
//
// Both spheres are `fixed` (prescribed velocity and spin), 1 um apart so that
// Hertz-Mindlin never acts. Numbers: R = 1 mm, R_B = 0.5 mm, Sn = 2e12 N/m^3,
// St = 8e11 N/m^3, dt = 1e-7 s.
//
// Predicted break times (first step whose end-of-step stress exceeds the strength):
//   pull at u:             sigma = Sn u t               t* = sigma_max / (Sn u)
//   slide at u:            tau   = St u t               t* = tau_max / (St u)
//   twist at w:            tau   = |Mn| R_B/J = St R_B w t      t* = tau_max / (St R_B w)
//   bend at relative w:    sigma = 2|Mt| R_B/J = Sn R_B w t     t* = sigma_max / (Sn R_B w)
//   pull + bend:           sigma = Sn (u + R_B w) t     t* = sigma_max / (Sn (u + R_B w))
#include <gtest/gtest.h>

#include <cstdio>

#include "bond_rig.hpp"

namespace shearlab {
namespace {

using bondtest::Rig;

constexpr double k_r = 1e-3, k_rb = 0.5e-3, k_dt = 1e-7, k_gap = 1e-6;

BondParams breakable() {
    BondParams p = bondtest::strong_params(k_rb);
    p.normal_strength = 5e6;
    p.shear_strength = 4e6;
    return p;
}

struct Drive {
    Vec3 vi = Vec3::Zero(), wi = Vec3::Zero(), wj = Vec3::Zero();
    double ri = k_r, rj = k_r;
};

// Runs the pair until the bond breaks; checks the event time against t_pred.
// The tolerance is one step plus 1e-6 of the time (round-off of the time sum
// and, for sliding, the O(phi^2) = 6e-6 geometric shortening of |Ft|).
void expect_break(Rig& rig, double t_pred, BondBreak mode, const char* label) {
    const int max_steps = static_cast<int>(2.0 * t_pred / k_dt) + 10;
    ASSERT_TRUE(rig.run_until_break(max_steps)) << label;
    const BreakEvent& e = rig.bonds->break_events().front();
    EXPECT_EQ(e.mode, mode) << label;
    EXPECT_GT(e.time, t_pred - 1e-6 * t_pred) << label;
    EXPECT_LE(e.time, t_pred + k_dt + 1e-6 * t_pred) << label;
    std::printf("[bond] %-22s predicted %.9e s, broke at %.9e s (%.3f steps after)\n", label, t_pred, e.time,
                (e.time - t_pred) / k_dt);
    // gone for good: no force from then on (no contact either, the pair is apart)
    rig.sim.run(20);
    EXPECT_EQ(rig.bonds->counts().intact, 0u);
    EXPECT_EQ(rig.sim.particles.f[0].norm() + rig.sim.particles.torque[0].norm(), 0.0) << label;
    EXPECT_EQ(rig.bonds->break_events().size(), 1u);
}

Rig make(const Drive& d, const BondParams& p = breakable()) {
    Rig rig(p, k_dt);
    rig.add(d.ri, Vec3(d.ri + d.rj + k_gap, 0, 0), d.vi, d.wi, true);  // i (index 0)
    rig.add(d.rj, Vec3(0, 0, 0), Vec3::Zero(), d.wj, true);            // j
    rig.start();
    return rig;
}

TEST(BondLoading, PullForceAndTensileBreak) {
    Drive d;
    const double u = 0.0097;  // t* = 2.577e-4 s, inside step 2578
    d.vi = Vec3(u, 0, 0);
    Rig rig = make(d);
    const BondSection sec = bond_section(k_rb);
    // force = Sn A delta before the break
    rig.sim.run(1000);
    ASSERT_EQ(rig.bonds->counts().intact, 1u);
    const double delta = 1000 * k_dt * u;
    const double expect = 2e12 * sec.area * delta;
    EXPECT_NEAR(rig.sim.particles.f[0].x(), -expect, 1e-9 * expect);  // pulls i back
    EXPECT_NEAR(rig.sim.particles.f[1].x(), expect, 1e-9 * expect);
    std::printf("[bond] pull: F = %.12e N, Sn A delta = %.12e N, rel err %.2e\n", -rig.sim.particles.f[0].x(),
                expect, std::abs(-rig.sim.particles.f[0].x() - expect) / expect);
    expect_break(rig, 5e6 / (2e12 * u), BondBreak::tension, "pull");
}

TEST(BondLoading, SlideForceAndShearBreak) {
    Drive d;
    const double u = 0.0047;
    d.vi = Vec3(0, u, 0);
    Rig rig = make(d);
    const BondSection sec = bond_section(k_rb);
    rig.sim.run(2000);
    const double delta = 2000 * k_dt * u;
    const double expect = 8e11 * sec.area * delta;
    // |Ft| = St A delta up to the axis turning by phi = delta/d = 5e-4 (phi^2 = 2.5e-7)
    EXPECT_NEAR(rig.bonds->bonds().state[0].ft.norm(), expect, 1e-6 * expect);
    EXPECT_NEAR(rig.sim.particles.f[0].y(), -expect, 1e-3 * expect);  // (Fn from the axis turn adds phi Fn)
    expect_break(rig, 4e6 / (8e11 * u), BondBreak::shear, "slide");
}

TEST(BondLoading, TwistMomentAndShearBreak) {
    Drive d;
    const double w = 9.7;
    d.wi = Vec3(w, 0, 0);
    Rig rig = make(d);
    const BondSection sec = bond_section(k_rb);
    rig.sim.run(500);
    const double expect = 8e11 * sec.polar * 500 * k_dt * w;  // St J theta
    EXPECT_NEAR(rig.bonds->bonds().state[0].mn, -expect, 1e-9 * expect);
    EXPECT_NEAR(rig.sim.particles.torque[0].x(), -expect, 1e-9 * expect);
    EXPECT_NEAR(rig.sim.particles.torque[1].x(), expect, 1e-9 * expect);
    expect_break(rig, 4e6 / (8e11 * k_rb * w), BondBreak::shear, "twist");
}

TEST(BondLoading, BendMomentAndTensileBreak) {
    Drive d;
    const double w = 9.7;  // relative rate; opposite spins keep the bond point together
    d.wi = Vec3(0, 0, 0.5 * w);
    d.wj = Vec3(0, 0, -0.5 * w);
    Rig rig = make(d);
    const BondSection sec = bond_section(k_rb);
    rig.sim.run(500);
    const double expect = 2e12 * 0.5 * sec.polar * 500 * k_dt * w;  // Sn J/2 theta
    EXPECT_NEAR(rig.bonds->bonds().state[0].mt.norm(), expect, 1e-9 * expect);
    EXPECT_NEAR(rig.sim.particles.torque[0].z(), -expect, 1e-9 * expect);
    expect_break(rig, 5e6 / (2e12 * k_rb * w), BondBreak::tension, "bend");
}

// Tension and bending together break earlier, exactly at the combined stress.
TEST(BondLoading, CombinedTensionAndBendingBreakEarlier) {
    Drive d;
    const double u = 0.0097, w = 10.3;
    d.vi = Vec3(u, 0, 0);
    d.wi = Vec3(0, 0, 0.5 * w);
    d.wj = Vec3(0, 0, -0.5 * w);
    Rig rig = make(d);
    const double t_comb = 5e6 / (2e12 * (u + k_rb * w));
    EXPECT_LT(t_comb, 5e6 / (2e12 * u));
    EXPECT_LT(t_comb, 5e6 / (2e12 * k_rb * w));
    expect_break(rig, t_comb, BondBreak::tension, "pull+bend");
}

// Different radii: R_B = 0.5 x the smaller radius; the load follows A = pi R_B^2
// and the bending moment of the disc, with the lever arms of the two spheres.
TEST(BondLoading, DifferentRadii) {
    const double ri = 1.6e-3, rj = 0.8e-3;
    BondParams p = breakable();
    p.radius = 0.0;
    p.radius_scale = 0.5;
    const double rb = 0.5 * rj;
    const BondSection sec = bond_section(rb);
    {
        Drive d;
        d.ri = ri;
        d.rj = rj;
        const double u = 0.0103;
        d.vi = Vec3(u, 0, 0);
        Rig rig = make(d, p);
        rig.sim.run(1000);
        ASSERT_EQ(rig.bonds->bonds().size(), 1u);
        EXPECT_DOUBLE_EQ(rig.bonds->bonds().section[0].radius, rb);
        const double expect = 2e12 * sec.area * 1000 * k_dt * u;
        EXPECT_NEAR(rig.sim.particles.f[0].x(), -expect, 1e-9 * expect);
        expect_break(rig, 5e6 / (2e12 * u), BondBreak::tension, "pull, radii 1.6/0.8");
    }
    {
        // pure bending with unequal lever arms: w_i l_i = -w_j l_j keeps the bond
        // point together; l_i = (d + r_i - r_j)/2, l_j = (d - r_i + r_j)/2
        Drive d;
        d.ri = ri;
        d.rj = rj;
        const double w = 9.7, dist = ri + rj + k_gap;
        const double li = 0.5 * (dist + ri - rj), lj = 0.5 * (dist - ri + rj);
        d.wi = Vec3(0, 0, w * lj / (li + lj));
        d.wj = Vec3(0, 0, -w * li / (li + lj));
        Rig rig = make(d, p);
        rig.sim.run(300);
        const double expect = 2e12 * 0.5 * sec.polar * 300 * k_dt * w;
        EXPECT_NEAR(rig.bonds->bonds().state[0].mt.norm(), expect, 1e-9 * expect);
        EXPECT_LT(rig.bonds->bonds().state[0].ft.norm() * rb, 1e-9 * expect);
        expect_break(rig, 5e6 / (2e12 * rb * w), BondBreak::tension, "bend, radii 1.6/0.8");
    }
}

// Breaking never adds energy: two free spheres flying apart (and spinning).
// Before the break KE + bond energy is conserved up to velocity Verlet's
// bounded energy error, ~(w dt)^2/4 = 7e-4 with w = sqrt(Sn A/m*) = 5.4e5 rad/s
// (tolerance 2e-3); after it the kinetic energy is constant and below the total
// before (the bond's elastic energy is dissipated, not returned).
TEST(BondLoading, BreakingNeverAddsEnergy) {
    BondParams p = breakable();
    Rig rig(p, k_dt);
    const double u = 1.0;  // m/s: the energy at the strength, (sigma_max A)^2/(2 Sn A) = 4.9e-6 J, needs > 1.35 m/s
    rig.add(k_r, Vec3(2 * k_r + k_gap, 0, 0), Vec3(u, 0.3 * u, 0), Vec3(0, 0, 200.0));
    rig.add(k_r, Vec3(0, 0, 0), Vec3(-u, 0, 0.2 * u), Vec3(50.0, 0, 0));
    rig.start();
    const double e0 = rig.sim.particles.kinetic_energy();
    double e_before = e0;
    bool broke = false;
    for (int k = 0; k < 20000 && !broke; ++k) {
        rig.sim.step();
        broke = !rig.bonds->break_events().empty();
        if (!broke) {
            e_before = rig.sim.particles.kinetic_energy() + rig.bonds->elastic_energy();
            EXPECT_NEAR(e_before, e0, 2e-3 * e0);
        }
    }
    ASSERT_TRUE(broke);
    const double ke_after = rig.sim.particles.kinetic_energy();
    const double released = ParallelBond::elastic_energy(rig.bonds->break_events().front().state,
                                                         rig.bonds->params(0), rig.bonds->bonds().section[0]);
    // the released energy is lost, not turned into motion; it is known to within
    // the one step (8 % of the bond energy at 1 m/s) between e_before and the break
    EXPECT_LE(ke_after, e_before - 0.8 * released);
    EXPECT_EQ(rig.bonds->elastic_energy(), 0.0);
    rig.sim.run(100);
    EXPECT_NEAR(rig.sim.particles.kinetic_energy(), ke_after, 1e-12 * ke_after);
    std::printf("[bond] energy: before break %.9e J, kinetic after %.9e J (released %.3e J)\n", e_before, ke_after,
                e_before - ke_after);
}

}  // namespace
}  // namespace shearlab
