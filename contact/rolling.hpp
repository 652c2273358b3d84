// Rolling resistance sub-models. All act on the relative rolling angular
// velocity w_r = (w_i - w_j) projected onto the tangent plane (twisting about n
// is not resisted here).
//
// NoRolling           no torque.
// ConstantTorqueRolling  EDEM's "constant directional torque" (Ai et al. 2011
//   model A; METHOD.md):  tau_i = -mu_r Fn l_i w_r/|w_r|,  tau_j = +mu_r Fn l_j w_r/|w_r|,
//   with l the lever arms. Below |w_r| = k_rest (1e-9 rad/s) the torque is off, so
//   a particle at rest is not driven by sign noise; the torque can still
//   chatter around zero spin, a known property of model A.
// EpsdRolling         elastic-plastic spring-dashpot (Ai et al. 2011 model C
//   without the viscous part, i.e. LIGGGHTS "epsd2"): a rolling spring
//   M += -k_r w_r dt with k_r = 2.25 Sn mu_r^2 R*^2 (Ai et al. eq. 26), capped at
//   |M| <= mu_r R* Fn (full mobilisation); tau_i = M, tau_j = -M.
#pragma once

#include <cmath>

#include "contact/contact_geometry.hpp"
#include "contact/hertz_normal.hpp"
#include "contact/pair_input.hpp"

namespace shearlab {

struct RollingTorque {
    Vec3 on_i = Vec3::Zero();
    Vec3 on_j = Vec3::Zero();
};

[[nodiscard]] inline Vec3 rolling_velocity(const ContactGeometry& g) {
    return g.omega_rel - g.omega_rel.dot(g.n) * g.n;
}

struct NoRolling {
    static constexpr const char* name = "none";
    struct History {};
    struct Params {};
    [[nodiscard]] static Params mix(const PairInput&) { return {}; }
    [[nodiscard]] static RollingTorque evaluate(const ContactGeometry&, const Params&, const NormalOut&, History&,
                                                double, double) {
        return {};
    }
};

struct ConstantTorqueRolling {
    static constexpr const char* name = "constant_torque";
    static constexpr double k_rest = 1e-9;  // rad/s
    struct History {};
    struct Params {
        double mu_r = 0.0;
    };
    [[nodiscard]] static Params mix(const PairInput& in) { return {in.props.rolling_friction}; }
    [[nodiscard]] static RollingTorque evaluate(const ContactGeometry& g, const Params& p, const NormalOut&,
                                                History&, double fn_crit, double) {
        const Vec3 wr = rolling_velocity(g);
        const double w = wr.norm();
        if (w < k_rest || p.mu_r == 0.0) return {};
        const Vec3 dir = wr / w;
        return {-p.mu_r * fn_crit * g.lever_i * dir, p.mu_r * fn_crit * g.lever_j * dir};
    }
};

struct EpsdRolling {
    static constexpr const char* name = "epsd";
    struct History {
        Vec3 spring = Vec3::Zero();  // rolling spring torque, N m
    };
    struct Params {
        double mu_r = 0.0;
    };
    [[nodiscard]] static Params mix(const PairInput& in) { return {in.props.rolling_friction}; }
    [[nodiscard]] static RollingTorque evaluate(const ContactGeometry& g, const Params& p, const NormalOut& nf,
                                                History& h, double fn_crit, double dt) {
        const double k_r = 2.25 * nf.stiffness * p.mu_r * p.mu_r * g.r_eff * g.r_eff;
        rotate_rescale_into_plane(h.spring, g.n, g.spin_n * dt);
        h.spring -= k_r * rolling_velocity(g) * dt;
        const double m_max = p.mu_r * g.r_eff * fn_crit;
        const double m2 = h.spring.squaredNorm();
        if (m2 > m_max * m_max) h.spring *= m_max / std::sqrt(m2);
        return {h.spring, -h.spring};
    }
};

}  // namespace shearlab
