// A cantilever of bonded spheres (particle 0 clamped with Particles::fixed)
// under a tip force, a tip moment, an axial force and a torque, relaxed to its
// static state with a viscous drag, against beam theory for the chain.
//
// Beam theory for a chain of bonds. Bond k joins spheres k and k+1 (centre
// distance L_k, lever arms a_k = (L_k + r_k - r_k+1)/2 from sphere k and
// b_k = L_k - a_k from sphere k+1, bond point c_k = x_k + a_k). Each bond is a
// beam segment with EA = Sn A L, EI = Sn (J/2) L, GJ = St J L and a shear
// stiffness St A, i.e. spring constants k_n = Sn A, k_b = Sn J/2, k_tw = St J,
// k_t = St A that do not depend on L. The chain is statically determinate, so
// the internal loads follow from the tip load alone and the deformation is the
// sum over the segments (small displacements):
//   tip force F (transverse):  moment in bond k  M_k = F (x_N - c_k)
//       theta_k+1 = theta_k + M_k / k_b
//       y_k+1     = y_k + a_k theta_k + b_k theta_k+1 + F / k_t    (shear at the bond point)
//   tip moment M:  theta_N = N M / k_b, y_k+1 = y_k + a_k theta_k + b_k theta_k+1
//   axial force P: u_N = sum P / k_n            torque T: phi_N = sum T / k_tw
// For equal radii (N bonds of length h, L = N h) this is the Timoshenko
// cantilever in closed form, checked too: extension P L/EA, twist T L/GJ, tip
// rotation F L^2/(2 EI) and M L/EI, tip deflection under a moment M L^2/(2 EI),
// all exact; under a tip force the rigid spheres integrate the (exact, nodal)
// slopes with the trapezoid rule, which shortens the continuum deflection by
// F L h^2/(12 EI):  y_N = F L^3/(3 EI) (1 - 1/(4 N^2)) + N F/(St A)
// (1 % below the continuum Timoshenko value for N = 5).
//
// Tolerance 1e-5 relative: the static answer is reached to better than 1e-6
// (dynamic relaxation, checked by a convergence assertion on the last 10 % of
// the run), and the loads are small (tip rotation <= 2.5e-4 rad) so that the
// geometric nonlinearity is O(theta^2) < 1e-7.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <vector>

#include "bond_rig.hpp"

