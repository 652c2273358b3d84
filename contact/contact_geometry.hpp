// Shared contact kinematics, computed once per contact and handed to every
// sub-model of a contact law (after LAMMPS granular_model.cpp).
//
// Conventions
//   n       unit normal pointing from j to i (the force on i is +fn n for fn > 0)
//   delta   overlap, > 0 in contact
//   v_rel   velocity of i relative to j at the contact point, including spin:
//           v_rel = (v_i + w_i x (-l_i n)) - (v_j + w_j x (l_j n))
//   vn      v_rel . n  (< 0 while approaching)
//   l_i,l_j lever arms, centre to contact point
// A wall is a body j with infinite radius and mass: R* = R_i, m* = m_i, and
// l_j = 0. Contact laws never learn whether j is a wall.
#pragma once

#include <cmath>

#include "core/vec.hpp"

namespace shearlab {

struct ContactGeometry {
    double delta = 0.0;
    Vec3 n = Vec3::UnitZ();
    double r_eff = 0.0;   // R*, m
    double m_eff = 0.0;   // m*, kg
    double lever_i = 0.0;
    double lever_j = 0.0;
    Vec3 v_rel = Vec3::Zero();
    double vn = 0.0;
    Vec3 vt = Vec3::Zero();
    Vec3 omega_rel = Vec3::Zero();  // w_i - w_j, rad/s
    double spin_n = 0.0;            // mean spin about n, (w_i + w_j)/2 . n (w_j = 0 for a wall), rad/s
};

// Result of a contact law for one contact: the force on i (j receives -f) and
// the torques on i and on j about their centres.
struct ContactForce {
    Vec3 f = Vec3::Zero();
    Vec3 torque_i = Vec3::Zero();
    Vec3 torque_j = Vec3::Zero();
    double fn = 0.0;  // scalar normal force (elastic + damping), N, > 0 repulsive
    double kn = 0.0;  // normal tangent stiffness, N/m (servo stiffness estimates)
};

// Geometry of two spheres with separation dx = x_i - x_j (minimum image) and
// distance dist = |dx| < r_i + r_j.
[[nodiscard]] inline ContactGeometry pair_geometry(const Vec3& dx, double dist, double r_i, double r_j,
                                                   double m_i, double m_j, const Vec3& v_i, const Vec3& v_j,
                                                   const Vec3& w_i, const Vec3& w_j) {
    ContactGeometry g;
    g.delta = r_i + r_j - dist;
    g.n = dx / dist;
    g.r_eff = r_i * r_j / (r_i + r_j);
    g.m_eff = m_i * m_j / (m_i + m_j);
    // contact point in the middle of the overlap lens
    g.lever_i = r_i - 0.5 * g.delta;
    g.lever_j = r_j - 0.5 * g.delta;
    g.v_rel = (v_i - g.lever_i * w_i.cross(g.n)) - (v_j + g.lever_j * w_j.cross(g.n));
    g.vn = g.v_rel.dot(g.n);
    g.vt = g.v_rel - g.vn * g.n;
    g.omega_rel = w_i - w_j;
    g.spin_n = 0.5 * (w_i + w_j).dot(g.n);
    return g;
}

// Geometry of a sphere touching a wall: `dist` is the distance from the centre
// to the closest wall point, `n` points from the wall to the centre, `v_wall`
// is the wall's velocity at that point.
[[nodiscard]] inline ContactGeometry wall_geometry(double dist, const Vec3& n, double r_i, double m_i,
                                                   const Vec3& v_i, const Vec3& w_i, const Vec3& v_wall) {
    ContactGeometry g;
    g.delta = r_i - dist;
    g.n = n;
    g.r_eff = r_i;
    g.m_eff = m_i;
    g.lever_i = r_i - 0.5 * g.delta;  // mid-lens, the r_j -> inf limit of pair_geometry (as LAMMPS)
    g.lever_j = 0.0;
    g.v_rel = (v_i - g.lever_i * w_i.cross(g.n)) - v_wall;
    g.vn = g.v_rel.dot(g.n);
    g.vt = g.v_rel - g.vn * g.n;
    g.omega_rel = w_i;
    g.spin_n = 0.5 * w_i.dot(g.n);  // the limit of a non-spinning sphere j
    return g;
}

// Keeps a history vector in the current tangent plane: projects out the normal
// component and restores the original length, so a contact whose normal turns
// carries its spring with it (cf. LAMMPS gk_rotate_rescale_vec; Luding 2008).
// `twist` (rad, the pair's mean spin about n times dt) also turns the vector
// about n, so a pair spinning rigidly about its normal keeps its spring fixed
// relative to the pair (Luding 2008, sec. 2.4); projection alone would leave it
// fixed in space.
inline void rotate_rescale_into_plane(Vec3& s, const Vec3& n, double twist = 0.0) {
    const double len2 = s.squaredNorm();
    if (len2 == 0.0) return;
    if (twist != 0.0) s += twist * n.cross(s);
    s -= s.dot(n) * n;
    const double new2 = s.squaredNorm();
    if (new2 > 0.0) s *= std::sqrt(len2 / new2);
}

}  // namespace shearlab
