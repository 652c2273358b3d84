// Parallel bond (Potyondy & Cundall 2004, "A bonded-particle model for rock",
// IJRMMS 41, sec. 2.2; METHOD.md "Parallel bond"): a cemented disc of radius
// R_B between two sphere centres that acts in parallel with the contact law.
//
//   A = pi R_B^2        J = 1/2 pi R_B^4        (I = J/2 = pi R_B^4 / 4)
//
// Incremental update per step (PC2004 sec. 2.2, METHOD.md), from the relative
// velocities v (at the bond point) and omega of particle i relative to j, split
// along and across the bond axis n:
//
//   dFn = -Sn A vn dt        dFt = -St A vt dt
//   dMn = -St J wn dt        dMt = -Sn (J/2) wt dt
//
// Sn, St: bond stiffness per unit area, N/m^3 ("Pa/m").
//
// Break test (PC2004 sec. 2.2; METHOD.md), checked after every update:
//
//   sigma = -Fn/A + 2 |Mt| R_B / J  > sigma_max   -> "tension"
//   tau   = |Ft|/A +  |Mn| R_B / J  > tau_max     -> "shear"
//   (optional) sigma_c = Fn/A + 2 |Mt| R_B / J > sigma_max -> "compression"
//
// SIGN CONVENTION (published codes differ, so it is stated here once):
//   n points from j to i (as in contact/contact_geometry.hpp). All loads are
//   those the bond exerts ON PARTICLE i; j receives the opposite force and
//   moment. Fn > 0 is COMPRESSION (it pushes i away from j, like a contact's
//   repulsive fn > 0), Fn < 0 is TENSION. vn = v_rel . n > 0 while the pair
//   separates, so dFn = -Sn A vn dt < 0 builds tension, and -Fn/A is the tensile
//   stress. This is the convention of PC2004 (compression positive, hence the
//   minus sign in its strength test) and of METHOD.md, whose formulas are used verbatim; it
//   also matches the contact law's sign of fn, so a bond in compression and a
//   Hertz contact add with the same sign. Codes that store the bond as a stretched
//   spring (LAMMPS BPM, several LIGGGHTS bond add-ons) take tension positive and
//   write sigma = +Fn/A + ...; the two agree after flipping the sign of Fn.
//   Ft, Mn, Mt likewise act on i (Ft opposes the tangential motion of i relative
//   to j, Mt and Mn oppose the relative rotation w_i - w_j).
//
// Objectivity and the exact form of the increments. v dt and w dt above are
// evaluated as finite rotations, so that a rigid motion of the pair produces no
// load to round-off, however large w dt is:
//  * the stored Ft and Mt (normal to the axis) are carried with the bond: first
//    turned by the finite rotation R(wbar dt) of the mean spin wbar = (w_i + w_j)/2
//    (the rigid part of the pair's rotation, including its spin about the axis
//    that the axis alone cannot see; PC2004 sec. 2.2), then by the minimal
//    rotation taking the so-rotated old axis onto the new one (Rodrigues);
//  * the relative displacement of the bond point over the step is
//      du = dt (v_i - v_j) - (R(w_i dt) - I) l_i n_old - (R(w_j dt) - I) l_j n_old
//    (lever arms of the old configuration). Velocity Verlet moves the centres by
//    exactly dt v, so a rigid rotation R gives du = (R - I) d_old - (R - I) d_old = 0;
//    to first order du = v_rel dt at the bond point, as in METHOD.md;
//  * du and the relative rotation (w_i - w_j) dt are split with the mid-step
//    axis n_mid = (n_old + n_new)/|n_old + n_new|; dFn = -Sn A du.n_mid etc.
// The bond point lies on the line of centres, in the middle of the gap: lever
// arms l_i = (d + r_i - r_j)/2, l_j = (d - r_i + r_j)/2, l_i + l_j = d, so the
// bond's forces and moments conserve angular momentum exactly (the same point
// contact_geometry.hpp uses for overlapping spheres).
//
// A bond that breaks applies no load in that step and never again; its stored
// elastic energy is dropped (dissipated), so breaking can only remove energy.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>

#include "core/vec.hpp"

