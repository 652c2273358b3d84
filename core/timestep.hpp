// Rayleigh time step of a sphere (the shear-wave transit time), as used by EDEM
// and in Li, Xu & Thornton (2005):
//     t_R = pi R sqrt(rho / G) / (0.1631 nu + 0.8766)
// The usual DEM step is 0.1-0.2 t_R of the smallest particle.
#pragma once

#include <cmath>

#include "core/vec.hpp"

namespace shearlab {

[[nodiscard]] inline double rayleigh_time_step(double radius, double density, double shear_modulus,
                                               double poisson_ratio) {
    return k_pi * radius * std::sqrt(density / shear_modulus) / (0.1631 * poisson_ratio + 0.8766);
}

}  // namespace shearlab
