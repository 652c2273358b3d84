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

// The shared spring update; `k_t` and `c_t` are the current stiffness and
// viscous coefficient.
[[nodiscard]] inline Vec3 coulomb_spring_update(const ContactGeometry& g, double k_t, double c_t, double mu,
                                                double fn_crit, double dt, Vec3& xi) {
    rotate_rescale_into_plane(xi, g.n, g.spin_n * dt);
    xi += g.vt * dt;
    const double f_max = mu * fn_crit;
    const double fe2 = k_t * k_t * xi.squaredNorm();
    if (fe2 > f_max * f_max) {
        xi *= f_max / std::sqrt(fe2);
        return -k_t * xi;
    }
    Vec3 ft = -k_t * xi - c_t * g.vt;
    // a sticking contact with a large viscous part is still bounded by mu Fn
    const double f2 = ft.squaredNorm();
    if (f2 > f_max * f_max) ft *= f_max / std::sqrt(f2);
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
    [[nodiscard]] static Vec3 evaluate(const ContactGeometry& g, const Params& p,
                                       const RestitutionDamping::Params& damp, const NormalOut& nf, History& h,
                                       double fn_crit, double dt) {
        // the Hertz contact radius a = sqrt(R* delta) when the normal law has one
        const double a = nf.contact_radius > 0.0 ? nf.contact_radius : std::sqrt(g.r_eff * g.delta);
        const double k_t = 8.0 * p.g_star * a;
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