namespace shearlab {

// Parameters per material pair, as the user gives them (SI units).
struct BondParams {
    double radius = 0.0;           // R_B, m; used when radius_scale == 0
    double radius_scale = 0.0;     // if > 0: R_B = radius_scale * min(r_i, r_j), -
    double normal_stiffness = 0.0; // Sn, N/m^3
    double shear_stiffness = 0.0;  // St, N/m^3
    double normal_strength = 0.0;  // sigma_max, Pa
    double shear_strength = 0.0;   // tau_max, Pa
    bool compression_breaks = false;

    [[nodiscard]] double bond_radius(double r_i, double r_j) const {
        return radius_scale > 0.0 ? radius_scale * std::min(r_i, r_j) : radius;
    }
};

// Geometry of the bond cross-section.
struct BondSection {
    double radius = 0.0;  // R_B, m
    double area = 0.0;    // A = pi R_B^2, m^2
    double polar = 0.0;   // J = 1/2 pi R_B^4, m^4
};

[[nodiscard]] inline BondSection bond_section(double r_b) {
    const double r2 = r_b * r_b;
    return {r_b, k_pi * r2, 0.5 * k_pi * r2 * r2};
}

// The loads carried by one bond (on particle i; see the sign convention above).
struct BondState {
    double fn = 0.0;               // normal force, N (> 0 compression, < 0 tension)
    Vec3 ft = Vec3::Zero();        // shear force, N, normal to `axis`
    double mn = 0.0;               // twisting moment about `axis`, N m
    Vec3 mt = Vec3::Zero();        // bending moment, N m, normal to `axis`
    Vec3 axis = Vec3::UnitZ();     // unit n from j to i at the last update
    double length = 0.0;           // centre distance at the last update, m
};

// Kinematics of the pair at the current (end of drift) positions. dx is the
// minimum-image separation x_i - x_j; velocities are the half-step velocities
// velocity Verlet uses for the force evaluation.
struct BondInput {
    Vec3 dx = Vec3::Zero();
    double r_i = 0.0;
    double r_j = 0.0;
    Vec3 v_i = Vec3::Zero();
    Vec3 v_j = Vec3::Zero();
    Vec3 w_i = Vec3::Zero();
    Vec3 w_j = Vec3::Zero();
};

// Force on i (j receives -force_i) and the torques on i and j about their centres.
struct BondResult {
    Vec3 force_i = Vec3::Zero();
    Vec3 torque_i = Vec3::Zero();
    Vec3 torque_j = Vec3::Zero();
};

enum class BondBreak : std::uint8_t { none = 0, tension = 1, shear = 2, compression = 3 };

[[nodiscard]] inline const char* bond_break_name(BondBreak b) {
    switch (b) {
        case BondBreak::tension: return "tension";
        case BondBreak::shear: return "shear";
        case BondBreak::compression: return "compression";
        case BondBreak::none: break;
    }
    return "none";
}

// Peak stresses in the bond disc (PC2004 sec. 2.2), Pa.
struct BondStress {
    double tensile = 0.0;      // sigma   = -Fn/A + 2 |Mt| R_B / J
    double shear = 0.0;        // tau     =  |Ft|/A + |Mn| R_B / J
    double compressive = 0.0;  // sigma_c =  Fn/A + 2 |Mt| R_B / J
};

// The break test. When both criteria are exceeded the larger ratio to its
// strength names the mode (ties go to tension).
[[nodiscard]] inline BondBreak broken(const BondStress& st, const BondParams& p) {
    const double rt = st.tensile / p.normal_strength;
    const double rs = st.shear / p.shear_strength;
    const double rc = p.compression_breaks ? st.compressive / p.normal_strength : 0.0;
    if (rt <= 1.0 && rs <= 1.0 && rc <= 1.0) return BondBreak::none;
    if (rt >= rs && rt >= rc) return BondBreak::tension;
    return rs >= rc ? BondBreak::shear : BondBreak::compression;
}

// ---------------------------------------------------------------------------
// The update of one bond on plain doubles: the arithmetic of
// ParallelBond::evaluate written once, with selects where it would branch, so
// that the batched evaluator (bond/bond_lanes.hpp) runs it across bonds in one
// vector loop and the scalar interface calls the same lines (as the contact
// kernels of contact/batch_laws.hpp). The one branch a vector loop cannot take
// is the trigonometry of a finite rotation above |th| = 1e-3 rad per step:
// `Exact` = false takes the Taylor series for every rotation and returns the
// largest |th|^2 seen, and the batch re-evaluates such a bond (a spin above
// 1e-3 / dt, 200 rad/s at dt = 5e-6 s) with `Exact` = true; below the limit
// both give the same bits.

// Rodrigues coefficients a = sin t / t, b = (1 - cos t) / t^2 of a rotation
// by t, t2 = t^2 (see FiniteRotation).
inline constexpr double k_rotation_series_limit = 1e-6;  // t^2, rad^2
template <bool Exact>
[[gnu::always_inline]] inline void rotation_coefficients(double t2, double& a, double& b) {
    if (!Exact || t2 < k_rotation_series_limit) {
        a = 1.0 - t2 * (1.0 / 6.0) * (1.0 - t2 * (1.0 / 20.0));
        b = 0.5 - t2 * (1.0 / 24.0) * (1.0 - t2 * (1.0 / 30.0));
    } else {
        const double t = std::sqrt(t2);
        a = std::sin(t) / t;
        b = (1.0 - std::cos(t)) / t2;
    }
}

// Three-vectors as plain doubles (the evaluation order of Eigen's fixed-size
// expressions: x0 y0 + (x1 y1 + x2 y2) for a dot product).
struct BondV3 {
    double x, y, z;
};
[[gnu::always_inline]] inline double bdot(const BondV3& a, const BondV3& b) {
    return a.x * b.x + a.y * b.y + a.z * b.z;
}
[[gnu::always_inline]] inline BondV3 bcross(const BondV3& a, const BondV3& b) {
    return {a.y * b.z - a.z * b.y, a.z * b.x - a.x * b.z, a.x * b.y - a.y * b.x};
}
[[gnu::always_inline]] inline BondV3 badd(const BondV3& a, const BondV3& b) { return {a.x + b.x, a.y + b.y, a.z + b.z}; }
[[gnu::always_inline]] inline BondV3 bsub(const BondV3& a, const BondV3& b) { return {a.x - b.x, a.y - b.y, a.z - b.z}; }
[[gnu::always_inline]] inline BondV3 bscale(double s, const BondV3& a) { return {s * a.x, s * a.y, s * a.z}; }
[[gnu::always_inline]] inline BondV3 bselect(bool c, const BondV3& a, const BondV3& b) {
    return {c ? a.x : b.x, c ? a.y : b.y, c ? a.z : b.z};
}
// (R - I) v for the rotation vector th with coefficients a, b
[[gnu::always_inline]] inline BondV3 rotation_delta(const BondV3& th, double a, double b, const BondV3& v) {
    const BondV3 tv = bcross(th, v);
    const BondV3 ttv = bcross(th, tv);
    return {a * tv.x + b * ttv.x, a * tv.y + b * ttv.y, a * tv.z + b * ttv.z};
}
// rotate_between(v, from, to) given w = from x to and cf = 1 / (1 + from . to);
// `turn` false (the axis flipped) leaves v unchanged
[[gnu::always_inline]] inline BondV3 rotate_between_k(const BondV3& v, const BondV3& w, double cf, bool turn) {
    const BondV3 wv = bcross(w, v);
    const BondV3 wwv = bcross(w, wv);
    const BondV3 r{v.x + wv.x + wwv.x * cf, v.y + wv.y + wwv.y * cf, v.z + wv.z + wwv.z * cf};
    return bselect(turn, r, v);
}

// Lever arms from the centres to the bond point (the middle of the gap) at
// centre distance `dist`.
[[gnu::always_inline]] inline void bond_lever_arms(double dist, double r_i, double r_j, double& l_i, double& l_j) {
    l_i = 0.5 * (dist + r_i - r_j);
    l_j = 0.5 * (dist - r_i + r_j);
}

// One bond's input, state and output as plain doubles.
struct BondKin {
    BondV3 dx;          // x_i - x_j, m
    double r_i, r_j;    // m
    BondV3 v_i, v_j;    // m/s
    BondV3 w_i, w_j;    // rad/s
};
struct BondLoadState {
    double fn;          // N
    BondV3 ft;          // N
    double mn;          // N m
    BondV3 mt;          // N m
    BondV3 axis;        // unit, j to i
    double length;      // m
};
struct BondSprings {
    double k_n, k_t, k_tw, k_b;  // N/m, N/m, N m/rad, N m/rad
};
struct BondLoads {
    BondV3 force_i, torque_i, torque_j;  // N, N m, N m
};

// The update of the header block; returns the largest squared rotation angle
// per step of the three finite rotations (rad^2).
template <bool Exact>
[[gnu::always_inline]] inline double parallel_bond_kernel(const BondSprings& k, const BondKin& in, double dt,
                                                          BondLoadState& s, BondLoads& out) {
    const double dist = std::sqrt(bdot(in.dx, in.dx));
    const BondV3 n_old = s.axis;
    const bool has_dist = dist > 0.0;
    const double inv_dist = 1.0 / (has_dist ? dist : 1.0);
    const BondV3 n_new = bselect(has_dist, bscale(inv_dist, in.dx), n_old);
    const BondV3 m_sum = badd(n_old, n_new);
    const double mid_len = std::sqrt(bdot(m_sum, m_sum));
    const bool has_mid = mid_len > 0.0;
    const double inv_mid = 1.0 / (has_mid ? mid_len : 1.0);
    const BondV3 n_mid = bselect(has_mid, bscale(inv_mid, m_sum), n_new);

    // carry the stored shear force and bending moment with the bond
    const double hdt = 0.5 * dt;
    const BondV3 th_m = bscale(hdt, badd(in.w_i, in.w_j));
    const double t2_m = bdot(th_m, th_m);
    double a_m, b_m;
    rotation_coefficients<Exact>(t2_m, a_m, b_m);
    const BondV3 n_rot = badd(n_old, rotation_delta(th_m, a_m, b_m, n_old));
    const double c = bdot(n_rot, n_new);
    const bool turn = c > -1.0 + 1e-12;
    const BondV3 w = bcross(n_rot, n_new);
    const double cf = 1.0 / (1.0 + (turn ? c : 0.0));
    BondV3 ft = rotate_between_k(badd(s.ft, rotation_delta(th_m, a_m, b_m, s.ft)), w, cf, turn);
    BondV3 mt = rotate_between_k(badd(s.mt, rotation_delta(th_m, a_m, b_m, s.mt)), w, cf, turn);

    // relative displacement of i with respect to j at the bond point
    double l_i, l_j;
    bond_lever_arms(s.length, in.r_i, in.r_j, l_i, l_j);
    const BondV3 th_i = bscale(dt, in.w_i), th_j = bscale(dt, in.w_j);
    const double t2_i = bdot(th_i, th_i), t2_j = bdot(th_j, th_j);
    double a_i, b_i, a_j, b_j;
    rotation_coefficients<Exact>(t2_i, a_i, b_i);
    rotation_coefficients<Exact>(t2_j, a_j, b_j);
    const BondV3 du = bsub(bsub(bscale(dt, bsub(in.v_i, in.v_j)), rotation_delta(th_i, a_i, b_i, bscale(l_i, n_old))),
                           rotation_delta(th_j, a_j, b_j, bscale(l_j, n_old)));
    const double du_n = bdot(du, n_mid);
    const BondV3 du_t = bsub(du, bscale(du_n, n_mid));
    const BondV3 dth = bscale(dt, bsub(in.w_i, in.w_j));
    const double dth_n = bdot(dth, n_mid);
    const BondV3 dth_t = bsub(dth, bscale(dth_n, n_mid));

    s.fn -= k.k_n * du_n;
    ft = bsub(ft, bscale(k.k_t, du_t));
    s.mn -= k.k_tw * dth_n;
    mt = bsub(mt, bscale(k.k_b, dth_t));
    // the increments lie normal to n_mid; keep the stored vectors exactly in the new plane
    ft = bsub(ft, bscale(bdot(ft, n_new), n_new));
    mt = bsub(mt, bscale(bdot(mt, n_new), n_new));
    s.ft = ft;
    s.mt = mt;
    s.axis = n_new;
    s.length = dist;

    // the loads of the new state; the shear force acts at the bond point:
    // (c - x_i) = -l_i n, (c - x_j) = +l_j n
    bond_lever_arms(dist, in.r_i, in.r_j, l_i, l_j);
    const BondV3& n = n_new;
    out.force_i = badd(bscale(s.fn, n), ft);
    const BondV3 m = badd(bscale(s.mn, n), mt);
    const BondV3 nxft = bcross(n, ft);
    out.torque_i = badd(bscale(-l_i, nxft), m);
    out.torque_j = bsub(bscale(-l_j, nxft), m);
    return std::max(t2_m, std::max(t2_i, t2_j));
}

// The peak stresses of BondStress on plain doubles (Pa), with 1/A and R_B/J
// of the section.
[[gnu::always_inline]] inline void bond_stress_kernel(const BondLoadState& s, double radius, double area, double polar,
                                                      double& tensile, double& shear, double& compressive) {
    const double inv_area = 1.0 / area;
    const double r_over_j = radius / polar;
    // fused multiply-adds written out: left to the compiler, the contraction
    // of a shared product can differ between the scalar and the vector code
    const double bend = 2.0 * std::sqrt(bdot(s.mt, s.mt)) * r_over_j;
    tensile = std::fma(-s.fn, inv_area, bend);
    shear = std::fma(std::sqrt(bdot(s.ft, s.ft)), inv_area, std::abs(s.mn) * r_over_j);
    compressive = std::fma(s.fn, inv_area, bend);
}

[[nodiscard]] inline BondV3 to_bv(const Vec3& v) { return {v.x(), v.y(), v.z()}; }
[[nodiscard]] inline Vec3 to_vec(const BondV3& v) { return {v.x, v.y, v.z}; }
[[nodiscard]] inline BondLoadState to_load_state(const BondState& s) {
    return {s.fn, to_bv(s.ft), s.mn, to_bv(s.mt), to_bv(s.axis), s.length};
}
inline void from_load_state(const BondLoadState& k, BondState& s) {
    s.fn = k.fn;
    s.ft = to_vec(k.ft);
    s.mn = k.mn;
    s.mt = to_vec(k.mt);
    s.axis = to_vec(k.axis);
    s.length = k.length;
}
// The stresses of a stored state (the arithmetic of the batched evaluator).
[[nodiscard]] inline BondStress bond_stress(const BondState& s, const BondSection& sec) {
    BondStress st;
    bond_stress_kernel(to_load_state(s), sec.radius, sec.area, sec.polar, st.tensile, st.shear, st.compressive);
    return st;
}
[[nodiscard]] inline BondBreak broken(const BondState& s, const BondParams& p, const BondSection& sec) {
    return broken(bond_stress(s, sec), p);
}
[[nodiscard]] inline BondSprings bond_springs(const BondParams& p, const BondSection& sec) {
    return {p.normal_stiffness * sec.area, p.shear_stiffness * sec.area, p.shear_stiffness * sec.polar,
            p.normal_stiffness * 0.5 * sec.polar};
}

struct ParallelBond {
    // State of a new bond: no load, axis along dx.
    [[nodiscard]] static BondState initial(const Vec3& dx) {
        BondState s;
        const double d = dx.norm();
        if (d > 0.0) s.axis = dx / d;
        s.length = d;
        return s;
    }

