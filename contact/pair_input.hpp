// What a sub-model may read when it precomputes its parameters for one pair of
// materials (the "mixing" step, done once per pair, never in the force loop).
#pragma once

#include "core/material.hpp"

namespace shearlab {

struct PairInput {
    Material a;
    Material b;
    InteractionProps props;
};

// Effective moduli for Hertz-Mindlin (METHOD.md; Johnson 1985 ch. 4 and 7):
//   1/E* = (1 - nu_a^2)/E_a + (1 - nu_b^2)/E_b
//   1/G* = 2 (2 - nu_a)(1 + nu_a)/E_a + 2 (2 - nu_b)(1 + nu_b)/E_b  ( = (2-nu)/G per side)
[[nodiscard]] inline double effective_youngs(const Material& a, const Material& b) {
    return 1.0 / ((1.0 - a.poisson_ratio * a.poisson_ratio) / a.youngs_modulus() +
                  (1.0 - b.poisson_ratio * b.poisson_ratio) / b.youngs_modulus());
}
[[nodiscard]] inline double effective_shear(const Material& a, const Material& b) {
    return 1.0 / ((2.0 - a.poisson_ratio) / a.shear_modulus + (2.0 - b.poisson_ratio) / b.shear_modulus);
}

}  // namespace shearlab
