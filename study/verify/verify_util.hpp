// Helpers shared by the verification cases (study/verify_*.cpp). The theory
// side mixes the moduli here, independently of contact/pair_input.hpp, so that
// an error in the engine's mixing would show up as a failed row.
//   1/E* = (1 - nu_a^2)/E_a + (1 - nu_b^2)/E_b          (Johnson 1985 eq. 4.22)
//   1/G* = (2 - nu_a)/G_a + (2 - nu_b)/G_b              (Mindlin 1949; METHOD.md)
//   m = 4/3 pi rho R^3,  I = 2/5 m R^2 (solid sphere)
#pragma once

#include <cmath>
#include <memory>
#include <string>

#include "contact/registry.hpp"
#include "core/material.hpp"
#include "core/simulation.hpp"
#include "core/vec.hpp"

namespace shearlab::verify_detail {

[[nodiscard]] inline double youngs(const Material& m) { return 2.0 * m.shear_modulus * (1.0 + m.poisson_ratio); }
[[nodiscard]] inline double e_star(const Material& a, const Material& b) {
    return 1.0 / ((1.0 - a.poisson_ratio * a.poisson_ratio) / youngs(a) +
                  (1.0 - b.poisson_ratio * b.poisson_ratio) / youngs(b));
}
[[nodiscard]] inline double g_star(const Material& a, const Material& b) {
    return 1.0 / ((2.0 - a.poisson_ratio) / a.shear_modulus + (2.0 - b.poisson_ratio) / b.shear_modulus);
}
[[nodiscard]] inline double sphere_mass(const Material& m, double r) { return m.density * 4.0 / 3.0 * k_pi * r * r * r; }

// Adds material `m` unless one of that name exists; returns its index.
inline int material_index(Simulation& sim, const Material& m) {
    const int i = sim.materials.index(m.name);
    return i >= 0 ? i : sim.materials.add(m);
}

// Interaction used by every case unless it says otherwise.
[[nodiscard]] inline InteractionProps interaction(double e, double mu, double mu_r = 0.0) {
    InteractionProps p;
    p.restitution = e;
    p.friction = mu;
    p.rolling_friction = mu_r;
    return p;
}

inline constexpr double k_g = 9.81;  // m/s^2, gravity used by the plane cases

}  // namespace shearlab::verify_detail
