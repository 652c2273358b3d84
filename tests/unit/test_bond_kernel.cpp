// Unit tests of the parallel-bond kernel (bond/parallel_bond.hpp) driven with
// prescribed kinematics: centres move by dt v per step exactly as velocity
// Verlet moves them, and the kernel sees the end-of-step separation.
#include <gtest/gtest.h>

#include <cmath>

#include "bond/parallel_bond.hpp"

namespace shearlab {
namespace {

constexpr double k_r = 1e-3;     // particle radius, m
constexpr double k_rb = 0.5e-3;  // bond radius, m
constexpr double k_dt = 1e-7;    // s

BondParams params() {
    BondParams p;
    p.radius = k_rb;
    p.normal_stiffness = 2e12;  // N/m^3
    p.shear_stiffness = 8e11;   // N/m^3
    p.normal_strength = 5e6;    // Pa
    p.shear_strength = 4e6;     // Pa
    return p;
}

// Two bodies with prescribed motion.
struct Pair {
    Vec3 xi{2 * k_r, 0, 0}, xj{0, 0, 0};
    Vec3 vi = Vec3::Zero(), vj = Vec3::Zero(), wi = Vec3::Zero(), wj = Vec3::Zero();
    double ri = k_r, rj = k_r;
    BondState s;
    BondParams p = params();
    BondSection sec = bond_section(k_rb);
    BondResult last;
    Pair() { s = ParallelBond::initial(xi - xj); }
    void step(double dt = k_dt) {
        xi += dt * vi;
        xj += dt * vj;
        BondInput in{xi - xj, ri, rj, vi, vj, wi, wj};
        last = ParallelBond::evaluate(p, sec, s, in, dt);
    }
};

TEST(BondKernel, SectionFormulas) {
    const BondSection s = bond_section(2.0);
    EXPECT_DOUBLE_EQ(s.area, k_pi * 4.0);      // pi R^2
    EXPECT_DOUBLE_EQ(s.polar, 0.5 * k_pi * 16.0);  // 1/2 pi R^4
    BondParams p;
    p.radius_scale = 0.8;
    EXPECT_DOUBLE_EQ(p.bond_radius(1.0, 0.5), 0.4);
    p.radius_scale = 0.0;
    p.radius = 0.3;
    EXPECT_DOUBLE_EQ(p.bond_radius(1.0, 0.5), 0.3);
}

// Pulling apart: Fn = -Sn A delta (tension negative), the force on i points to j.
TEST(BondKernel, AxialForceIsSnADelta) {
    Pair c;
    c.vi = Vec3(0.01, 0, 0);
    for (int k = 1; k <= 200; ++k) c.step();
    const double delta = 200 * k_dt * 0.01;
    const double expect = c.p.normal_stiffness * c.sec.area * delta;
    // only round-off: 200 increments of one size
    EXPECT_NEAR(c.s.fn, -expect, 1e-12 * expect);
    EXPECT_NEAR(c.last.force_i.x(), -expect, 1e-12 * expect);
    EXPECT_LT(c.s.ft.norm() + c.last.torque_i.norm() + c.last.torque_j.norm(), 1e-12 * expect);
    // compression: pushing together gives Fn > 0
    Pair d;
    d.vi = Vec3(-0.01, 0, 0);
    for (int k = 1; k <= 200; ++k) d.step();
    EXPECT_NEAR(d.s.fn, expect, 1e-12 * expect);
    EXPECT_NEAR(ParallelBond::elastic_energy(d.s, d.p, d.sec), 0.5 * expect * delta, 1e-11 * expect * delta);
}

// Sliding i sideways: |Ft| = St A delta. The axis turns by phi = delta/d, so the
// exact answer differs by O(phi^2) = 2.5e-7 here; tolerance 1e-6.
TEST(BondKernel, ShearForceIsStADelta) {
    Pair c;
    c.vi = Vec3(0, 0.005, 0);
    for (int k = 1; k <= 1000; ++k) c.step();
    const double delta = 1000 * k_dt * 0.005;
    const double expect = c.p.shear_stiffness * c.sec.area * delta;
    EXPECT_NEAR(c.s.ft.norm(), expect, 1e-6 * expect);
    EXPECT_LT(c.last.force_i.y(), 0.0);  // opposes the motion of i
    // the shear force at the bond point turns both particles the same way: l_i = l_j = R
    EXPECT_NEAR(c.last.torque_i.z(), c.last.torque_j.z(), 1e-6 * expect * k_r);
    EXPECT_NEAR(std::abs(c.last.torque_i.z()), expect * k_r, 1e-6 * expect * k_r);
}

TEST(BondKernel, TwistingMomentIsStJTheta) {
    Pair c;
    c.wi = Vec3(3.0, 0, 0);  // about the axis
    for (int k = 1; k <= 500; ++k) c.step();
    const double theta = 500 * k_dt * 3.0;
    const double expect = c.p.shear_stiffness * c.sec.polar * theta;
    EXPECT_NEAR(c.s.mn, -expect, 1e-12 * expect);
    EXPECT_NEAR(c.last.torque_i.x(), -expect, 1e-12 * expect);
    EXPECT_NEAR(c.last.torque_j.x(), expect, 1e-12 * expect);
    EXPECT_LT(c.s.ft.norm() * k_r + c.s.mt.norm(), 1e-12 * expect);
}

// Bending without shear: opposite spins about z make the bond point of both
// particles move together (l_i = l_j), so only the relative rotation counts.
TEST(BondKernel, BendingMomentIsSnHalfJTheta) {
    Pair c;
    c.wi = Vec3(0, 0, 2.0);
    c.wj = Vec3(0, 0, -2.0);
    for (int k = 1; k <= 500; ++k) c.step();
    const double theta = 500 * k_dt * 4.0;
    const double expect = c.p.normal_stiffness * 0.5 * c.sec.polar * theta;
    EXPECT_NEAR(c.s.mt.z(), -expect, 1e-12 * expect);
    EXPECT_NEAR(c.s.mt.norm(), expect, 1e-12 * expect);
    EXPECT_LT(c.s.ft.norm() * k_r, 1e-12 * expect);
    // opposite finite rotations move the two bond points apart at second order
    // only (l theta^2 per step); bound: Sn A R theta^2 = 6e-5 N vs expect / R = 2e-2 N
    EXPECT_LT(std::abs(c.s.fn), c.p.normal_stiffness * c.sec.area * k_r * theta * theta);
}

TEST(BondKernel, BreakCriteria) {
    const BondParams p = params();
    const BondSection sec = bond_section(k_rb);
    BondState s;
    EXPECT_EQ(broken(s, p, sec), BondBreak::none);
    // tension only: sigma = -Fn/A
    s.fn = -p.normal_strength * sec.area * 0.999;
    EXPECT_EQ(broken(s, p, sec), BondBreak::none);
    s.fn = -p.normal_strength * sec.area * 1.001;
    EXPECT_EQ(broken(s, p, sec), BondBreak::tension);
    // half the strength in tension plus half in bending: 2|Mt| R/J = sigma_max/2
    s.fn = -0.5 * p.normal_strength * sec.area;
    s.mt = Vec3(0, 0.5 * 1.001 * p.normal_strength * sec.polar / (2 * k_rb), 0);
    EXPECT_EQ(broken(s, p, sec), BondBreak::tension);
    s.mt *= 0.998;
    EXPECT_EQ(broken(s, p, sec), BondBreak::none);
    // compression never breaks unless asked
    s = BondState{};
    s.fn = 10.0 * p.normal_strength * sec.area;
    EXPECT_EQ(broken(s, p, sec), BondBreak::none);
    BondParams pc = p;
    pc.compression_breaks = true;
    EXPECT_EQ(broken(s, pc, sec), BondBreak::compression);
    // shear from Ft and from twisting
    s = BondState{};
    s.ft = Vec3(0, 1.001 * p.shear_strength * sec.area, 0);
    EXPECT_EQ(broken(s, p, sec), BondBreak::shear);
    s = BondState{};
    s.mn = -1.001 * p.shear_strength * sec.polar / k_rb;
    EXPECT_EQ(broken(s, p, sec), BondBreak::shear);
    s.mn *= 0.998;
    EXPECT_EQ(broken(s, p, sec), BondBreak::none);
}

// Rotation matrix of a rotation vector (reference, independent of the kernel).
Eigen::Matrix3d rotation(const Vec3& th) {
    const double t = th.norm();
    if (t == 0.0) return Eigen::Matrix3d::Identity();
    return Eigen::AngleAxisd(t, th / t).toRotationMatrix();
}

// A loaded bond carried through a rigid motion (translation + rotation about a
// generic axis, 0.02 rad per step, 1.3 turns): the loads keep their values and
// turn with the body. Round-off only (1e-9 relative over 400 steps).
TEST(BondKernel, RigidRotationCarriesTheLoads) {
    Pair c;
    c.ri = 1.2e-3;  // unequal radii and a gap, to exercise the lever arms
    c.xi = Vec3(2.3e-3, 0.1e-3, -0.2e-3);
    c.s = ParallelBond::initial(c.xi - c.xj);
    // preload: stretch, shear, twist and bend
    c.vi = Vec3(0.003, 0.004, -0.002);
    c.wi = Vec3(1.5, -2.0, 0.7);
    c.wj = Vec3(-0.3, 0.9, 0.2);
    for (int k = 0; k < 300; ++k) c.step();
    const BondState s0 = c.s;
    ASSERT_GT(s0.ft.norm(), 0.0);
    ASSERT_GT(s0.mt.norm(), 0.0);
    // rigid motion about the point X0 with spin W and drift V
    const Vec3 W = Vec3(0.4, -0.7, 0.5).normalized() * 2e5;  // rad/s -> 0.02 rad per step
    const Vec3 V(0.3, -0.1, 0.2);
    const Vec3 X0(1e-3, 2e-3, -1e-3);
    const Vec3 ai = c.xi - X0, aj = c.xj - X0;
    const int n = 400;
    for (int k = 0; k < n; ++k) {
        const Eigen::Matrix3d R0 = rotation(W * (k * k_dt)), R1 = rotation(W * ((k + 1) * k_dt));
        // chord velocities: exactly the motion velocity Verlet would make
        c.vi = V + (R1 - R0) * ai / k_dt;
        c.vj = V + (R1 - R0) * aj / k_dt;
        c.wi = W;
        c.wj = W;
        c.step();
    }
    const Eigen::Matrix3d R = rotation(W * (n * k_dt));
    const double f = s0.ft.norm() + std::abs(s0.fn), m = s0.mt.norm() + std::abs(s0.mn);
    EXPECT_NEAR(c.s.fn, s0.fn, 1e-9 * f);
    EXPECT_NEAR(c.s.mn, s0.mn, 1e-9 * m);
    EXPECT_LT((c.s.ft - R * s0.ft).norm(), 1e-9 * f);
    EXPECT_LT((c.s.mt - R * s0.mt).norm(), 1e-9 * m);
    EXPECT_LT((c.s.axis - R * s0.axis).norm(), 1e-9);
}

// An unloaded bond under a long rigid motion stays unloaded (no drift).
TEST(BondKernel, RigidMotionCreatesNoLoad) {
    Pair c;
    const Vec3 W = Vec3(-0.2, 0.9, 0.4).normalized() * 1e4;  // 1e-3 rad per step
    const Vec3 V(-0.2, 0.5, 0.1);
    const Vec3 ai = c.xi, aj = c.xj - Vec3(0.5e-3, 0, 0);
    const Vec3 X0 = c.xj - aj;
    const int n = 20000;  // 3.2 turns
    for (int k = 0; k < n; ++k) {
        const Eigen::Matrix3d R0 = rotation(W * (k * k_dt)), R1 = rotation(W * ((k + 1) * k_dt));
        c.vi = V + (R1 - R0) * (ai - X0) / k_dt;
        c.vj = V + (R1 - R0) * aj / k_dt;
        c.wi = W;
        c.wj = W;
        c.step();
    }
    // scale: the load at the strength; round-off only
    const double f_scale = c.p.normal_strength * c.sec.area;
    const double m_scale = c.p.normal_strength * c.sec.polar / k_rb;
    EXPECT_LT(std::abs(c.s.fn), 1e-9 * f_scale);
    EXPECT_LT(c.s.ft.norm(), 1e-9 * f_scale);
    EXPECT_LT(std::abs(c.s.mn) + c.s.mt.norm(), 1e-9 * m_scale);
}

// Newton's third law and angular momentum: the bond's forces and torques sum
// to zero force and zero moment about any point.
TEST(BondKernel, ConservesMomentum) {
    Pair c;
    c.ri = 0.8e-3;
    c.xi = Vec3(1.85e-3, 0.05e-3, 0.0);
    c.s = ParallelBond::initial(c.xi - c.xj);
    c.vi = Vec3(0.002, -0.003, 0.004);
    c.wi = Vec3(1.0, 2.0, -1.0);
    c.wj = Vec3(-2.0, 0.5, 0.3);
    for (int k = 0; k < 300; ++k) c.step();
    const Vec3 fi = c.last.force_i;
    const Vec3 moment = c.xi.cross(fi) + c.last.torque_i + c.xj.cross(-fi) + c.last.torque_j;
    EXPECT_LT(moment.norm(), 1e-12 * fi.norm() * c.xi.norm() + 1e-18);
}

// The kernel's rotations (parallel_bond_kernel): the minimal rotation taking
// a onto b, and the finite rotation by th on both sides of the series limit.
TEST(BondKernel, RotationHelpers) {
    const Vec3 a = Vec3(1, 2, 3).normalized(), b = Vec3(-1, 0.5, 2).normalized();
    const BondV3 w = bcross(to_bv(a), to_bv(b));
    const double cf = 1.0 / (1.0 + a.dot(b));
    EXPECT_LT((to_vec(rotate_between_k(to_bv(a), w, cf, true)) - b).norm(), 1e-15);
    const Vec3 v(0.3, -0.2, 0.9);
    EXPECT_NEAR(to_vec(rotate_between_k(to_bv(v), w, cf, true)).norm(), v.norm(), 1e-15);
    EXPECT_EQ(to_vec(rotate_between_k(to_bv(v), w, cf, false)), v);  // an axis flip leaves v unchanged
    for (double t : {1e-5, 1e-3 * 0.999, 1e-3 * 1.001, 0.3, 2.5}) {
        const Vec3 th = Vec3(0.2, -0.5, 0.8).normalized() * t;
        const Vec3 ref = rotation(th) * v;
        double ca, cb;
        rotation_coefficients<true>(th.squaredNorm(), ca, cb);
        const Vec3 got = v + to_vec(rotation_delta(to_bv(th), ca, cb, to_bv(v)));
        EXPECT_LT((got - ref).norm(), 2e-16 * 4) << t;
    }
}

}  // namespace
}  // namespace shearlab
