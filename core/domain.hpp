// The simulation box: bounds and periodicity per axis. Non-periodic axes are
// open (walls confine particles); periodic axes wrap positions into [lo, hi)
// and pair distances use the minimum-image convention.
#pragma once

#include <array>
#include <cmath>

#include "core/vec.hpp"

namespace shearlab {

struct Domain {
    Vec3 lo = Vec3::Zero();
    Vec3 hi = Vec3::Zero();
    std::array<bool, 3> periodic{false, false, false};

    [[nodiscard]] bool any_periodic() const { return periodic[0] || periodic[1] || periodic[2]; }
    [[nodiscard]] Vec3 length() const { return hi - lo; }

    // Minimum image of a separation vector (only periodic axes change). One
    // shift suffices: positions are wrapped at every neighbour build and move
    // less than half a skin between builds, so |d| < 1.5 L on every axis.
    [[nodiscard]] Vec3 min_image(Vec3 d) const {
        for (int a = 0; a < 3; ++a)
            if (periodic[static_cast<std::size_t>(a)]) {
                const double L = hi[a] - lo[a];
                if (d[a] > 0.5 * L) d[a] -= L;
                else if (d[a] < -0.5 * L) d[a] += L;
            }
        return d;
    }
    // Wraps a position into the box along periodic axes.
    [[nodiscard]] Vec3 wrap(Vec3 x) const {
        for (int a = 0; a < 3; ++a)
            if (periodic[static_cast<std::size_t>(a)]) {
                const double L = hi[a] - lo[a];
                x[a] -= L * std::floor((x[a] - lo[a]) / L);
                if (x[a] >= hi[a]) x[a] = lo[a];
            }
        return x;
    }
};

}  // namespace shearlab
