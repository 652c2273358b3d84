// Tangential force with history and a Coulomb limit.
//
// Mindlin (1949) no-slip stiffness, as in METHOD.md and EDEM:
//     St = 8 G* sqrt(R* delta)
// Linear alternative: St = k_t (N/m, from the interaction).
//
// Update per step (LIGGGHTS/LAMMPS "history" tangential model):
//   1. rotate the stored spring xi into the current tangent plane, keeping |xi|;
//   2. xi += vt dt;
//   3. Ft = -St xi - ct vt   (ct from the restitution damping with St);
//   4. Coulomb: if |Ft| > mu_s Fn (Fn the total normal force, floored at 0),
//      scale Ft onto the limit and truncate the spring consistently,
//      xi = -(Ft + ct vt) / St, so sliding stores no extra elastic energy.
#pragma once

#include <cmath>

#include "contact/contact_geometry.hpp"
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
    rotate_rescale_into_plane(xi, g.n);
    xi += g.vt * dt;
    Vec3 ft = -k_t * xi - c_t * g.vt;
    const double f_max = mu * fn_crit;
    const double f2 = ft.squaredNorm();
    if (f2 > f_max * f_max) {
        const double fmag = std::sqrt(f2);
        ft *= f_max / fmag;
        xi = k_t > 0.0 ? Vec3(-(ft + c_t * g.vt) / k_t) : Vec3::Zero();
    }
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
                                       const RestitutionDamping::Params& damp, History& h, double fn_crit,
                                       double dt) {
        const double k_t = 8.0 * p.g_star * std::sqrt(g.r_eff * g.delta);
        const double c_t = RestitutionDamping::coefficient(damp, k_t, g.m_eff);
        return coulomb_spring_update(g, k_t, c_t, p.mu, fn_crit, dt, h.spring);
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
                                       const RestitutionDamping::Params& damp, History& h, double fn_crit,
                                       double dt) {
        const double c_t = RestitutionDamping::coefficient(damp, p.k_t, g.m_eff);
        return coulomb_spring_update(g, p.k_t, c_t, p.mu, fn_crit, dt, h.spring);
    }
};

}  // namespace shearlab
