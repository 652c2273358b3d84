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
    double i_roll = 0.0;            // I_r, kg m^2: rolling_inertia (the EPSD dashpot)
};

// The equivalent moment of inertia of the relative rolling about the contact
// point (Ai et al. 2011, model C): 1/I_r = 1/(I_i + m_i r_i^2) + 1/(I_j + m_j r_j^2),
// with I = 2/5 m r^2 of a solid sphere, so I + m r^2 = 7/5 m r^2; a wall
// (infinite mass) leaves I_r = 7/5 m_i r_i^2.
[[nodiscard, gnu::always_inline]] inline double rolling_inertia(double m_i, double r_i, double m_j, double r_j) {
    const double a = m_i * r_i * r_i, b = m_j * r_j * r_j;
    return 1.4 * a * b / (a + b);
}
[[nodiscard, gnu::always_inline]] inline double rolling_inertia_wall(double m_i, double r_i) {
    return 1.4 * m_i * r_i * r_i;
}

// Result of a contact law for one contact: the force on i (j receives -f) and
// the torques on i and on j about their centres.
struct ContactForce {
    Vec3 f = Vec3::Zero();
    Vec3 torque_i = Vec3::Zero();
    Vec3 torque_j = Vec3::Zero();
    double fn = 0.0;  // scalar normal force (elastic + damping), N, > 0 repulsive
    double kn = 0.0;  // normal tangent stiffness, N/m (servo stiffness estimates)
};

// The kernels below work on one contact's plain doubles, with selects where
// the arithmetic would branch, so that the scalar geometry and sub-models
// (on a ContactGeometry's components) and the lane form (batch_laws.hpp, per
// lane inside one vector loop) evaluate the same expressions.

// The normal component v . n of v = (x, y, z), returned, and its part in the
// tangent plane, v - (v . n) n, in (tx, ty, tz) (n a unit vector).
[[gnu::always_inline]] inline double split_normal(double x, double y, double z, double nx, double ny, double nz,
                                                  double& tx, double& ty, double& tz) {
    const double dn = x * nx + y * ny + z * nz;
    tx = x - dn * nx;
    ty = y - dn * ny;
    tz = z - dn * nz;
    return dn;
}

// Relative motion at the contact point (the conventions at the top).
struct ContactMotion {
    double vx, vy, vz;  // v_rel, m/s
    double vn;          // v_rel . n
    double tx, ty, tz;  // vt = v_rel - vn n
    double spin_n;      // (w_i + w_j)/2 . n, rad/s
};
// n the unit normal, l_i and l_j the lever arms; a wall passes l_j = 0 and
// w_j = 0 with v_j its velocity at the contact point.
[[nodiscard, gnu::always_inline]] inline ContactMotion contact_motion(double nx, double ny, double nz, double l_i,
                                                                      double l_j, double vix, double viy, double viz,
                                                                      double vjx, double vjy, double vjz, double wix,
                                                                      double wiy, double wiz, double wjx, double wjy,
                                                                      double wjz) {
    ContactMotion m;
    // w x n of each body
    const double cix = wiy * nz - wiz * ny, ciy = wiz * nx - wix * nz, ciz = wix * ny - wiy * nx;
    const double cjx = wjy * nz - wjz * ny, cjy = wjz * nx - wjx * nz, cjz = wjx * ny - wjy * nx;
    m.vx = (vix - l_i * cix) - (vjx + l_j * cjx);
    m.vy = (viy - l_i * ciy) - (vjy + l_j * cjy);
    m.vz = (viz - l_i * ciz) - (vjz + l_j * cjz);
    m.vn = split_normal(m.vx, m.vy, m.vz, nx, ny, nz, m.tx, m.ty, m.tz);
    m.spin_n = 0.5 * ((wix + wjx) * nx + (wiy + wjy) * ny + (wiz + wjz) * nz);
    return m;
}

// Fills the velocities of g from its normal and lever arms.
inline void set_motion(ContactGeometry& g, const Vec3& v_i, const Vec3& v_j, const Vec3& w_i, const Vec3& w_j) {
    const ContactMotion m = contact_motion(g.n[0], g.n[1], g.n[2], g.lever_i, g.lever_j, v_i[0], v_i[1], v_i[2],
                                           v_j[0], v_j[1], v_j[2], w_i[0], w_i[1], w_i[2], w_j[0], w_j[1], w_j[2]);
    g.v_rel = Vec3(m.vx, m.vy, m.vz);
    g.vn = m.vn;
    g.vt = Vec3(m.tx, m.ty, m.tz);
    g.omega_rel = w_i - w_j;
    g.spin_n = m.spin_n;
}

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
    g.i_roll = rolling_inertia(m_i, r_i, m_j, r_j);
    set_motion(g, v_i, v_j, w_i, w_j);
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
    g.i_roll = rolling_inertia_wall(m_i, r_i);
    set_motion(g, v_i, v_wall, w_i, Vec3::Zero());  // the limit of a non-spinning sphere j
    return g;
}

// Keeps a history vector (x, y, z) in the current tangent plane: projects out
// the normal component and restores the original length, so a contact whose
// normal turns carries its spring with it (cf. LAMMPS gk_rotate_rescale_vec;
// Luding 2008). `twist` (rad, the pair's mean spin about n times dt) also
// turns the vector about n, so a pair spinning rigidly about its normal keeps
// its spring fixed relative to the pair (Luding 2008, sec. 2.4); projection
// alone would leave it fixed in space. A zero vector stays zero, and one that
// projects to zero is not rescaled.
[[gnu::always_inline]] inline void rotate_rescale(double& x, double& y, double& z, double nx, double ny, double nz,
                                                  double twist) {
    const double s0x = x, s0y = y, s0z = z;
    const double len2 = s0x * s0x + s0y * s0y + s0z * s0z;
    double xx = s0x + twist * (ny * s0z - nz * s0y);  // s + twist n x s
    double xy = s0y + twist * (nz * s0x - nx * s0z);
    double xz = s0z + twist * (nx * s0y - ny * s0x);
    split_normal(xx, xy, xz, nx, ny, nz, xx, xy, xz);
    const double new2 = xx * xx + xy * xy + xz * xz;
    const double keep = std::sqrt(len2 / (new2 > 0.0 ? new2 : 1.0));
    const bool rescale = (len2 != 0.0) & (new2 > 0.0);
    const bool empty = len2 == 0.0;
    const double kx = xx * keep, ky = xy * keep, kz = xz * keep;
    x = rescale ? kx : (empty ? s0x : xx);
    y = rescale ? ky : (empty ? s0y : xy);
    z = rescale ? kz : (empty ? s0z : xz);
}
inline void rotate_rescale_into_plane(Vec3& s, const Vec3& n, double twist = 0.0) {
    rotate_rescale(s[0], s[1], s[2], n[0], n[1], n[2], twist);
}

}  // namespace shearlab
