// <Eigen/Dense>, included through here so that the
// first inclusion in every translation unit carries the suppression below.
//
// GCC 12 with -march=native (AVX-512) reports -Wmaybe-uninitialized inside its
// own intrinsics headers (`__m256d __Y = __Y;` in _mm256_undefined_pd) once
// Eigen's vectorised dynamic-size kernels (reductions, transposed
// matrix-vector products) are inlined: a known false positive, suppressed for
// the Eigen headers only.
#pragma once

#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"
#endif
#include <Eigen/Dense>
#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC diagnostic pop
#endif
