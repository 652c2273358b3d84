// The batched bond evaluator (bond/bond_lanes.hpp) against the scalar
// ParallelBond::evaluate: the same bits for every bond, whatever its lane and
// however many bonds share its group, including bonds spun past the series
// limit of the finite rotations (the exact fallback).
#include "core/eigen_dense.hpp"

#include <gtest/gtest.h>

#include <cstring>
#include <random>
#include <vector>

#include "bond/bond_lanes.hpp"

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

}  // namespace
}  // namespace shearlab
