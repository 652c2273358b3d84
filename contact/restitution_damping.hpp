// Restitution-based viscous damping (METHOD.md; EDEM's Hertz-Mindlin, after
// Tsuji, Tanaka & Ishida 1992):
//     beta   = ln e / sqrt(ln^2 e + pi^2)         (<= 0)
//     Fn_d   = -c_f beta sqrt(Sn m*) vn           c_f = 2 sqrt(5/6) for Hertz, 2 for linear
//     Ft_d   = -c_f beta sqrt(St m*) vt
// Signs: vn < 0 while approaching and beta <= 0, so Fn_d opposes the relative
// normal motion. For Hertz the damping coefficient scales as delta^(1/4), which
// makes the rebound ratio independent of the impact speed and equal to e.
#pragma once

#include <cmath>

#include "contact/pair_input.hpp"
#include "core/vec.hpp"

namespace shearlab {

struct RestitutionDamping {
    static constexpr const char* name = "restitution";
    struct Params {
        double gamma = 0.0;  // -c_f beta >= 0, dimensionless
    };
    [[nodiscard]] static double beta(double e) {
        if (e >= 1.0) return 0.0;
        const double l = std::log(e);
        return l / std::sqrt(l * l + k_pi * k_pi);
    }
    [[nodiscard]] static Params mix(const PairInput& in, double damping_factor) {
        return {-damping_factor * beta(in.props.restitution)};
    }
    // Viscous coefficient c (N s/m) for a spring of stiffness k and mass m*.
    [[nodiscard]] static double coefficient(const Params& p, double k, double m_eff) {
        return kernel(p.gamma, k, m_eff);
    }
    // The same on plain doubles, for one contact or per lane (batch_laws.hpp).
    [[nodiscard, gnu::always_inline]] static double kernel(double gamma, double k, double m_eff) {
        return gamma * std::sqrt(k * m_eff);
    }
};

}  // namespace shearlab
