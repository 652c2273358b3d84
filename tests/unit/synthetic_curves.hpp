// The analytic "simulator" of the calibration tests: a family of peaked
// shear curves F(x; a, b) = a (x / b) exp(1 - x / b) (peak a at x = b) on
// 0..4 mm every 0.025 mm, with Gaussian noise of its seed, scored against a
// "measured" curve of the same family made with a seed the fit never uses.
// Parameters: a in [200, 600] N (linear), b in [0.5, 3] mm (log), and an
// inert one in [0, 1] that the curve does not depend on. With level_sd > 0 a
// seed also scales its whole curve by 1 + level_sd z (z standard normal, its
// own stream): the way a DEM packing moves a curve at once, along the
// direction of a, which white noise per point does not mimic.
#pragma once

#include "core/eigen_dense.hpp"

#include <cmath>
#include <cstdint>
#include <numbers>
#include <random>
#include <vector>

#include "study/calibration/calibrator.hpp"
#include "study/calibration/objective.hpp"

namespace shearlab::analytic_sim {

inline double gauss(std::mt19937_64& g) {
    const double a = std::max(unit_uniform(g()), 1e-300), b = unit_uniform(g());
    return std::sqrt(-2.0 * std::log(a)) * std::cos(2.0 * std::numbers::pi * b);
}

constexpr double k_a = 400.0;     // N
constexpr double k_b = 1.2e-3;    // m
constexpr std::size_t k_n = 161;  // 0 .. 4 mm every 0.025 mm

inline SimulatedCurve synthetic(double a, double b, double noise_N, std::uint64_t seed, double level_sd = 0.0) {
    std::mt19937_64 g(seed);
    if (level_sd > 0.0) {
        std::mt19937_64 gl(seed ^ 0x9e3779b97f4a7c15ull);
        a *= 1.0 + level_sd * gauss(gl);
    }
    SimulatedCurve c;
    for (std::size_t i = 0; i < k_n; ++i) {
        const double x = 4e-3 * static_cast<double>(i) / static_cast<double>(k_n - 1);
        c.displacement_m.push_back(x);
        c.shear_force_N.push_back(a * (x / b) * std::exp(1.0 - x / b) + noise_N * gauss(g));
    }
    return c;
}

inline MeasuredTest measured_from(const SimulatedCurve& c) {
    MeasuredTest t;
    t.source = "synthetic";
    t.displacement_m = c.displacement_m;
    t.shear_force_N = c.shear_force_N;
    return t;
}

inline MetricOptions metrics() {
    MetricOptions m;
    m.cutoff_wavelength_m = 0.2e-3;
    return m;
}

inline std::vector<CalibrationParameter> parameters() {
    return {{"peak_force", 200.0, 600.0, ParameterScale::linear, "N"},
            {"peak_displacement", 0.5e-3, 3e-3, ParameterScale::log, "m"},
            {"inert", 0.0, 1.0, ParameterScale::linear, "-"}};  // the curve does not depend on it
}

// The "simulator": a curve at (a, b) with noise of its seed, scored against `meas`.
inline BatchEvaluator evaluator(const MeasuredTest& meas, double noise_N, double level_sd = 0.0) {
    return [meas, noise_N, level_sd](const std::vector<EvaluationRequest>& reqs) {
        std::vector<EvaluationResult> out;
        for (const EvaluationRequest& r : reqs) {
            const SimulatedCurve s = synthetic(r.values[0], r.values[1], noise_N, r.seed, level_sd);
            const PooledMisfit p = pooled_misfit({meas}, {s}, ObjectiveWeights{}, metrics());
            EvaluationResult e;
            e.ok = true;
            e.misfit = p.misfit;
            e.residual = p.residual;
            out.push_back(std::move(e));
        }
        return out;
    };
}

inline CalibrationOptions options() {
    CalibrationOptions o;
    o.budget = 40;
    o.batch_size = 2;
    o.replicates = 3;
    return o;
}

// The (a, b) that fit the measured curve best (least squares, Gauss-Newton
// with the analytic derivatives from the truth): what a calibration estimates.
inline Eigen::Vector2d least_squares_fit(const MeasuredTest& m) {
    Eigen::Vector2d p(k_a, k_b);
    const Eigen::Index n = static_cast<Eigen::Index>(m.size());
    for (int it = 0; it < 30; ++it) {
        Eigen::MatrixXd J(n, 2);
        Eigen::VectorXd r(n);
        for (Eigen::Index i = 0; i < n; ++i) {
            const double x = m.displacement_m[static_cast<std::size_t>(i)], t = x / p(1);
            const double f = p(0) * t * std::exp(1.0 - t);
            r(i) = f - m.shear_force_N[static_cast<std::size_t>(i)];
            J(i, 0) = f / p(0);
            J(i, 1) = -p(0) * std::exp(1.0 - t) * (x / (p(1) * p(1))) * (1.0 - t);
        }
        p += (J.transpose() * J).ldlt().solve(-J.transpose() * r);
    }
    return p;
}

}  // namespace shearlab::analytic_sim