    // One incremental update (see the header). Updates `s` in place and returns
    // the loads it now applies. Pure in everything else.
    [[nodiscard]] static BondResult evaluate(const BondParams& p, const BondSection& sec, BondState& s,
                                             const BondInput& in, double dt) {
        const BondKin kin{to_bv(in.dx), in.r_i, in.r_j, to_bv(in.v_i), to_bv(in.v_j), to_bv(in.w_i), to_bv(in.w_j)};
        BondLoadState ks = to_load_state(s);
        BondLoads out;
        (void)parallel_bond_kernel<true>(bond_springs(p, sec), kin, dt, ks, out);
        from_load_state(ks, s);
        return {to_vec(out.force_i), to_vec(out.torque_i), to_vec(out.torque_j)};
    }

    // Elastic energy stored in the bond, J:
    //   Fn^2/(2 Sn A) + |Ft|^2/(2 St A) + Mn^2/(2 St J) + |Mt|^2/(2 Sn J/2)
    [[nodiscard]] static double elastic_energy(const BondState& s, const BondParams& p, const BondSection& sec) {
        const double k_n = p.normal_stiffness * sec.area;
        const double k_t = p.shear_stiffness * sec.area;
        const double k_tw = p.shear_stiffness * sec.polar;
        const double k_b = p.normal_stiffness * 0.5 * sec.polar;
        return 0.5 * (s.fn * s.fn / k_n + s.ft.squaredNorm() / k_t + s.mn * s.mn / k_tw + s.mt.squaredNorm() / k_b);
    }
};

}  // namespace shearlab
