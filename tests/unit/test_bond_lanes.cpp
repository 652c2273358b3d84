// The batched bond evaluator (bond/bond_lanes.hpp) against the scalar
// ParallelBond::evaluate: the same bits for every bond, whatever its lane and
// however many bonds share its group, including bonds spun past the series
// limit of the finite rotations (the exact fallback).
#include "core/eigen_dense.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cstring>
#include <random>
#include <vector>

#include "../physics/bond_rig.hpp"
#include "bond/bond_lanes.hpp"
#include "bond/bond_model.hpp"

namespace shearlab {
namespace {

struct Case {
    BondParams p;
    BondSection sec;
    BondState s;
    BondInput in;
};

// A loaded bond between spheres of 1.2-1.8 mm: axis near the separation,
// stored loads normal to it, velocities and spins of a shear test (`spin`
// rad/s; 300 rad/s at 5e-6 s is past the series limit).
Case random_case(std::mt19937_64& g, double spin) {
    std::uniform_real_distribution<double> u(-1.0, 1.0);
    const auto vec = [&](double s) { return Vec3(u(g) * s, u(g) * s, u(g) * s); };
    Case c;
    c.p.normal_stiffness = 1e7 * (1.5 + u(g));
    c.p.shear_stiffness = 1e7 * (1.5 + u(g));
    c.sec = bond_section(0.9e-3 * (1.2 + 0.5 * u(g)));
    c.in.r_i = 1.5e-3 + 0.3e-3 * u(g);
    c.in.r_j = 1.5e-3 + 0.3e-3 * u(g);
    c.in.dx = Vec3(c.in.r_i + c.in.r_j, 0, 0) + vec(3e-4);
    c.s = ParallelBond::initial(c.in.dx + vec(1e-6));
    c.s.fn = 0.05 * u(g);
    c.s.ft = vec(0.05);
    c.s.ft -= c.s.ft.dot(c.s.axis) * c.s.axis;
    c.s.mn = 1e-5 * u(g);
    c.s.mt = vec(1e-5);
    c.s.mt -= c.s.mt.dot(c.s.axis) * c.s.axis;
    c.in.v_i = vec(0.05);
    c.in.v_j = vec(0.05);
    c.in.w_i = vec(spin);
    c.in.w_j = vec(spin);
    return c;
}

bool same_bits(const Vec3& a, const Vec3& b) { return std::memcmp(a.data(), b.data(), 3 * sizeof(double)) == 0; }
bool same_bits(double a, double b) { return std::memcmp(&a, &b, sizeof(double)) == 0; }

// Every bond of `cases` through groups of `group` lanes, each against the scalar form.
int mismatches(const std::vector<Case>& cases, int group, double dt) {
    int bad = 0;
    BondBatch batch;
    std::size_t next = 0;
    while (next < cases.size()) {
        batch.clear();
        const std::size_t first = next;
        for (int l = 0; l < group && next < cases.size(); ++l, ++next) {
            const Case& c = cases[next];
            batch.push(static_cast<int>(next), c.in.dx, c.in.r_i, c.in.r_j, c.in.v_i, c.in.v_j, c.in.w_i, c.in.w_j,
                       bond_springs(c.p, c.sec), c.sec, c.s);
        }
        batch.evaluate(dt);
        for (int l = 0; l < batch.size(); ++l) {
            const Case& c = cases[first + static_cast<std::size_t>(l)];
            EXPECT_EQ(batch.bond(l), static_cast<int>(first) + l);
            BondState ref = c.s;
            const BondResult r = ParallelBond::evaluate(c.p, c.sec, ref, c.in, dt);
            const BondStress st = bond_stress(ref, c.sec);
            BondState got;
            batch.state(l, got);
            const BondResult rg = batch.result(l);
            const BondStress sg = batch.stress(l);
            const bool ok = same_bits(got.fn, ref.fn) && same_bits(got.ft, ref.ft) && same_bits(got.mn, ref.mn) &&
                            same_bits(got.mt, ref.mt) && same_bits(got.axis, ref.axis) &&
                            same_bits(got.length, ref.length) && same_bits(rg.force_i, r.force_i) &&
                            same_bits(rg.torque_i, r.torque_i) && same_bits(rg.torque_j, r.torque_j) &&
                            same_bits(sg.tensile, st.tensile) && same_bits(sg.shear, st.shear) &&
                            same_bits(sg.compressive, st.compressive);
            if (!ok) {
                ++bad;
                ADD_FAILURE() << "bond " << first + static_cast<std::size_t>(l) << ": fn " << (got.fn - ref.fn)
                              << " ft " << (got.ft - ref.ft).norm() << " mn " << (got.mn - ref.mn) << " mt "
                              << (got.mt - ref.mt).norm() << " axis " << (got.axis - ref.axis).norm() << " len "
                              << (got.length - ref.length) << " f " << (rg.force_i - r.force_i).norm() << " ti "
                              << (rg.torque_i - r.torque_i).norm() << " sig " << (sg.tensile - st.tensile)
                              << " tau " << (sg.shear - st.shear);
            }
        }
    }
    return bad;
}

TEST(BondLanes, SameBitsAsTheScalarBondInAnyLaneAndGroupSize) {
    std::mt19937_64 g(7);
    std::vector<Case> cases;
    for (int k = 0; k < 2000; ++k) cases.push_back(random_case(g, 20.0));
    for (int group : {1, 3, k_simd_lanes - 1, k_simd_lanes}) EXPECT_EQ(mismatches(cases, group, 5e-6), 0) << group;
}

// Spins of 300 rad/s at dt = 5e-6 s are 1.5e-3 rad a step: past the series
// limit (1e-3), so these lanes take the exact form; mixed with slow bonds in
// one group.
TEST(BondLanes, FastSpinningBondsTakeTheExactRotation) {
    std::mt19937_64 g(11);
    std::vector<Case> cases;
    int fast = 0;
    for (int k = 0; k < 400; ++k) {
        cases.push_back(random_case(g, k % 3 == 0 ? 600.0 : 20.0));
        const Case& c = cases.back();
        const double t2 = std::max({(2.5e-6 * (c.in.w_i + c.in.w_j)).squaredNorm(), (5e-6 * c.in.w_i).squaredNorm(),
                                    (5e-6 * c.in.w_j).squaredNorm()});
        if (t2 >= k_rotation_series_limit) ++fast;
    }
    ASSERT_GT(fast, 50);  // the fallback is exercised
    EXPECT_EQ(mismatches(cases, k_simd_lanes, 5e-6), 0);
}

// The series and the trigonometric coefficients agree at the limit: the
// series' truncation is below 1e-21 there (t^6/5040), so a differs by the
// rounding of sin t / t (a few ulp) and b by that of 1 - cos t, which loses
// ~10 digits to cancellation at t = 1e-3 (the series is the better value):
// switching form at the limit is no step in the physics.
TEST(BondLanes, SeriesMeetsTheExactCoefficientsAtTheLimit) {
    for (double t2 : {1e-7, 0.999e-6, 1e-6, 1.001e-6}) {
        double as, bs, ae, be;
        rotation_coefficients<false>(t2, as, bs);
        const double t = std::sqrt(t2);
        ae = std::sin(t) / t;
        be = (1.0 - std::cos(t)) / t2;
        EXPECT_NEAR(as, ae, 4.5e-16) << t2;  // 4 ulp of 1
        EXPECT_NEAR(bs, be, 1e-9 * be) << t2;  // ulp(1) / (t^2 / 2) = 2.2e-10 relative
    }
}

// The bond model's loads, step by step, against the scalar bond evaluated and
// summed by hand (ascending bond index per particle): a lattice of 216
// touching spheres, each moving and spinning at its own constant rate, its
// 540 bonds breaking one after another until almost all have broken; one
// sphere leaves the simulation half-way.
// Every force and torque must agree, on one thread and on two, to 1e-12 of
// the step's largest bond load: the reference is compiled in this file, where
// GCC may contract the scalar kernel's products into fused multiply-adds
// otherwise than in the library (the two then differ in the last bits; the
// lanes' own bits are checked above), and a load lost or summed twice is
// off by the whole load.
TEST(BondLanes, TheModelsLoadsAreTheScalarBondsThroughBreaks) {
    for (int threads : {1, 2}) {
        const bondtest::ThreadGuard guard(threads);
        Particles p;
        std::mt19937_64 g(5);
        std::uniform_real_distribution<double> u(-1.0, 1.0);
        const int n = 6;
        for (int a = 0; a < n; ++a)
            for (int b = 0; b < n; ++b)
                for (int c = 0; c < n; ++c) {
                    const auto k = static_cast<std::int64_t>(p.size());
                    p.add(k, 0, 1e-3, 2600.0, Vec3(2e-3 * a, 2e-3 * b, 2e-3 * c));
                    p.v.back() = Vec3(u(g), u(g), u(g)) * 2e-3;
                    p.omega.back() = Vec3(u(g), u(g), u(g)) * 2.0;
                }
        const BondTable table = bondtest::unit_bond_table();
        const BondParams& prm = table.at(0, 0);
        BondModel m(table, {1e-9, 1.0});
        m.set_serial(threads == 1);
        const Domain d;
        ASSERT_EQ(m.install(p, d, 0.0), 540u);
        const BondList start = m.bonds();
        const std::size_t nb = start.size();
        std::vector<BondState> ref = start.state;
        std::vector<std::uint8_t> intact(nb, 1);
        const double dt = 1e-5;
        std::size_t mismatched = 0;
        for (int step = 0; step < 120; ++step) {
            if (step == 60) p.active[100] = 0;
            for (std::size_t k = 0; k < p.size(); ++k) {
                p.f[k].setZero();
                p.torque[k].setZero();
            }
            m.add_forces(p, d, dt);
            // the reference: every intact bond between active spheres, then the sums
            std::vector<BondResult> res(nb);
            std::vector<std::uint8_t> summed(nb, 0);
            for (std::size_t b = 0; b < nb; ++b) {
                const auto i = static_cast<std::size_t>(start.i[b]), j = static_cast<std::size_t>(start.j[b]);
                if (!intact[b] || !p.active[i] || !p.active[j]) continue;
                const BondInput in{p.x[i] - p.x[j], p.radius[i], p.radius[j], p.v[i], p.v[j], p.omega[i],
                                   p.omega[j]};
                res[b] = ParallelBond::evaluate(prm, start.section[b], ref[b], in, dt);
                if (broken(ref[b], prm, start.section[b]) != BondBreak::none) {
                    intact[b] = 0;
                    continue;
                }
                summed[b] = 1;
            }
            double f_scale = 0.0, t_scale = 0.0;  // the largest bond load of the step
            for (std::size_t b = 0; b < nb; ++b) {
                f_scale = std::max(f_scale, res[b].force_i.norm());
                t_scale = std::max({t_scale, res[b].torque_i.norm(), res[b].torque_j.norm()});
            }
            for (std::size_t k = 0; k < p.size(); ++k) {
                Vec3 fs = Vec3::Zero(), ts = Vec3::Zero();
                for (std::size_t b = 0; b < nb; ++b) {
                    if (!summed[b]) continue;
                    if (static_cast<std::size_t>(start.i[b]) == k) {
                        fs += res[b].force_i;
                        ts += res[b].torque_i;
                    } else if (static_cast<std::size_t>(start.j[b]) == k) {
                        fs -= res[b].force_i;
                        ts += res[b].torque_j;
                    }
                }
                Vec3 f0 = Vec3::Zero(), t0 = Vec3::Zero();
                f0 += fs;
                t0 += ts;
                if (!((p.f[k] - f0).norm() <= 1e-12 * f_scale && (p.torque[k] - t0).norm() <= 1e-12 * t_scale))
                    ++mismatched;
            }
            for (std::size_t k = 0; k < p.size(); ++k) p.x[k] += dt * p.v[k];
            m.set_clock((step + 1) * dt);
        }
        EXPECT_EQ(mismatched, 0u) << threads << " threads";
        const std::size_t broke = m.counts().broken;
        EXPECT_EQ(broke, nb - static_cast<std::size_t>(std::count(intact.begin(), intact.end(), 1)));
        EXPECT_GT(broke, 9 * nb / 10) << "most bonds must break";
        EXPECT_LT(broke, nb) << "some bonds must stay intact";
        // the list's states are the reference's
        const BondList& end = m.bonds();
        std::size_t state_mismatched = 0;
        for (std::size_t b = 0; b < nb; ++b)
            if (intact[b] && !((end.state[b].ft - ref[b].ft).norm() <= 1e-12 * ref[b].ft.norm() &&
                               std::abs(end.state[b].fn - ref[b].fn) <= 1e-12 * std::abs(ref[b].fn)))
                ++state_mismatched;
        EXPECT_EQ(state_mismatched, 0u);
    }
}

}  // namespace
}  // namespace shearlab
