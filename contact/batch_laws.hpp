// Lane-parallel forms of contact laws for PairBatch (pair_batch.hpp).
//
// A sub-model's arithmetic is written once, as a kernel on one contact's
// plain doubles with selects where it would branch (contact_motion and
// rotate_rescale in contact_geometry.hpp, HertzNormal::kernel,
// RestitutionDamping::kernel, MindlinTangential::stiffness,
// coulomb_spring_kernel, EpsdRolling::kernel), as LAMMPS'
// gran_sub_mod_*_kernel.h serve its host and accelerator code. The scalar
// sub-models call the kernels with a ContactGeometry's components;
// BatchLaw<Law> calls them per lane inside one vector loop (simd_for) over
// structure-of-arrays columns, which GCC turns into 4 contacts per AVX2
// instruction (8 per AVX-512 instruction). Eigen vectors and early exits, as
// the scalar interface has them, do not vectorise across contacts.
//
// What the lane form has of its own: the gather of each lane's inputs; the
// overlap, normal, R* and m* from one division instead of three; c_t from c_n
// times a loop constant when every lane has the same material pair; and the
// few lines of ContactLaw::evaluate that assemble the force and torques. The
// single division and the c_t shortcut move results by a few ulp from the
// scalar form; tests/unit/test_batch_laws.cpp compares the two forms on random contacts,
// sticking and sliding. A law without a BatchLaw specialisation is evaluated
// lane by lane with its scalar code: new laws plug in unchanged.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <type_traits>

#include "contact/contact_law.hpp"
#include "core/exec/simd.hpp"

namespace shearlab {

// Fields of a lane (field f of lane l at f * k_simd_lanes + l in its group):
// the pair's separation, the results, then the law's History as plain doubles.
// A sphere-wall lane holds the unit normal (wall to sphere) in BF_DX and the
// centre's distance to the wall in BF_R2.
enum BatchField : int {
    BF_DX = 0,  // x_i - x_j (3)
    BF_R2 = 3,  // |dx|^2
    BF_F = 4,   // force on i (3)
    BF_TI = 7,  // torque on i (3)
    BF_TJ = 10, // torque on j (3)
    BF_FN = 13,
    BF_KN = 14,
    BF_HIST = 15,
    // a sphere-wall lane reads the wall's velocity where a pair writes torque_j
    // (a wall receives no torque from the law; pair_kernel.hpp sums its moment)
    BF_VW = BF_TJ
};

// What the lanes read by particle index (owner i, partner j of each lane) and
// by material-pair index: the particle arrays, 3 doubles per vector, and the
// law's Params table as doubles, `table_stride` per material pair.
struct BatchSource {
    const double* v = nullptr;
    const double* w = nullptr;
    const double* radius = nullptr;
    const double* mass = nullptr;
    const double* table = nullptr;
    int table_stride = 0;
    bool uniform = false;  // one material pair: every lane uses table entry 0
};

// Where the lanes of one group are: their fields and their indices.
struct LaneGroup {
    double* b;         // field f of lane l at b[f * k_simd_lanes + l]
    const int* owner;  // i of each lane
    const int* partner;
    const int* param;  // material-pair index of each lane
};

template <class Law>
struct BatchLaw {
    static constexpr bool available = false;
};

// Hertz normal + restitution damping + Mindlin tangential with the Coulomb
// cap, with no rolling resistance or with the EPSD rolling spring:
// ContactLaw<HertzNormal, MindlinTangential, Rolling>::evaluate through the
// sub-models' kernels (every value is computed unconditionally and branches
// are selects, so the loop vectorises without masked arithmetic).
template <class Rolling>
struct HertzMindlinLanes {
    static_assert(std::is_same_v<Rolling, NoRolling> || std::is_same_v<Rolling, EpsdRolling>);
    static constexpr bool available = true;
    static constexpr bool epsd = std::is_same_v<Rolling, EpsdRolling>;
    using Law = ContactLaw<HertzNormal, MindlinTangential, Rolling>;
    using Params = typename Law::Params;
    using History = typename Law::History;
    static constexpr int at_offset(std::size_t bytes) { return static_cast<int>(bytes / sizeof(double)); }
    static constexpr int o_e = at_offset(offsetof(Params, normal.e_star));
    static constexpr int o_gamma = at_offset(offsetof(Params, damping.gamma));
    static constexpr int o_g = at_offset(offsetof(Params, tangential.g_star));
    static constexpr int o_mu = at_offset(offsetof(Params, tangential.mu));
    static constexpr int o_mur = epsd ? at_offset(sizeof(Params)) - 2 : 0;  // rolling.mu_r, before eta_r
    static constexpr int o_etar = epsd ? at_offset(sizeof(Params)) - 1 : 0; // rolling.eta_r, the last member
    static constexpr int h_t = at_offset(offsetof(History, tangential.spring));
    static constexpr int h_r = epsd ? at_offset(sizeof(History)) - 3 : 0;  // rolling.spring, the last member

