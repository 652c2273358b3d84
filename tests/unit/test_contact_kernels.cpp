// Kernel unit tests for the contact sub-models (STYLE.md 2.7 item 1).
//
// Every expected value is computed here from the formula in METHOD.md (or typed in
// from an independent hand calculation), never read back from the code under test.
// Tolerances: a quantity that the code evaluates with a different but
// algebraically identical expression may differ by a few ulp, so "exact" means a
// relative 1e-13 (about 500 ulp, which covers reassociation in sqrt/pow chains).
//
// Frame tests (objectivity, wall = huge sphere) are in
// test_contact_kernels_frame.cpp.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

#include "contact/contact_geometry.hpp"
#include "contact/contact_law.hpp"
#include "contact/hertz_normal.hpp"
#include "contact/mindlin_tangential.hpp"
#include "contact/pair_input.hpp"
#include "contact/restitution_damping.hpp"
#include "contact/rolling.hpp"

namespace shearlab {
namespace {

constexpr double k_exact = 1e-13;

// Soil of the calibrated model and a second, stiffer material.
const Material k_soil{"soil", 1.488e7, 0.25, 1800.0};
const Material k_rock{"rock", 3.0e7, 0.30, 2600.0};

PairInput pair_input(const Material& a, const Material& b, double e, double mu, double mu_r = 0.0) {
    InteractionProps p;
    p.restitution = e;
    p.friction = mu;
    p.rolling_friction = mu_r;
    p.normal_stiffness = 2.0e4;
    p.tangential_stiffness = 1.5e4;
    return {a, b, p};
}

// A contact with normal +z, overlap `delta`, radii r_i, r_j, no motion.
ContactGeometry static_geometry(double delta, double r_i = 2.0e-3, double r_j = 1.5e-3, double m_i = 6.0e-5,
                                double m_j = 2.5e-5) {
    const double dist = r_i + r_j - delta;
    return pair_geometry(Vec3(0, 0, dist), dist, r_i, r_j, m_i, m_j, Vec3::Zero(), Vec3::Zero(), Vec3::Zero(),
                         Vec3::Zero());
}

void expect_rel(double got, double want, double rel, const char* what) {
    EXPECT_LE(std::abs(got - want), rel * std::abs(want)) << what << ": got " << got << ", want " << want;
}

// ---------------------------------------------------------------- moduli
TEST(EffectiveModuli, IdenticalMaterialsMatchHandValues) {
    // E = 2 G (1 + nu) = 3.72e7 Pa; E* = E / (2 (1 - nu^2)) = 1.984e7 Pa;
    // G* = 1 / (2 (2 - nu)/G) = 1.488e7 / 3.5 Pa.
    EXPECT_DOUBLE_EQ(k_soil.youngs_modulus(), 3.72e7);
    expect_rel(effective_youngs(k_soil, k_soil), 1.984e7, k_exact, "E*");
    expect_rel(effective_shear(k_soil, k_soil), 4251428.571428571, k_exact, "G*");
}

TEST(EffectiveModuli, MixedMaterialsMatchHandValuesAndAreSymmetric) {
    // Hand values (python, METHOD.md's form 1/G* = sum 2 (2-nu)(1+nu)/E):
    //   E*(soil, rock) = 27123587.313160773 Pa, G*(soil, rock) = 5738084.220268394 Pa.
    expect_rel(effective_youngs(k_soil, k_rock), 27123587.313160773, k_exact, "E* mixed");
    expect_rel(effective_shear(k_soil, k_rock), 5738084.220268394, k_exact, "G* mixed");
    EXPECT_DOUBLE_EQ(effective_youngs(k_soil, k_rock), effective_youngs(k_rock, k_soil));
    EXPECT_DOUBLE_EQ(effective_shear(k_soil, k_rock), effective_shear(k_rock, k_soil));
}

// ---------------------------------------------------------------- geometry
TEST(ContactGeometry, PairKinematicsMatchHandFormulae) {
    const double ri = 2e-3, rj = 1e-3, delta = 1e-5, mi = 3e-5, mj = 1e-5;
    const Vec3 n = Vec3(1, 2, 2) / 3.0;
    const double dist = ri + rj - delta;
    const Vec3 vi(0.1, -0.2, 0.05), vj(-0.03, 0.04, 0.0), wi(3.0, -1.0, 2.0), wj(-2.0, 0.5, 1.0);
    const ContactGeometry g = pair_geometry(dist * n, dist, ri, rj, mi, mj, vi, vj, wi, wj);
    expect_rel(g.delta, delta, 1e-10, "delta");  // dist = 3e-3 - 1e-5 loses ~1e-19 m
    EXPECT_LT((g.n - n).norm(), 1e-15);
    expect_rel(g.r_eff, 2e-3 / 3.0, k_exact, "R*");
    expect_rel(g.m_eff, 0.75e-5, k_exact, "m*");
    // contact point in the middle of the lens; v_rel includes the spin of both
    const double li = ri - 0.5 * delta, lj = rj - 0.5 * delta;
    const Vec3 vc = (vi + wi.cross(-li * n)) - (vj + wj.cross(lj * n));
    EXPECT_LT((g.v_rel - vc).norm(), 1e-15);
    EXPECT_NEAR(g.vn, vc.dot(n), 1e-15);
    EXPECT_LT((g.vt - (vc - vc.dot(n) * n)).norm(), 1e-15);
    EXPECT_NEAR(g.vt.dot(n), 0.0, 1e-16);
}

// ---------------------------------------------------------------- normal
TEST(HertzNormal, KnownOverlapGivesAnalyticForceAndStiffness) {
    const auto p = HertzNormal::mix(pair_input(k_soil, k_rock, 0.5, 0.5));
    const double e_star = 27123587.313160773, r_star = 2e-3 * 1.5e-3 / 3.5e-3;
    for (double delta : {1e-7, 2e-5, 1e-4}) {
        const ContactGeometry g = static_geometry(delta);
        const double delta_g = g.delta;  // the overlap the kernel sees (rounded dist)
        const NormalOut nf = HertzNormal::evaluate(g, p);
        // Fn = 4/3 E* sqrt(R*) delta^(3/2);  Sn = 2 E* sqrt(R* delta)
        expect_rel(nf.force, 4.0 / 3.0 * e_star * std::sqrt(r_star) * std::pow(delta_g, 1.5), k_exact, "Fn");
        expect_rel(nf.stiffness, 2.0 * e_star * std::sqrt(r_star * delta_g), k_exact, "Sn");
        // Sn is dFn/ddelta: central difference with h = 1e-4 delta, truncation
        // (h/delta)^2/24 ~ 4e-10 relative, round-off ~ 1e-16 delta/h ~ 1e-12.
        ContactGeometry gp = g, gm = g;
        gp.delta = delta_g * (1.0 + 1e-4);
        gm.delta = delta_g * (1.0 - 1e-4);
        const double fd = (HertzNormal::evaluate(gp, p).force - HertzNormal::evaluate(gm, p).force) /
                          (gp.delta - gm.delta);
        expect_rel(nf.stiffness, fd, 1e-8, "Sn vs dFn/ddelta");
    }
    // 3/2 power law: four times the overlap, eight times the force.
    ContactGeometry g1 = static_geometry(1e-5), g4 = g1;
    g4.delta = 4.0 * g1.delta;
    expect_rel(HertzNormal::evaluate(g4, p).force, 8.0 * HertzNormal::evaluate(g1, p).force, k_exact, "Fn scaling");
}

TEST(LinearNormal, ForceIsKnDeltaAndStiffnessKn) {
    const auto p = LinearNormal::mix(pair_input(k_soil, k_soil, 0.5, 0.5));
    EXPECT_EQ(p.k_n, 2.0e4);
    const ContactGeometry g = static_geometry(3e-5);
    const NormalOut nf = LinearNormal::evaluate(g, p);
    expect_rel(nf.force, 2.0e4 * g.delta, k_exact, "Fn linear");
    EXPECT_EQ(nf.stiffness, 2.0e4);
}

// ---------------------------------------------------------------- damping
TEST(RestitutionDamping, BetaMatchesHandValues) {
    // beta = ln e / sqrt(ln^2 e + pi^2), python reference values
    expect_rel(RestitutionDamping::beta(0.1), -0.5911550337988976, k_exact, "beta(0.1)");
    expect_rel(RestitutionDamping::beta(0.5), -0.2154537619662468, k_exact, "beta(0.5)");
    expect_rel(RestitutionDamping::beta(0.9), -0.03351844910567637, k_exact, "beta(0.9)");
    EXPECT_EQ(RestitutionDamping::beta(1.0), 0.0);
    const auto d = RestitutionDamping::mix(pair_input(k_soil, k_soil, 0.5, 0.5), 2.0 * std::sqrt(5.0 / 6.0));
    expect_rel(d.gamma, 2.0 * std::sqrt(5.0 / 6.0) * 0.2154537619662468, k_exact, "gamma");
    expect_rel(RestitutionDamping::coefficient(d, 400.0, 1e-4), d.gamma * 0.2, k_exact, "c = gamma sqrt(k m)");
}

// Fn_d = -2 sqrt(5/6) beta sqrt(Sn m*) vn opposes the relative normal velocity.
template <class Law>
void check_damping_sign(double factor) {
    const PairInput in = pair_input(k_soil, k_soil, 0.3, 0.5);
    const auto p = Law::mix(in);
    const double beta = RestitutionDamping::beta(0.3);
    for (double vn : {-0.2, -1e-3, 1e-3, 0.2}) {
        const double ri = 2e-3, rj = 1.5e-3, delta = 2e-5, dist = ri + rj - delta;
        const ContactGeometry g = pair_geometry(Vec3(0, 0, dist), dist, ri, rj, 6e-5, 2.5e-5, Vec3(0, 0, vn),
                                                Vec3::Zero(), Vec3::Zero(), Vec3::Zero());
        typename Law::History h{};
        const ContactForce c = Law::evaluate(g, p, h, 1e-6);
        const NormalOut nf = Law::NormalT::evaluate(g, p.normal);
        const double f_damp = c.fn - nf.force;
        EXPECT_LT(f_damp * vn, 0.0) << "damping must oppose vn = " << vn;
        // -c vn with c = -factor beta sqrt(Sn m*) >= 0
        expect_rel(f_damp, factor * beta * std::sqrt(nf.stiffness * g.m_eff) * vn, 1e-12, "damping magnitude");
    }
}

TEST(RestitutionDamping, NormalDampingOpposesRelativeNormalVelocity) {
    check_damping_sign<HertzMindlin>(2.0 * std::sqrt(5.0 / 6.0));
    check_damping_sign<ContactLaw<LinearNormal, LinearTangential, NoRolling>>(2.0);
}

// A linear spring-dashpot with c = -2 beta sqrt(k m*) rebounds with exactly e
// (contact ending at delta = 0). Integrated here with velocity Verlet at
// dt = T_c / 4000; the O(dt) start/end error bounds the tolerance (2e-3).
TEST(RestitutionDamping, LinearSpringDashpotReboundsWithRestitution) {
    using Law = ContactLaw<LinearNormal, LinearTangential, NoRolling>;
    for (double e : {0.2, 0.5, 0.9}) {
        const auto p = Law::mix(pair_input(k_soil, k_soil, e, 0.0));
        const double m = 1e-4, m_eff = 1e-4;  // particle i on a wall
        const double t_c = k_pi / std::sqrt(2.0e4 / m_eff);
        const double dt = t_c / 4000.0, r = 1e-3, v0 = -0.5;
        double z = r, v = v0, f = 0.0;
        Law::History h{};
        auto force = [&](double zz, double vv) {
            if (zz >= r) return 0.0;
            const ContactGeometry g = wall_geometry(zz, Vec3::UnitZ(), r, m, Vec3(0, 0, vv), Vec3::Zero(),
                                                    Vec3::Zero());
            return Law::evaluate(g, p, h, dt).f.z();
        };
        for (int s = 0; s < 20000 && !(z > r && v > 0.0); ++s) {
            v += 0.5 * dt * f / m;
            z += dt * v;
            f = force(z, v);
            v += 0.5 * dt * f / m;
        }
        EXPECT_NEAR(v / -v0, e, 2e-3) << "e = " << e;
    }
}

// ---------------------------------------------------------------- tangential
// Load, unload and reload along x (after MercuryDPM ContactLawTestHelpers
// normalAndTangentialLoadingTest): a scalar reference spring
// xi += vt dt, clipped to +-mu Fn / St, must be followed exactly, with
// Ft = -St xi (no damping, e = 1) and |Ft| <= mu Fn at every step.
template <class Tangential>
void check_load_unload_reload(const PairInput& in, double k_t_expected) {
    const auto p = Tangential::mix(in);
    const RestitutionDamping::Params no_damp{0.0};
    const double fn = 0.02, mu = in.props.friction, dt = 1e-6, v = 2e-3;
    ContactGeometry g = static_geometry(1e-5);
    const double k_t = k_t_expected;
    const double xi_cap = mu * fn / k_t;
    typename Tangential::History h{};
    double xi_ref = 0.0;
    int slipping_steps = 0;
    // phases: load to slip, reverse through zero to slip the other way, reload
    const int phase_steps[3] = {int(2.0 * xi_cap / (v * dt)), int(4.0 * xi_cap / (v * dt)),
                                int(4.0 * xi_cap / (v * dt))};
    const double phase_v[3] = {v, -v, v};
    for (int ph = 0; ph < 3; ++ph)
        for (int s = 0; s < phase_steps[ph]; ++s) {
            g.vt = Vec3(phase_v[ph], 0, 0);
            g.v_rel = g.vt;
            const Vec3 ft = Tangential::evaluate(g, p, no_damp, h, fn, dt);
            xi_ref = std::clamp(xi_ref + phase_v[ph] * dt, -xi_cap, xi_cap);
            const bool slipping = std::abs(xi_ref) == xi_cap;
            slipping_steps += slipping;
            ASSERT_NEAR(ft.x(), -k_t * xi_ref, 1e-12 * mu * fn) << "phase " << ph << " step " << s;
            ASSERT_EQ(ft.y(), 0.0);
            ASSERT_EQ(ft.z(), 0.0);
            ASSERT_LE(ft.norm(), mu * fn * (1.0 + 1e-14));
            ASSERT_NEAR(h.spring.x(), xi_ref, 1e-12 * xi_cap);  // spring truncated at the cap
            if (slipping) {
                ASSERT_NEAR(std::abs(ft.x()), mu * fn, 1e-12 * mu * fn);
            }
        }
    EXPECT_GT(slipping_steps, phase_steps[0] / 4);  // the path really slid
}

TEST(MindlinTangential, LoadUnloadReloadFollowsSpringAndCoulombCap) {
    const PairInput in = pair_input(k_soil, k_rock, 1.0, 0.4);
    const ContactGeometry g = static_geometry(1e-5);
    // St = 8 G* sqrt(R* delta), G* from the hand value above
    check_load_unload_reload<MindlinTangential>(in, 8.0 * 5738084.220268394 * std::sqrt(g.r_eff * g.delta));
}

TEST(LinearTangential, LoadUnloadReloadFollowsSpringAndCoulombCap) {
    check_load_unload_reload<LinearTangential>(pair_input(k_soil, k_soil, 1.0, 0.3), 1.5e4);
}

TEST(MindlinTangential, NormalUnloadingWhileSlidingTruncatesSpring) {
    // Fn falls with delta while the contact slides: the cap mu Fn shrinks and the
    // spring must shrink with it (|xi| = mu Fn / St at every step).
    const auto p = MindlinTangential::mix(pair_input(k_soil, k_soil, 1.0, 0.5));
    const auto pn = HertzNormal::mix(pair_input(k_soil, k_soil, 1.0, 0.5));
    const RestitutionDamping::Params no_damp{0.0};
    MindlinTangential::History h{};
    ContactGeometry g = static_geometry(2e-5);
    g.vt = Vec3(0, 0.5, 0);  // xi_cap / (vt dt) ~ 13 steps at the start
    const double dt = 1e-6;
    for (int s = 0; s < 400; ++s) {
        g.delta = 2e-5 * (1.0 - 0.002 * s);  // unload to 20 % of the initial overlap
        const double fn = HertzNormal::evaluate(g, pn).force;
        const double k_t = 8.0 * 4251428.571428571 * std::sqrt(g.r_eff * g.delta);
        const Vec3 ft = MindlinTangential::evaluate(g, p, no_damp, h, fn, dt);
        ASSERT_LE(ft.norm(), 0.5 * fn * (1.0 + 1e-13)) << s;
        if (s > 50) {  // sliding by then
            ASSERT_NEAR(ft.norm(), 0.5 * fn, 1e-12 * fn) << s;
            ASSERT_NEAR(h.spring.norm(), 0.5 * fn / k_t, 1e-9 * h.spring.norm()) << s;
            ASSERT_LT(ft.dot(g.vt), 0.0);
        }
    }
}

TEST(MindlinTangential, DampedSpringSlidesOnTheElasticTrialForce) {
    // The documented rule (mindlin_tangential.hpp): the contact slides when the
    // elastic trial force St |xi + vt dt| exceeds mu Fn; the spring is then
    // scaled onto the limit and Ft = -St xi (|Ft| = mu Fn, no viscous part).
    // While sticking Ft = -St xi - ct vt, scaled onto mu Fn if the viscous part
    // takes it over (the spring is kept), so |Ft| <= mu Fn always.
    const PairInput in = pair_input(k_soil, k_soil, 0.4, 0.5);
    const auto law = HertzMindlin::mix(in);
    ContactGeometry g = static_geometry(1e-5);
    const double fn = 0.02, dt = 1e-6;
    const double k_t = 8.0 * 4251428.571428571 * std::sqrt(g.r_eff * g.delta);
    const double c_t = law.damping.gamma * std::sqrt(k_t * g.m_eff);
    MindlinTangential::History h{};
    int slid = 0, stuck = 0;
    for (int s = 0; s < 3000; ++s) {
        const double ang = 2e-3 * s;  // the sliding direction turns in the tangent plane
        g.vt = 3e-3 * Vec3(std::cos(ang), std::sin(ang), 0.0) * (s < 2000 ? 1.0 : -1.0);
        const Vec3 trial = h.spring + g.vt * dt;  // n is fixed: no rotation
        const Vec3 ft = MindlinTangential::evaluate(g, law.tangential, law.damping, h, fn, dt);
        ASSERT_NEAR(ft.z(), 0.0, 1e-18);
        if (k_t * trial.norm() > 0.5 * fn) {
            ++slid;
            ASSERT_NEAR(ft.norm(), 0.5 * fn, 1e-12 * fn) << s;
            ASSERT_LT((ft + k_t * h.spring).norm(), 1e-12 * fn) << s;
            ASSERT_LT((h.spring - trial * (0.5 * fn / (k_t * trial.norm()))).norm(), 1e-12 * trial.norm()) << s;
        } else {
            ++stuck;
            Vec3 expect = -k_t * trial - c_t * g.vt;
            if (expect.norm() > 0.5 * fn) expect *= 0.5 * fn / expect.norm();
            ASSERT_LT((ft - expect).norm(), 1e-12 * fn) << s;
            ASSERT_LE(ft.norm(), 0.5 * fn * (1.0 + 1e-12)) << s;
            ASSERT_LT((h.spring - trial).norm(), 1e-12 * trial.norm() + 1e-30) << s;
        }
    }
    EXPECT_GT(slid, 500);  // both sliding phases were reached
    EXPECT_GT(stuck, 50);  // and the reversal re-stuck
}

TEST(MindlinTangential, SpringIsRotatedIntoTheNewTangentPlane) {
    // No relative motion, the normal turns by 30 degrees: the spring must stay
    // in the tangent plane and keep its length (rotate-and-rescale).
    const auto p = MindlinTangential::mix(pair_input(k_soil, k_soil, 1.0, 0.5));
    MindlinTangential::History h;
    h.spring = Vec3(2e-7, -1e-7, 0.0);
    const double len = h.spring.norm();
    ContactGeometry g = static_geometry(1e-5);
    for (int s = 1; s <= 30; ++s) {
        const double a = s * k_pi / 180.0;
        g.n = Vec3(std::sin(a), 0.0, std::cos(a));
        const Vec3 ft = MindlinTangential::evaluate(g, p, RestitutionDamping::Params{0.0}, h, 1.0, 1e-6);
        ASSERT_NEAR(h.spring.dot(g.n), 0.0, 1e-15 * len);
        ASSERT_NEAR(h.spring.norm(), len, 1e-14 * len);
        ASSERT_NEAR(ft.dot(g.n), 0.0, 1e-15 * ft.norm());
    }
}

TEST(ContactGeometry, RotateRescaleKeepsZeroAndNormalOnlyVectors) {
    // The spring rotation computes every case and selects: a zero spring stays
    // zero (no 0/0), a spring along the normal projects to exactly zero and is
    // not rescaled, and a tangential one turned by `twist` about n keeps its
    // length and turns by atan(twist) (the first-order rotation s + twist n x s,
    // rescaled).
    const Vec3 n = Vec3(1, -1, 2).normalized();
    for (const double twist : {0.0, 0.3}) {
        Vec3 zero = Vec3::Zero();
        rotate_rescale_into_plane(zero, n, twist);
        EXPECT_EQ(zero, Vec3::Zero());
        Vec3 along(0.0, 0.0, 3e-7);
        rotate_rescale_into_plane(along, Vec3::UnitZ(), twist);
        EXPECT_EQ(along.norm(), 0.0);
        const Vec3 t0 = 2e-7 * n.unitOrthogonal();
        Vec3 t = t0;
        rotate_rescale_into_plane(t, n, twist);
        expect_rel(t.norm(), t0.norm(), k_exact, "length");
        EXPECT_NEAR(std::atan2(t0.cross(t).dot(n), t0.dot(t)), std::atan(twist), 1e-14);
    }
}

// ---------------------------------------------------------------- rolling
ContactGeometry spinning_geometry(const Vec3& wi, const Vec3& wj) {
    const double ri = 2e-3, rj = 1.5e-3, delta = 1e-5, dist = ri + rj - delta;
    const Vec3 n = Vec3(1, -1, 2).normalized();
    return pair_geometry(dist * n, dist, ri, rj, 6e-5, 2.5e-5, Vec3::Zero(), Vec3::Zero(), wi, wj);
}

TEST(NoRolling, GivesNoTorque) {
    const ContactGeometry g = spinning_geometry(Vec3(5, 1, 0), Vec3(0, -3, 1));
    NoRolling::History h;
    const RollingTorque t = NoRolling::evaluate(g, {}, NormalOut{1.0, 1e3}, h, 1.0, 1e-6);
    EXPECT_EQ(t.on_i, Vec3::Zero());
    EXPECT_EQ(t.on_j, Vec3::Zero());
}

TEST(ConstantTorqueRolling, TorqueHasCapMagnitudeAndOpposesRolling) {
    const auto p = ConstantTorqueRolling::mix(pair_input(k_soil, k_soil, 0.5, 0.5, 0.2));
    const double fn = 0.05;
    const ContactGeometry g = spinning_geometry(Vec3(5, 1, 0.5), Vec3(0, -3, 1));
    ConstantTorqueRolling::History h;
    const RollingTorque t = ConstantTorqueRolling::evaluate(g, p, NormalOut{fn, 1e3}, h, fn, 1e-6);
    const Vec3 wr = g.omega_rel - g.omega_rel.dot(g.n) * g.n;  // twisting is not resisted
    // tau_i = -mu_r Fn l_i w_r/|w_r|, tau_j = +mu_r Fn l_j w_r/|w_r|
    EXPECT_LT((t.on_i + 0.2 * fn * g.lever_i * wr.normalized()).norm(), 1e-15 * 0.2 * fn * g.lever_i);
    EXPECT_LT((t.on_j - 0.2 * fn * g.lever_j * wr.normalized()).norm(), 1e-15 * 0.2 * fn * g.lever_j);
    EXPECT_LT(t.on_i.dot(wr), 0.0);
    EXPECT_NEAR(t.on_i.dot(g.n), 0.0, 1e-18);
    // pure twist (w_r = 0) and vanishing spin give no torque
    const ContactGeometry twist = spinning_geometry(3.0 * g.n, Vec3::Zero());
    EXPECT_LT(ConstantTorqueRolling::evaluate(twist, p, NormalOut{fn, 1e3}, h, fn, 1e-6).on_i.norm(), 1e-12 * fn * 2e-3 * 0.2);
    const ContactGeometry slow = spinning_geometry(Vec3(1e-10, 0, 0), Vec3::Zero());
    EXPECT_EQ(ConstantTorqueRolling::evaluate(slow, p, NormalOut{fn, 1e3}, h, fn, 1e-6).on_i, Vec3::Zero());
    // no normal force, no rolling resistance
    EXPECT_EQ(ConstantTorqueRolling::evaluate(g, p, NormalOut{fn, 1e3}, h, 0.0, 1e-6).on_i.norm(), 0.0);
}

TEST(EpsdRolling, SpringLoadsToCapOpposingRollingThenFollowsElasticLineBack) {
    // M -= k_r w_r dt, k_r = 2.25 Sn mu_r^2 R*^2, |M| <= mu_r R* Fn (Ai et al. 2011).
    const double mu_r = 0.1, fn = 0.05, sn = 3e3, dt = 1e-6;
    const auto p = EpsdRolling::mix(pair_input(k_soil, k_soil, 0.5, 0.5, mu_r));
    EpsdRolling::History h;
    const double w = 40.0;
    ContactGeometry g = spinning_geometry(Vec3::Zero(), Vec3::Zero());
    const Vec3 e = g.n.unitOrthogonal();
    const double k_r = 2.25 * sn * mu_r * mu_r * g.r_eff * g.r_eff;
    const double m_cap = mu_r * g.r_eff * fn;
    double m_ref = 0.0;  // component of M along e
    const int n_load = static_cast<int>(2.0 * m_cap / (k_r * w * dt));
    int capped = 0;
    for (int s = 0; s < 3 * n_load; ++s) {
        const double ws = s < n_load ? w : -w;
        g.omega_rel = ws * e + 7.0 * g.n;  // plus a twist, which must not matter
        const RollingTorque t = EpsdRolling::evaluate(g, p, NormalOut{fn, sn}, h, fn, dt);
        m_ref = std::clamp(m_ref - k_r * ws * dt, -m_cap, m_cap);
        capped += std::abs(m_ref) == m_cap;
        ASSERT_NEAR(t.on_i.dot(e), m_ref, 1e-10 * m_cap) << s;
        ASSERT_LE(t.on_i.norm(), m_cap * (1.0 + 1e-14));
        ASSERT_LT((t.on_i + t.on_j).norm(), 1e-30);
        ASSERT_NEAR(t.on_i.dot(g.n), 0.0, 1e-15 * m_cap);
        if (m_ref * ws < 0.0 && std::abs(m_ref) > 0.1 * m_cap) {
            ASSERT_LT(t.on_i.dot(g.omega_rel), 0.0);
        }
    }
    EXPECT_GT(capped, n_load / 2);
}

// ---------------------------------------------------------------- composed law
TEST(ContactLaw, ComposesPartsInLammpsOrder) {
    using Law = ContactLaw<HertzNormal, MindlinTangential, EpsdRolling>;
    const PairInput in = pair_input(k_soil, k_rock, 0.5, 0.4, 0.05);
    const auto p = Law::mix(in);
    const ContactGeometry g = [&] {
        const double ri = 2e-3, rj = 1.5e-3, delta = 2e-5, dist = ri + rj - delta;
        const Vec3 n = Vec3(0.3, -0.4, 1.0).normalized();
        return pair_geometry(dist * n, dist, ri, rj, 6e-5, 2.5e-5, Vec3(0.01, 0.02, -0.05), Vec3(-0.01, 0, 0),
                             Vec3(3, -2, 1), Vec3(-1, 0, 4));
    }();
    Law::History h{};
    MindlinTangential::History ht{};
    EpsdRolling::History hr{};
    const double dt = 1e-6;
    for (int s = 0; s < 5; ++s) {
        const ContactForce c = Law::evaluate(g, p, h, dt);
        const NormalOut nf = HertzNormal::evaluate(g, p.normal);
        const double fn = nf.force - RestitutionDamping::coefficient(p.damping, nf.stiffness, g.m_eff) * g.vn;
        const Vec3 ft = MindlinTangential::evaluate(g, p.tangential, p.damping, ht, std::max(fn, 0.0), dt);
        const RollingTorque rt = EpsdRolling::evaluate(g, p.rolling, nf, hr, std::max(fn, 0.0), dt);
        EXPECT_DOUBLE_EQ(c.fn, fn);
        EXPECT_LT((c.f - (fn * g.n + ft)).norm(), 1e-15 * c.f.norm());
        EXPECT_LT((c.torque_i - (-g.lever_i * g.n.cross(ft) + rt.on_i)).norm(), 1e-15 * c.torque_i.norm());
        EXPECT_LT((c.torque_j - (-g.lever_j * g.n.cross(ft) + rt.on_j)).norm(), 1e-15 * c.torque_j.norm());
        EXPECT_EQ(h.tangential.spring, ht.spring);
        EXPECT_EQ(h.rolling.spring, hr.spring);
    }
    // pulling contact (damping exceeds the elastic force while separating):
    // no friction capacity, no rolling resistance
    ContactGeometry sep = g;
    sep.vn = 50.0;
    Law::History h2{};
    const ContactForce c2 = Law::evaluate(sep, p, h2, dt);
    EXPECT_LT(c2.fn, 0.0);
    EXPECT_LT((c2.f - c2.fn * sep.n).norm(), 1e-15 * std::abs(c2.fn));  // no tangential force
    EXPECT_EQ(h2.rolling.spring.norm(), 0.0);
}

}  // namespace
}  // namespace shearlab