namespace shearlab {
namespace {

using bondtest::Rig;

constexpr double k_sn = 2e12, k_st = 8e11;  // N/m^3
constexpr double k_gap = 2e-6;              // m between surfaces: no contact

enum class Load { tip_force, tip_moment, axial, torque };

struct Chain {
    std::vector<double> r;  // radii
    std::vector<double> x;  // centre positions along x
};

Chain make_chain(bool unequal, int n_spheres) {
    Chain c;
    for (int k = 0; k < n_spheres; ++k) c.r.push_back(unequal ? 1e-3 * (1.0 + 0.3 * ((k % 3) - 1)) : 1e-3);
    c.x.push_back(0.0);
    for (int k = 1; k < n_spheres; ++k) c.x.push_back(c.x.back() + c.r[k - 1] + c.r[k] + k_gap);
    return c;
}

struct Expected {
    double value = 0.0;      // deflection (m), rotation (rad), extension (m) or twist (rad)
    double continuum = 0.0;  // continuum beam formula (equal radii), same unit
    double rotation = 0.0;   // tip rotation for the bending cases, rad
};

Expected theory(const Chain& c, Load load, double q, double rb_scale) {
    const int N = static_cast<int>(c.r.size()) - 1;  // bonds
    double theta = 0.0, y = 0.0, sum = 0.0;
    for (int k = 0; k < N; ++k) {
        const double L = c.x[k + 1] - c.x[k];
        const double a = 0.5 * (L + c.r[k] - c.r[k + 1]), b = L - a;
        const BondSection s = bond_section(rb_scale * std::min(c.r[k], c.r[k + 1]));
        const double k_n = k_sn * s.area, k_t = k_st * s.area, k_b = k_sn * 0.5 * s.polar, k_tw = k_st * s.polar;
        switch (load) {
            case Load::tip_force: {
                const double m = q * (c.x[N] - (c.x[k] + a));
                const double th1 = theta + m / k_b;
                y += a * theta + b * th1 + q / k_t;
                theta = th1;
                break;
            }
            case Load::tip_moment: {
                const double th1 = theta + q / k_b;
                y += a * theta + b * th1;
                theta = th1;
                break;
            }
            case Load::axial: sum += q / k_n; break;
            case Load::torque: sum += q / k_tw; break;
        }
    }
    Expected e;
    const double Ltot = c.x[N];
    const BondSection s = bond_section(rb_scale * c.r[0]);
    const double Ls = c.x[1] - c.x[0];
    const double EI = k_sn * 0.5 * s.polar * Ls, EA = k_sn * s.area * Ls, GJ = k_st * s.polar * Ls;
    switch (load) {
        case Load::tip_force:
            e.value = y;
            e.rotation = theta;
            e.continuum = q * Ltot * Ltot * Ltot / (3 * EI) * (1.0 - 1.0 / (4.0 * N * N)) + N * q / (k_st * s.area);
            break;
        case Load::tip_moment:
            e.value = y;
            e.rotation = theta;
            e.continuum = q * Ltot * Ltot / (2 * EI);
            break;
        case Load::axial:
            e.value = sum;
            e.continuum = q * Ltot / EA;
            break;
        case Load::torque:
            e.value = sum;
            e.continuum = q * Ltot / GJ;
            break;
    }
    return e;
}

struct Measured {
    double value = 0.0;
    double rotation = 0.0;
    double change = 0.0;  // |value(end) - value(90 %)| / |value|: convergence of the relaxation
};

Measured relax(const Chain& c, Load load, double q, double rb_scale) {
    const double dt = 2e-7;
    BondParams p = bondtest::strong_params(0.0);
    p.radius = 0.0;
    p.radius_scale = rb_scale;
    p.shear_stiffness = k_st;
    Rig rig(p, dt, {2 * k_gap, 1.0});
    const int n = static_cast<int>(c.r.size());
    for (int k = 0; k < n; ++k) rig.add(c.r[k], Vec3(c.x[k], 0, 0), Vec3::Zero(), Vec3::Zero(), k == 0);
    // Lowest mode of the loaded direction from the chain's static stiffness
    // (theory() with a unit load) and the classical effective mass of a
    // uniform cantilever (0.24 of the mass for bending, 1/3 for axial and
    // torsion, about the same for the moment of inertia). A drag coefficient of
    // 1.2 w1 (60 % of critical for that mode) relaxes it fastest; the
    // higher modes decay at the rate drag/2 as well.
    double mass = 0.0, inertia = 0.0;
    for (int k = 1; k < n; ++k) {
        mass += rig.sim.particles.mass[static_cast<std::size_t>(k)];
        inertia += rig.sim.particles.inertia[static_cast<std::size_t>(k)];
    }
    double w1 = 0.0;
    switch (load) {
        case Load::tip_force:
        case Load::tip_moment: w1 = std::sqrt(1.0 / theory(c, Load::tip_force, 1.0, rb_scale).value / (0.24 * mass)); break;
        case Load::axial: w1 = std::sqrt(1.0 / theory(c, Load::axial, 1.0, rb_scale).value / (mass / 3.0)); break;
        case Load::torque: w1 = std::sqrt(1.0 / theory(c, Load::torque, 1.0, rb_scale).value / (inertia / 3.0)); break;
    }
    const double drag = 1.2 * w1;  // 1/s
    const auto tip = static_cast<std::size_t>(n - 1);
    rig.add_force([&, drag, tip, q, load](Particles& pp) {
        for (std::size_t k = 0; k < pp.size(); ++k) {
            pp.f[k] -= drag * pp.mass[k] * pp.v[k];
            pp.torque[k] -= drag * pp.inertia[k] * pp.omega[k];
        }
        switch (load) {
            case Load::tip_force: pp.f[tip].y() += q; break;
            case Load::tip_moment: pp.torque[tip].z() += q; break;
            case Load::axial: pp.f[tip].x() += q; break;
            case Load::torque: pp.torque[tip].x() += q; break;
        }
    });
    rig.start();
    const int steps = static_cast<int>(30.0 / w1 / dt);  // ~18 e-foldings of the slowest mode
    auto value = [&]() {
        const Particles& pp = rig.sim.particles;
        switch (load) {
            case Load::tip_force:
            case Load::tip_moment: return pp.x[tip].y();
            case Load::axial: return pp.x[tip].x() - c.x[tip];
            case Load::torque: {
                // rotation about x from the orientation quaternion
                const Quat qt = pp.orientation(tip);
                return 2.0 * std::atan2(qt.x(), qt.w());
            }
        }
        return 0.0;
    };
    rig.sim.run(static_cast<std::uint64_t>(0.9 * steps));
    const double v90 = value();
    rig.sim.run(static_cast<std::uint64_t>(steps - static_cast<int>(0.9 * steps)));
    Measured m;
    m.value = value();
    m.change = std::abs(m.value - v90) / std::abs(m.value);
    const Quat qt = rig.sim.particles.orientation(tip);
    m.rotation = 2.0 * std::atan2(qt.z(), qt.w());
    EXPECT_EQ(rig.bonds->counts().intact, static_cast<std::size_t>(n - 1));
    EXPECT_EQ(rig.sim.contacts(), 0u);
    return m;
}

void check(bool unequal, Load load, double q, const char* label) {
    const Chain c = make_chain(unequal, 6);
    const double rb_scale = 0.5;
    const Expected e = theory(c, load, q, rb_scale);
    const Measured m = relax(c, load, q, rb_scale);
    const double err = std::abs(m.value - e.value) / std::abs(e.value);
    std::printf("[bond] cantilever %-22s computed %.9e, chain theory %.9e, rel err %.2e; relaxation change %.1e\n",
                label, m.value, e.value, err, m.change);
    if (!unequal)
        std::printf("[bond] cantilever %-22s closed-form Timoshenko %.9e (chain theory differs by %.1e)\n", label,
                    e.continuum, std::abs(e.continuum - e.value) / std::abs(e.value));
    EXPECT_LT(m.change, 1e-6) << label;
    EXPECT_LT(err, 1e-5) << label;
    if (load == Load::tip_force || load == Load::tip_moment) {
        const double err_rot = std::abs(m.rotation - e.rotation) / std::abs(e.rotation);
        std::printf("[bond] cantilever %-22s tip rotation %.9e rad, theory %.9e, rel err %.2e\n", label, m.rotation,
                    e.rotation, err_rot);
        EXPECT_LT(err_rot, 1e-5) << label;
    }
    if (!unequal) {
        // closed-form Timoshenko beam of the chain (header)
        EXPECT_LT(std::abs(m.value - e.continuum) / std::abs(e.continuum), 1e-5) << label;
    }
}

TEST(BondCantilever, TipForceEqualRadii) { check(false, Load::tip_force, 5e-4, "tip force, equal"); }
TEST(BondCantilever, TipForceUnequalRadii) { check(true, Load::tip_force, 3e-4, "tip force, unequal"); }
TEST(BondCantilever, TipMomentEqualRadii) { check(false, Load::tip_moment, 1e-6, "tip moment, equal"); }
TEST(BondCantilever, TipMomentUnequalRadii) { check(true, Load::tip_moment, 1e-6, "tip moment, unequal"); }
TEST(BondCantilever, AxialForceEqualRadii) { check(false, Load::axial, 0.2, "axial, equal"); }
TEST(BondCantilever, AxialForceUnequalRadii) { check(true, Load::axial, 0.1, "axial, unequal"); }
TEST(BondCantilever, TorqueEqualRadii) { check(false, Load::torque, 1e-6, "torque, equal"); }
TEST(BondCantilever, TorqueUnequalRadii) { check(true, Load::torque, 1e-6, "torque, unequal"); }

}  // namespace
}  // namespace shearlab
