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
//   min_detectable_effect
//                    the smallest difference between two level means (so also
//                    the smallest range of the level means) that the design
//                    detects with probability `power` (default 0.8) at level
//                    alpha, by the two-sample normal approximation for the
//                    comparison of two levels:
//                      delta = (z_{1-alpha/2} + z_power) * pooled_sd * sqrt(2 / n),
//                    n = the number of runs in the smallest level (the seeds per
//                    level in a balanced design), z_q the standard normal
//                    quantile. With alpha 0.05 and power 0.8 the factor is
//                    2.801585 * sqrt(2 / n): 2.29 pooled sd at 3 seeds, 1.77 at 5.
//                    The normal approximation ignores the t distribution of the
//                    estimated sd (N - k degrees of freedom), so it is slightly
//                    optimistic for few degrees of freedom (t_{0.975} = 2.12 on 16).
//   min_detectable_effect_rel  min_detectable_effect / |G|
// Verdict -- detection and size are reported apart, so that more seeds can
// show a small effect instead of hiding it under a floor:
//   "significant"   p_value < alpha  AND  ratio > min_ratio (default 2: the
//                   spread of the level means exceeds twice the seed-to-seed
//                   scatter, so the effect is both detected and large next to
//                   the noise of a single run);
//   "small"         p_value < alpha  AND  ratio <= min_ratio: detected by the
//                   ANOVA, but the spread of the level means is at most
//                   min_ratio times the scatter of one run. With few seeds this
//                   cannot happen (the detectable effect is above the floor,
//                   2.29 pooled sd at 3 seeds); from 4 seeds on it can;
//   "negligible"    replicated and p_value >= alpha: not detected (an effect
//                   below min_detectable_effect may still exist);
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
#include <limits>
#include <string>
#include <vector>

namespace shearlab {

// The regularized incomplete beta function I_x(a, b) for a, b > 0 and x in
// [0, 1]: Eigen's (unsupported SpecialFunctions module, the Cephes incbet
// continued fractions), with the domain checked. Throws std::invalid_argument
// outside the domain.
[[nodiscard]] double regularized_incomplete_beta(double a, double b, double x);

// The standard normal quantile z_p (P(Z <= z_p) = p) for p in (0, 1): Eigen's
// ndtri (the same SpecialFunctions module, Cephes' rational approximations).
// Throws std::invalid_argument outside (0, 1).
[[nodiscard]] double normal_quantile(double p);

// The Student t quantile t_{p, dof} (P(T <= t) = p) for p in (0, 1) and
// dof > 0: the regularized incomplete beta above inverted by bisection
// (P(|T| > t) = I_x(dof/2, 1/2), x = dof / (dof + t^2)) to round-off.
// Throws std::invalid_argument outside the domain.
[[nodiscard]] double student_t_quantile(double p, double dof);

// The minimum detectable difference of two group means of n runs each with a
// common standard deviation sd, two-sided test at level alpha, with the given
// power: (z_{1-alpha/2} + z_power) * sd * sqrt(2 / n). Throws
// std::invalid_argument for sd < 0 or non-finite, n <= 0, alpha or power
// outside (0, 1).
[[nodiscard]] double minimum_detectable_difference(double sd, double n, double alpha, double power = 0.8);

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
    double power = 0.8;      // power of the minimum detectable effect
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
    // NaN without replication, and for rows made elsewhere that do not set it
    // (the Latin-hypercube trend rows of study_tables.cpp).
    double min_detectable_effect = std::numeric_limits<double>::quiet_NaN();      // the metric's unit
    double min_detectable_effect_rel = std::numeric_limits<double>::quiet_NaN();  // fraction (CSV: percent)
    std::string verdict;  // "significant" | "small" | "negligible" | "undetermined"
};

// The verdict rule above for a replicated row with at least two levels.
[[nodiscard]] std::string sensitivity_verdict(double p_value, double ratio, const SensitivityOptions& opt);

// Throws std::invalid_argument for no observations, a non-finite value, or
// options outside alpha in (0, 1), min_ratio >= 0, power in (0, 1).
[[nodiscard]] SensitivityRow sensitivity_row(const std::string& parameter, const std::string& metric,
                                             const std::vector<SensitivityObservation>& obs,
                                             const SensitivityOptions& opt = {});

// parameter, metric, levels, seeds, observations, parameter_min, parameter_max,
// mean_at_min, mean_at_max, grand_mean, relative_change_pct, signed_change_pct,
// seed_scatter_pct, min_detectable_effect_metric_unit, min_detectable_effect_pct,
// effect_to_scatter_ratio, f_statistic, p_value, verdict.
// The parameter range is in the parameter's SI unit and the means in the
// metric's (which the metric name carries, e.g. peak_shear_force_N).
[[nodiscard]] std::vector<std::string> sensitivity_csv_header();
// The fields of one row in header order: shortest round-trip numbers, empty
// for NaN, "inf"/"-inf" for infinities; text fields quoted when they hold a
// comma, a quote or a line break.
[[nodiscard]] std::vector<std::string> sensitivity_csv_fields(const SensitivityRow& r);

}  // namespace shearlab
