// Hertz normal force (Hertz 1882; Johnson 1985 eq. 4.23):
//     Fn = 4/3 E* sqrt(R*) delta^(3/2)     Sn = dFn/ddelta = 2 E* sqrt(R* delta)
// Units: E* Pa, R* m, delta m -> N and N/m.
// The restitution damping for a Hertz spring uses the factor 2 sqrt(5/6)
// (Tsuji et al. 1992 form as implemented by EDEM; see restitution_damping.hpp).
#pragma once

#include <cmath>

#include "contact/contact_geometry.hpp"
#include "contact/pair_input.hpp"

namespace shearlab {

struct NormalOut {
    double force = 0.0;      // elastic normal force, N (> 0 repulsive)
    double stiffness = 0.0;  // tangent stiffness Sn, N/m
    double contact_radius = 0.0;  // a = sqrt(R* delta) for Hertz (shared with Mindlin), 0 otherwise, m
};

struct HertzNormal {
    static constexpr const char* name = "hertz";
    static constexpr double damping_factor = 1.8257418583505538;  // 2 sqrt(5/6)
    struct Params {
        double e_star = 0.0;  // Pa
    };
    [[nodiscard]] static Params mix(const PairInput& in) { return {effective_youngs(in.a, in.b)}; }
    [[nodiscard]] static NormalOut evaluate(const ContactGeometry& g, const Params& p) {
        return kernel(p.e_star, g.r_eff, g.delta);
    }
    // The contact radius a = sqrt(R* delta), m.
    [[nodiscard, gnu::always_inline]] static double contact_radius(double r_eff, double delta) {
        return std::sqrt(r_eff * delta);
    }
    // Fn, Sn and a on plain doubles, for one contact or per lane (batch_laws.hpp).
    [[nodiscard, gnu::always_inline]] static NormalOut kernel(double e_star, double r_eff, double delta) {
        const double a = contact_radius(r_eff, delta);
        return {4.0 / 3.0 * e_star * a * delta, 2.0 * e_star * a, a};
    }
};

// Linear spring normal force Fn = k_n delta (Cundall & Strack 1979), the second
// choice that proves the plug; k_n comes from the interaction, N/m. The
// restitution damping factor 2 makes the rebound ratio exactly e for a linear
// spring-dashpot (the classic result, e.g. Ting & Corkum 1992).
struct LinearNormal {
    static constexpr const char* name = "linear";
    static constexpr double damping_factor = 2.0;
    struct Params {
        double k_n = 0.0;  // N/m
    };
    [[nodiscard]] static Params mix(const PairInput& in) { return {in.props.normal_stiffness}; }
    [[nodiscard]] static NormalOut evaluate(const ContactGeometry& g, const Params& p) {
        return {p.k_n * g.delta, p.k_n, 0.0};
    }
};

}  // namespace shearlab
