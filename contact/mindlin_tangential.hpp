// Tangential force with history and a Coulomb limit.
//
// Mindlin (1949) no-slip stiffness, as in METHOD.md and EDEM:
//     St = 8 G* sqrt(R* delta)
// Linear alternative: St = k_t (N/m, from the interaction).
//
// Update per step (the LIGGGHTS "tangential history" model):
//   1. rotate the stored spring xi into the current tangent plane, keeping |xi|;
//   2. xi += vt dt;
//   3. if the elastic force St |xi| exceeds mu_s Fn (Fn the total normal force,
//      floored at 0) the contact slides: the spring is truncated to the limit,
//      xi = xi mu_s Fn / (St |xi|), and Ft = -St xi (magnitude mu_s Fn, no
//      viscous part); otherwise it sticks and Ft = -St xi - ct vt, scaled down
//      onto mu_s Fn if the viscous part takes it over (the spring is kept).
//   Capping the elastic part (not the total, as LAMMPS does) keeps the spring
//   from reversing sign when the viscous term is large, which otherwise ends
//   sliding early (seen in the spinning-sphere benchmark at e = 0.3).
#pragma once

#include <cmath>

#include "contact/contact_geometry.hpp"
#include "contact/hertz_normal.hpp"
#include "contact/pair_input.hpp"
#include "contact/restitution_damping.hpp"

namespace shearlab {

struct TangentialHistory {
    Vec3 spring = Vec3::Zero();  // accumulated tangential displacement xi, m
};

// The shared spring update (steps 1-3 above) on one contact's plain doubles:
// the spring (x, y, z) is updated in place and the force returned in (tx, ty,
// tz). `k_t` and `c_t` are the current stiffness and viscous coefficient,
// `f_max` = mu_s Fn the Coulomb limit, n the unit normal, v the tangential
// velocity, `twist` the spin about n times dt. Every value is computed and the branches are selects, so that the lane
// form (batch_laws.hpp) calls it per lane inside one vector loop.
[[gnu::always_inline]] inline void coulomb_spring_kernel(double& x, double& y, double& z, double nx, double ny,
                                                         double nz, double twist, double vx, double vy, double vz,
                                                         double k_t, double c_t, double f_max, double dt,
                                                         double& tx, double& ty, double& tz) {
    double xx = x, xy = y, xz = z;
    rotate_rescale(xx, xy, xz, nx, ny, nz, twist);
    xx += vx * dt;
    xy += vy * dt;
    xz += vz * dt;
    const double fe2 = k_t * k_t * (xx * xx + xy * xy + xz * xz);
    const bool slide = fe2 > f_max * f_max;
    // sliding: the spring force -St xi is brought to f_max (and xi with it);
    // sticking: -St xi - ct vt, scaled onto f_max if the viscous part takes it
    // over (a sticking contact is still bounded by mu Fn). One scale factor
    // serves either case.
    const double ftx = slide ? -k_t * xx : -k_t * xx - c_t * vx;
    const double fty = slide ? -k_t * xy : -k_t * xy - c_t * vy;
    const double ftz = slide ? -k_t * xz : -k_t * xz - c_t * vz;
    const double f2 = ftx * ftx + fty * fty + ftz * ftz;
    const double u2 = slide ? fe2 : f2;
    const bool cap = slide | (f2 > f_max * f_max);
    const double cut = f_max / std::sqrt(cap ? u2 : 1.0);
    tx = cap ? ftx * cut : ftx;
    ty = cap ? fty * cut : fty;
    tz = cap ? ftz * cut : ftz;
    x = slide ? xx * cut : xx;
    y = slide ? xy * cut : xy;
    z = slide ? xz * cut : xz;
}
[[nodiscard]] inline Vec3 coulomb_spring_update(const ContactGeometry& g, double k_t, double c_t, double mu,
                                                double fn_crit, double dt, Vec3& xi) {
    Vec3 ft;
    coulomb_spring_kernel(xi[0], xi[1], xi[2], g.n[0], g.n[1], g.n[2], g.spin_n * dt, g.vt[0], g.vt[1], g.vt[2],
                          k_t, c_t, mu * fn_crit, dt, ft[0], ft[1], ft[2]);
    return ft;
}

struct MindlinTangential {
    static constexpr const char* name = "mindlin";
    using History = TangentialHistory;
    struct Params {
        double g_star = 0.0;  // Pa
        double mu = 0.0;
    };
    [[nodiscard]] static Params mix(const PairInput& in) {
        return {effective_shear(in.a, in.b), in.props.friction};
    }
    // St = 8 G* a (N/m), a the contact radius (m); plain doubles, for one
    // contact or per lane (batch_laws.hpp).
    [[nodiscard, gnu::always_inline]] static double stiffness(double g_star, double a) { return 8.0 * g_star * a; }
    [[nodiscard]] static Vec3 evaluate(const ContactGeometry& g, const Params& p,
                                       const RestitutionDamping::Params& damp, const NormalOut& nf, History& h,
                                       double fn_crit, double dt) {
        // the Hertz contact radius a = sqrt(R* delta) when the normal law has one
        const double a = nf.contact_radius > 0.0 ? nf.contact_radius : HertzNormal::contact_radius(g.r_eff, g.delta);
        const double k_t = stiffness(p.g_star, a);
        const double c_t = RestitutionDamping::coefficient(damp, k_t, g.m_eff);
        return coulomb_spring_update(g, k_t, c_t, p.mu, fn_crit, dt, h.spring);
    }
    // Stand-alone form (no normal result at hand): recomputes what it needs.
    [[nodiscard]] static Vec3 evaluate(const ContactGeometry& g, const Params& p,
                                       const RestitutionDamping::Params& damp, History& h, double fn_crit,
                                       double dt) {
        return evaluate(g, p, damp, NormalOut{}, h, fn_crit, dt);
    }
};

struct LinearTangential {
    static constexpr const char* name = "linear";
    using History = TangentialHistory;
    struct Params {
        double k_t = 0.0;  // N/m
        double mu = 0.0;
    };
    [[nodiscard]] static Params mix(const PairInput& in) {
        return {in.props.tangential_stiffness, in.props.friction};
    }
    [[nodiscard]] static Vec3 evaluate(const ContactGeometry& g, const Params& p,
                                       const RestitutionDamping::Params& damp, const NormalOut&, History& h,
                                       double fn_crit, double dt) {
        const double c_t = RestitutionDamping::coefficient(damp, p.k_t, g.m_eff);
        return coulomb_spring_update(g, p.k_t, c_t, p.mu, fn_crit, dt, h.spring);
    }
    // Stand-alone form (no normal result at hand): recomputes what it needs.
    [[nodiscard]] static Vec3 evaluate(const ContactGeometry& g, const Params& p,
                                       const RestitutionDamping::Params& damp, History& h, double fn_crit,
                                       double dt) {
        return evaluate(g, p, damp, NormalOut{}, h, fn_crit, dt);
    }
};

}  // namespace shearlab
