// Sensitivity of one curve metric to one parameter (issue 5): a one-way
// analysis of variance across the parameter levels, with the runs at the
// different packing seeds of a level as its replicates.
//
// For observations (parameter value, seed, metric value) grouped into k levels
// (equal parameter values, to a relative 1e-12) with level means m_i and n_i
// observations, N in all, grand mean G (mean of all observations):
//   relative_change  (max_i m_i - min_i m_i) / |G|
//   signed_change    (m at the highest parameter - m at the lowest) / |G|
//   pooled_sd        sqrt(SSW / (N - k)), SSW = sum over levels of sum (y - m_i)^2
//   seed_scatter     pooled_sd / |G|: the seed-to-seed coefficient of variation
//   ratio            (max_i m_i - min_i m_i) / pooled_sd = relative_change / seed_scatter
//   f_statistic      (SSB / (k - 1)) / (SSW / (N - k)), SSB = sum n_i (m_i - G)^2
//   p_value          P(F(k-1, N-k) > f_statistic)
// Verdict -- one criterion, both parts required:
//   "significant"   p_value < alpha  AND  ratio > min_ratio (default 2: the
//                   spread of the level means exceeds twice the seed-to-seed
//                   scatter, so the effect is both detectable and large next to
//                   the noise of a single run);
//   "negligible"    replicated but not significant;
//   "undetermined"  no replication (N == k: every level has one run, so the
//                   seed scatter and the ANOVA are undefined) or fewer than 2
//                   levels. A large relative_change without replication is NOT
//                   taken as an effect: it cannot be told from seed noise.
// Degenerate cases: when there is no spread within the levels (SSW = 0) the
// F statistic is +inf and p = 0 if the level means differ, and F = 0, p = 1
// (negligible) if every value is the same. When G = 0 the relative fields are
// NaN (0 when their numerator is 0); the verdict does not use them. Fields
// that are undefined (no replication) are NaN.
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

namespace shearlab {

// The regularized incomplete beta function I_x(a, b) for a, b > 0 and x in
// [0, 1], by its continued fraction (modified Lentz), with the symmetry
// I_x(a, b) = 1 - I_{1-x}(b, a) where that converges faster. Relative accuracy
// ~1e-14. Throws std::invalid_argument outside the domain.
[[nodiscard]] double regularized_incomplete_beta(double a, double b, double x);

// Survival function of the F distribution with (d1, d2) degrees of freedom:
// P(F > f) = I_{d2 / (d2 + d1 f)}(d2 / 2, d1 / 2); 1 for f <= 0, 0 for f = +inf.
[[nodiscard]] double f_distribution_sf(double f, double d1, double d2);

struct SensitivityObservation {
    double parameter_value = 0.0;
    std::uint64_t seed = 0;
    double value = 0.0;  // the metric
};

struct SensitivityOptions {
    double alpha = 0.05;     // significance level of the ANOVA
    double min_ratio = 2.0;  // effect / seed-scatter ratio needed for "significant"
};

struct SensitivityRow {
    std::string parameter, metric;
    std::size_t levels = 0;        // distinct parameter values
    std::size_t seeds = 0;         // distinct seeds
    std::size_t observations = 0;  // N
    double min_value = 0.0, max_value = 0.0;      // parameter range (the parameter's unit)
    double mean_at_min = 0.0, mean_at_max = 0.0;  // level means (the metric's unit)
    double grand_mean = 0.0;
    double relative_change = 0.0;  // fractions (CSV: percent)
    double signed_change = 0.0;
    double seed_scatter = 0.0;
    double ratio = 0.0;
    double f_statistic = 0.0;
    double p_value = 0.0;
    std::string verdict;  // "significant" | "negligible" | "undetermined"
};

// Throws std::invalid_argument for no observations, a non-finite value, or
// options outside alpha in (0, 1), min_ratio >= 0.
[[nodiscard]] SensitivityRow sensitivity_row(const std::string& parameter, const std::string& metric,
                                             const std::vector<SensitivityObservation>& obs,
                                             const SensitivityOptions& opt = {});

// parameter, metric, levels, seeds, observations, parameter_min, parameter_max,
// mean_at_min, mean_at_max, grand_mean, relative_change_pct, signed_change_pct,
// seed_scatter_pct, effect_to_scatter_ratio, f_statistic, p_value, verdict.
// The parameter range is in the parameter's SI unit and the means in the
// metric's (which the metric name carries, e.g. peak_shear_force_N).
[[nodiscard]] std::vector<std::string> sensitivity_csv_header();
// The fields of one row in header order: shortest round-trip numbers, empty
// for NaN, "inf"/"-inf" for infinities; text fields quoted when they hold a
// comma, a quote or a line break.
[[nodiscard]] std::vector<std::string> sensitivity_csv_fields(const SensitivityRow& r);

}  // namespace shearlab
