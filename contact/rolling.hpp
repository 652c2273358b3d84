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
// EpsdRolling         elastic-plastic spring-dashpot (Ai, Chen, Rotter and Ooi
//   2011, Powder Technology 206, "Assessment of rolling resistance models in
//   discrete element simulations", model C): a rolling spring
//   M_k += -k_r w_r dt with k_r = 2.25 Sn mu_r^2 R*^2 (Ai et al. eq. 26), capped at
//   |M_k| <= mu_r R* Fn (full mobilisation), and a viscous dashpot
//   M_d = -C_r w_r with C_r = eta_r 2 sqrt(I_r k_r), I_r the equivalent moment
//   of inertia about the contact point (rolling_inertia), eta_r the damping
//   ratio (InteractionProps::rolling_damping); as Ai et al. recommend (their
//   f = 0) and LIGGGHTS' "epsd" implements, the dashpot is off while the
//   spring is at full mobilisation. tau_i = M_k + M_d, tau_j = -tau_i. The
//   spring alone (eta_r = 0, the default) is the model without its viscous
//   part, which leaves a resting sphere rocking without decay.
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

// w_r, the part of w_i - w_j in the tangent plane.
[[nodiscard]] inline Vec3 rolling_velocity(const ContactGeometry& g) {
    Vec3 wr;
    split_normal(g.omega_rel[0], g.omega_rel[1], g.omega_rel[2], g.n[0], g.n[1], g.n[2], wr[0], wr[1], wr[2]);
    return wr;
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
        double eta_r = 0.0;  // the last member (batch_laws.hpp reads it by offset)
    };
    [[nodiscard]] static Params mix(const PairInput& in) {
        return {in.props.rolling_friction, in.props.rolling_damping};
    }
    [[nodiscard]] static RollingTorque evaluate(const ContactGeometry& g, const Params& p, const NormalOut& nf,
                                                History& h, double fn_crit, double dt) {
        Vec3& m = h.spring;
        Vec3 t;
        kernel(m[0], m[1], m[2], g.n[0], g.n[1], g.n[2], g.spin_n * dt, g.omega_rel[0], g.omega_rel[1],
               g.omega_rel[2], nf.stiffness, p.mu_r, g.r_eff, fn_crit, dt, p.eta_r, g.i_roll, t[0], t[1], t[2]);
        return {t, -t};
    }
    // The spring (x, y, z) of one contact on plain doubles, updated in place,
    // and the torque on i (tx, ty, tz) = spring + dashpot (tau_j = -tau_i):
    // n the unit normal, `twist` the spin about n times dt, w the relative
    // angular velocity w_i - w_j, `k_n` the normal stiffness Sn, eta_r the
    // damping ratio, i_r the rolling inertia. Selects for branches, so that
    // the lane form (batch_laws.hpp) calls it per lane inside one vector loop.
    [[gnu::always_inline]] static void kernel(double& x, double& y, double& z, double nx, double ny, double nz,
                                              double twist, double wx, double wy, double wz, double k_n,
                                              double mu_r, double r_eff, double fn_crit, double dt, double eta_r,
                                              double i_r, double& tx, double& ty, double& tz) {
        const double k_r = 2.25 * k_n * mu_r * mu_r * r_eff * r_eff;
        double mx = x, my = y, mz = z;
        rotate_rescale(mx, my, mz, nx, ny, nz, twist);
        double wrx, wry, wrz;  // the rolling velocity w_r
        split_normal(wx, wy, wz, nx, ny, nz, wrx, wry, wrz);
        mx -= k_r * wrx * dt;
        my -= k_r * wry * dt;
        mz -= k_r * wrz * dt;
        const double m_max = mu_r * r_eff * fn_crit;
        const double m2 = mx * mx + my * my + mz * mz;
        const bool cap = m2 > m_max * m_max;
        const double cut = m_max / std::sqrt(cap ? m2 : 1.0);
        const double cmx = mx * cut, cmy = my * cut, cmz = mz * cut;
        x = cap ? cmx : mx;
        y = cap ? cmy : my;
        z = cap ? cmz : mz;
        // the dashpot, off at full mobilisation
        const double c_r = cap ? 0.0 : eta_r * 2.0 * std::sqrt(i_r * k_r);
        tx = x - c_r * wrx;
        ty = y - c_r * wry;
        tz = z - c_r * wrz;
    }
};

}  // namespace shearlab
