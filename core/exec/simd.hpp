// Loops of a fixed trip count that one thread runs as vector code: the
// iterations are independent, and every iteration runs the same instructions
// (no remainder or peeling loop), so a lane's result does not depend on where
// it sits in the loop.
#pragma once

#include <algorithm>

namespace shearlab {

// Lanes per group of the batched kernels (contacts, bonds): a multiple of any
// SIMD width used; set by CMake (SHEARLAB_SIMD_LANES: 16 where 512-bit vectors
// pay, see CMakeLists.txt).
#ifndef SHEARLAB_SIMD_LANES
#define SHEARLAB_SIMD_LANES 8
#endif
inline constexpr int k_simd_lanes = SHEARLAB_SIMD_LANES;
static_assert(k_simd_lanes == 8 || k_simd_lanes == 16, "SHEARLAB_SIMD_LANES must be 8 or 16");

// body(l) for l in [0, N), vectorised across l.
template <int N, class Body>
[[gnu::always_inline, gnu::flatten]] inline void simd_for(Body&& body) {
#pragma omp simd
    for (int l = 0; l < N; ++l) body(l);
}

// The largest of 0 and body(l) for l in [0, N), vectorised across l.
template <int N, class Body>
[[gnu::always_inline, gnu::flatten]] inline double simd_max(Body&& body) {
    double m = 0.0;
#pragma omp simd reduction(max : m)
    for (int l = 0; l < N; ++l) m = std::max(m, body(l));
    return m;
}

}  // namespace shearlab