    static void evaluate(const LaneGroup& grp, const BatchSource& src, double dt) {
        if (src.uniform)
            lanes<true, false>(grp, src, dt);
        else
            lanes<false, false>(grp, src, dt);
    }
    // Sphere-wall lanes (BF_DX: unit normal, BF_R2: distance, BF_VW: wall velocity).
    static void evaluate_walls(const LaneGroup& grp, const BatchSource& src, double dt) {
        if (src.uniform)
            lanes<true, true>(grp, src, dt);
        else
            lanes<false, true>(grp, src, dt);
    }

    // Wall: j is a wall, wall_geometry (R* = R_i, m* = m_i, l_j = 0, w_j = 0).
    template <bool Uniform, bool Wall>
    static inline void lanes(const LaneGroup& grp, const BatchSource& src, double dt) {
        double* __restrict b = grp.b;
        const int* __restrict oi = grp.owner;
        const int* __restrict pj = grp.partner;
        const int* __restrict pk = grp.param;
        const double* __restrict v = src.v;
        const double* __restrict w = src.w;
        const double* __restrict rad = src.radius;
        const double* __restrict mass = src.mass;
        const double* __restrict tab = src.table;
        const int ts = src.table_stride;
        const auto col = [&](int f) { return b + f * k_simd_lanes; };
        const double *dxx = col(BF_DX), *dxy = col(BF_DX + 1), *dxz = col(BF_DX + 2), *r2 = col(BF_R2);
        double *sx = col(BF_HIST + h_t), *sy = col(BF_HIST + h_t + 1), *sz = col(BF_HIST + h_t + 2);
        double *rx = col(BF_HIST + h_r), *ry = col(BF_HIST + h_r + 1), *rz = col(BF_HIST + h_r + 2);
        double *fx = col(BF_F), *fy = col(BF_F + 1), *fz = col(BF_F + 2);
        double *tix = col(BF_TI), *tiy = col(BF_TI + 1), *tiz = col(BF_TI + 2);
        double *tjx = col(BF_TJ), *tjy = col(BF_TJ + 1), *tjz = col(BF_TJ + 2);
        const double *vwx = col(BF_VW), *vwy = col(BF_VW + 1), *vwz = col(BF_VW + 2);
        double *fno = col(BF_FN), *kno = col(BF_KN);
        // one material pair: the parameters are loop constants
        const double u_e = tab[o_e], u_gamma = tab[o_gamma], u_g = tab[o_g], u_mu = tab[o_mu];
        const double u_mur = tab[o_mur], u_etar = tab[o_etar];
        // c_t / c_n = sqrt(St / Sn) = sqrt(4 G* / E*): a loop constant too
        const double u_ct_cn = std::sqrt(4.0 * u_g / (u_e > 0.0 ? u_e : 1.0));
        simd_for<k_simd_lanes>([&](int l) {
            const int i = oi[l], j = Wall ? oi[l] : pj[l];  // a wall lane has no particle j
            const int pb = Uniform ? 0 : pk[l] * ts;
            const double e_star = Uniform ? u_e : tab[pb + o_e];
            const double gamma = Uniform ? u_gamma : tab[pb + o_gamma];
            const double g_star = Uniform ? u_g : tab[pb + o_g];
            const double mu = Uniform ? u_mu : tab[pb + o_mu];
            const double ri = rad[i], rj = rad[j], mi = mass[i], mj = mass[j];
            const double vix = v[3 * i], viy = v[3 * i + 1], viz = v[3 * i + 2];
            // a wall is a body j of infinite radius and mass that moves with
            // the wall's velocity and does not spin (contact_geometry.hpp)
            const double vjx = Wall ? vwx[l] : v[3 * j], vjy = Wall ? vwy[l] : v[3 * j + 1],
                         vjz = Wall ? vwz[l] : v[3 * j + 2];
            const double wix = w[3 * i], wiy = w[3 * i + 1], wiz = w[3 * i + 2];
            const double wjx = Wall ? 0.0 : w[3 * j], wjy = Wall ? 0.0 : w[3 * j + 1], wjz = Wall ? 0.0 : w[3 * j + 2];
            double delta, nx, ny, nz, r_eff, m_eff, li, lj;
            if constexpr (Wall) {  // wall_geometry
                delta = ri - r2[l];
                nx = dxx[l];
                ny = dxy[l];
                nz = dxz[l];
                r_eff = ri;
                m_eff = mi;
                li = ri - 0.5 * delta;
                lj = 0.0;
            } else {  // pair_geometry
                const double dist = std::sqrt(r2[l]);
                delta = ri + rj - dist;
                // 1 / dist, R* = ri rj / (ri + rj) and m* = mi mj / (mi + mj)
                // from one division (a few ulp from three)
                const double rs = ri + rj, ms = mi + mj;
                const double inv = 1.0 / (dist * rs * ms);
                const double inv_dist = rs * ms * inv;
                nx = dxx[l] * inv_dist;
                ny = dxy[l] * inv_dist;
                nz = dxz[l] * inv_dist;
                r_eff = ri * rj * (dist * ms * inv);
                m_eff = mi * mj * (dist * rs * inv);
                li = ri - 0.5 * delta;
                lj = rj - 0.5 * delta;
            }
            const ContactMotion cm =
                contact_motion(nx, ny, nz, li, lj, vix, viy, viz, vjx, vjy, vjz, wix, wiy, wiz, wjx, wjy, wjz);
            const double vn = cm.vn;
            const double twist = cm.spin_n * dt;
            // HertzNormal + RestitutionDamping
            const NormalOut nf = HertzNormal::kernel(e_star, r_eff, delta);
            const double kn = nf.stiffness;
            const double c_n = RestitutionDamping::kernel(gamma, kn, m_eff);
            const double fn = nf.force - c_n * vn;
            const double fn_crit = std::max(fn, 0.0);
            // MindlinTangential (a > 0 here: the spheres overlap)
            const double k_t = MindlinTangential::stiffness(g_star, nf.contact_radius);
            // gamma sqrt(St m*) (one sqrt fewer when the ratio is a loop
            // constant: the one lane-only shortcut, a few ulp from the scalar form)
            const double c_t = Uniform ? c_n * u_ct_cn : RestitutionDamping::kernel(gamma, k_t, m_eff);
            double xx = sx[l], xy = sy[l], xz = sz[l], tx, ty, tz;
            coulomb_spring_kernel(xx, xy, xz, nx, ny, nz, twist, cm.tx, cm.ty, cm.tz, k_t, c_t, mu * fn_crit, dt, tx, ty,
                                  tz);
            sx[l] = xx;
            sy[l] = xy;
            sz[l] = xz;
            // ContactLaw::evaluate
            fx[l] = fn * nx + tx;
            fy[l] = fn * ny + ty;
            fz[l] = fn * nz + tz;
            const double qx = ny * tz - nz * ty, qy = nz * tx - nx * tz, qz = nx * ty - ny * tx;
            if constexpr (epsd) {
                static_assert(o_mur == at_offset(offsetof(Params, rolling.mu_r)) &&
                              o_etar == at_offset(offsetof(Params, rolling.eta_r)) &&
                              h_r == at_offset(offsetof(History, rolling.spring)));
                // EpsdRolling: rolling spring M_k, capped at mu_r R* Fn, and the
                // dashpot; tau_i = M, tau_j = -M
                const double mu_r = Uniform ? u_mur : tab[pb + o_mur];
                const double eta_r = Uniform ? u_etar : tab[pb + o_etar];
                const double i_r = Wall ? rolling_inertia_wall(mi, ri) : rolling_inertia(mi, ri, mj, rj);
                double sx_r = rx[l], sy_r = ry[l], sz_r = rz[l], mx, my, mz;
                EpsdRolling::kernel(sx_r, sy_r, sz_r, nx, ny, nz, twist, wix - wjx, wiy - wjy, wiz - wjz, kn, mu_r,
                                    r_eff, fn_crit, dt, eta_r, i_r, mx, my, mz);
                rx[l] = sx_r;
                ry[l] = sy_r;
                rz[l] = sz_r;
                tix[l] = -li * qx + mx;
                tiy[l] = -li * qy + my;
                tiz[l] = -li * qz + mz;
                if constexpr (!Wall) {
                    tjx[l] = -lj * qx + -mx;
                    tjy[l] = -lj * qy + -my;
                    tjz[l] = -lj * qz + -mz;
                }
            } else {
                tix[l] = -li * qx;
                tiy[l] = -li * qy;
                tiz[l] = -li * qz;
                if constexpr (!Wall) {
                    tjx[l] = -lj * qx;
                    tjy[l] = -lj * qy;
                    tjz[l] = -lj * qz;
                }
            }
            fno[l] = fn;
            kno[l] = kn;
        });
    }
};

template <>
struct BatchLaw<HertzMindlin> : HertzMindlinLanes<NoRolling> {};
template <>
struct BatchLaw<ContactLaw<HertzNormal, MindlinTangential, EpsdRolling>> : HertzMindlinLanes<EpsdRolling> {};

}  // namespace shearlab
