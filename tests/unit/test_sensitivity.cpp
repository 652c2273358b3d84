// Sensitivity rows: the regularized incomplete beta function against closed
// forms and tabulated F critical values, the one-way ANOVA against a hand
// calculation, and the verdict rule (both parts of the criterion, and no
// verdict without replication); the normal quantile against tabulated values
// and the minimum detectable effect against a hand calculation.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <random>
#include <stdexcept>
#include <string>
#include <vector>

#include "core/vec.hpp"
#include "study/analysis/sensitivity.hpp"

namespace shearlab {
namespace {

// I_x(a, b) for integer a, b as a binomial tail:
// sum_{j=a}^{n} C(n, j) x^j (1-x)^(n-j), n = a + b - 1 (terms in log space).
double beta_by_binomial(int a, int b, double x) {
    const int n = a + b - 1;
    double s = 0.0;
    for (int j = a; j <= n; ++j)
        s += std::exp(std::lgamma(n + 1.0) - std::lgamma(j + 1.0) - std::lgamma(n - j + 1.0) + j * std::log(x) +
                      (n - j) * std::log1p(-x));
    return s;
}

TEST(IncompleteBeta, ClosedForms) {
    for (const double x : {0.0, 1e-6, 0.1, 0.37, 0.5, 0.9, 1.0}) {
        EXPECT_NEAR(regularized_incomplete_beta(1.0, 1.0, x), x, 1e-14) << x;
        EXPECT_NEAR(regularized_incomplete_beta(3.5, 1.0, x), std::pow(x, 3.5), 1e-14) << x;         // x^a
        EXPECT_NEAR(regularized_incomplete_beta(1.0, 2.5, x), 1.0 - std::pow(1.0 - x, 2.5), 1e-14) << x;
        // I_x(1/2, 1/2) = (2/pi) asin(sqrt x): the arcsine distribution
        EXPECT_NEAR(regularized_incomplete_beta(0.5, 0.5, x), 2.0 / k_pi * std::asin(std::sqrt(x)), 1e-13) << x;
    }
    // hand value: I_0.4(2, 3) = 6 (.4^2)(.6^2) + 4 (.4^3)(.6) + .4^4 = 0.5248
    EXPECT_NEAR(regularized_incomplete_beta(2.0, 3.0, 0.4), 0.5248, 1e-14);
}

TEST(IncompleteBeta, SymmetryIdentities) {
    for (const double a : {0.3, 1.0, 2.5, 7.0, 40.0})
        for (const double b : {0.6, 1.0, 3.0, 12.0, 55.0}) {
            for (const double x : {0.02, 0.3, 0.5, 0.81, 0.99})
                EXPECT_NEAR(regularized_incomplete_beta(a, b, x) + regularized_incomplete_beta(b, a, 1.0 - x), 1.0,
                            1e-13)
                    << a << " " << b << " " << x;
            // I_{1/2}(a, a) = 1/2
            EXPECT_NEAR(regularized_incomplete_beta(a, a, 0.5), 0.5, 1e-13) << a;
        }
}

TEST(IncompleteBeta, IntegerParametersMatchTheBinomialTail) {
    // x below and above (a+1)/(a+b+2), where continued fractions switch to the
    // symmetry, small and large parameters; 1e-12 absolute: the binomial sum itself
    // rounds at ~1e-14 per term.
    const int ab[][2] = {{3, 5}, {10, 7}, {1, 30}, {100, 200}, {250, 40}};
    for (const auto& p : ab)
        for (const double x : {0.05, 0.2, 0.33, 0.5, 0.7, 0.86, 0.97})
            EXPECT_NEAR(regularized_incomplete_beta(p[0], p[1], x), beta_by_binomial(p[0], p[1], x), 1e-12)
                << p[0] << " " << p[1] << " " << x;
}

TEST(IncompleteBeta, DomainErrors) {
    EXPECT_THROW((void)regularized_incomplete_beta(0.0, 1.0, 0.5), std::invalid_argument);
    EXPECT_THROW((void)regularized_incomplete_beta(1.0, -2.0, 0.5), std::invalid_argument);
    EXPECT_THROW((void)regularized_incomplete_beta(1.0, 1.0, 1.5), std::invalid_argument);
    EXPECT_THROW((void)regularized_incomplete_beta(1.0, 1.0, NAN), std::invalid_argument);
}

TEST(FDistribution, TabulatedCriticalValues) {
    // Upper 5 % and 1 % points from the standard F tables (4 significant
    // digits): the density there is ~0.01-0.03, so the table rounding
    // (<= 5e-4 in F) moves p by < 2e-5; 1e-4 is a safe bound.
    EXPECT_NEAR(f_distribution_sf(3.478, 4, 10), 0.05, 1e-4);
    EXPECT_NEAR(f_distribution_sf(3.106, 5, 12), 0.05, 1e-4);
    EXPECT_NEAR(f_distribution_sf(3.098, 3, 20), 0.05, 1e-4);
    EXPECT_NEAR(f_distribution_sf(4.965, 1, 10), 0.05, 1e-4);  // t(10) two-sided 2.228^2
    EXPECT_NEAR(f_distribution_sf(5.994, 4, 10), 0.01, 1e-4);
    EXPECT_NEAR(f_distribution_sf(10.92, 2, 6), 0.01, 1e-4);
}

TEST(FDistribution, ClosedFormForTwoNumeratorDegrees) {
    // d1 = 2: P(F > f) = (d2 / (d2 + 2 f))^(d2/2), exactly.
    for (const double d2 : {1.0, 3.0, 6.0, 25.0})
        for (const double f : {0.01, 0.5, 2.0, 12.0, 300.0})
            EXPECT_NEAR(f_distribution_sf(f, 2, d2), std::pow(d2 / (d2 + 2.0 * f), d2 / 2.0), 1e-13) << d2 << " " << f;
    EXPECT_DOUBLE_EQ(f_distribution_sf(0.0, 3, 7), 1.0);
    EXPECT_DOUBLE_EQ(f_distribution_sf(INFINITY, 3, 7), 0.0);
}

std::vector<SensitivityObservation> table(const std::vector<double>& params, const std::vector<std::vector<double>>& values) {
    std::vector<SensitivityObservation> obs;
    for (std::size_t l = 0; l < params.size(); ++l)
        for (std::size_t s = 0; s < values[l].size(); ++s) obs.push_back({params[l], 100 + s, values[l][s]});
    return obs;
}

TEST(Sensitivity, HandComputedAnova) {
    // Levels {2,3,4} {4,5,6} {6,7,8}: means 3 5 7, grand mean 5, SSB = 3 (4+0+4)
    // = 24 on 2 df, SSW = 3 * 2 = 6 on 6 df, F = 12 / 1 = 12,
    // p = (6 / (6 + 2*12))^3 = 0.008; range 4 -> relative change 0.8, pooled
    // sd 1 -> seed scatter 0.2, ratio 4.
    const auto obs = table({1e-3, 2e-3, 3e-3}, {{2, 3, 4}, {4, 5, 6}, {6, 7, 8}});
    const SensitivityRow r = sensitivity_row("bond.radius", "peak_shear_force_N", obs);
    EXPECT_EQ(r.levels, 3u);
    EXPECT_EQ(r.seeds, 3u);
    EXPECT_EQ(r.observations, 9u);
    EXPECT_DOUBLE_EQ(r.min_value, 1e-3);
    EXPECT_DOUBLE_EQ(r.max_value, 3e-3);
    EXPECT_NEAR(r.mean_at_min, 3.0, 1e-14);
    EXPECT_NEAR(r.mean_at_max, 7.0, 1e-14);
    EXPECT_NEAR(r.grand_mean, 5.0, 1e-14);
    EXPECT_NEAR(r.relative_change, 0.8, 1e-14);
    EXPECT_NEAR(r.signed_change, 0.8, 1e-14);
    EXPECT_NEAR(r.seed_scatter, 0.2, 1e-14);
    EXPECT_NEAR(r.ratio, 4.0, 1e-13);
    EXPECT_NEAR(r.f_statistic, 12.0, 1e-12);
    EXPECT_NEAR(r.p_value, 0.008, 1e-14);
    EXPECT_EQ(r.verdict, "significant");
}

// Unequal replicates (a failed case leaves a level one run short): levels
// {2, 3, 4} and {6, 8}, means 3 and 7. The grand mean is the mean of all five
// observations, 23 / 5 = 4.6, so SSB = 3 (1.6)^2 + 2 (2.4)^2 = 19.2 on 1 df,
// SSW = 2 + 2 = 4 on 3 df, F = 19.2 / (4/3) = 14.4; F(1, 3) is the square of
// Student's t on 3 df, so p = 2 (1 - T_3(sqrt 14.4)) = 0.0321194. The plain
// mean of the level means (5) would give SSB = 20 and F = 15.
TEST(Sensitivity, UnequalReplicatesUseTheWeightedGrandMean) {
    const auto obs = table({1.0, 2.0}, {{2, 3, 4}, {6, 8}});
    const SensitivityRow r = sensitivity_row("p", "m", obs);
    EXPECT_EQ(r.levels, 2u);
    EXPECT_EQ(r.observations, 5u);
    EXPECT_NEAR(r.grand_mean, 4.6, 1e-14);
    EXPECT_NEAR(r.mean_at_min, 3.0, 1e-14);
    EXPECT_NEAR(r.mean_at_max, 7.0, 1e-14);
    EXPECT_NEAR(r.f_statistic, 14.4, 1e-12);
    EXPECT_NEAR(r.p_value, 0.0321194160504, 1e-10);
    EXPECT_NEAR(r.seed_scatter, std::sqrt(4.0 / 3.0) / 4.6, 1e-14);
    EXPECT_NEAR(r.relative_change, 4.0 / 4.6, 1e-14);
}

TEST(Sensitivity, ClearEffectHasASmallPValue) {
    // Metric falls by 10 per level with +-1 seed scatter (fixed values), given
    // out of order: levels are grouped by value, the signed change is negative.
    std::vector<SensitivityObservation> obs = {
        {3e8, 1, 70.4}, {1e8, 1, 90.3}, {2e8, 2, 79.1}, {1e8, 2, 89.2}, {3e8, 2, 69.7},
        {2e8, 1, 80.8}, {1e8, 3, 90.6}, {2e8, 3, 80.2}, {3e8, 3, 70.9}, {4e8, 1, 60.5},
        {4e8, 2, 59.4}, {4e8, 3, 60.1}};
    const SensitivityRow r = sensitivity_row("material.shear_modulus", "peak_shear_force_N", obs);
    EXPECT_EQ(r.levels, 4u);
    EXPECT_EQ(r.seeds, 3u);
    EXPECT_LT(r.p_value, 1e-8);  // F ~ 1000 on (3, 8) df: p ~ 1e-10
    EXPECT_LT(r.signed_change, -0.3);
    EXPECT_NEAR(r.relative_change, -r.signed_change, 1e-12);  // monotonic: range = end-to-end change
    EXPECT_EQ(r.verdict, "significant");
}

TEST(Sensitivity, PureNoiseHasALargePValue) {
    // 4 levels x 5 seeds of the same distribution (uniform 100 +- 5 from a
    // fixed mt19937 stream): no effect. Under no effect p is uniform on
    // [0, 1]; this fixed draw gives F = 0.17, p = 0.92, so p > 0.5 checks the
    // computation on this data, not luck.
    std::mt19937 g(2024u);
    std::vector<SensitivityObservation> obs;
    for (int level = 0; level < 4; ++level)
        for (std::uint64_t seed = 0; seed < 5; ++seed)
            obs.push_back({0.1 * (level + 1), seed, 100.0 + 10.0 * (static_cast<double>(g()) / 4294967296.0 - 0.5)});
    const SensitivityRow r = sensitivity_row("contact.friction", "residual_force_N", obs);
    EXPECT_GT(r.p_value, 0.5);
    EXPECT_LT(r.f_statistic, 1.0);
    EXPECT_EQ(r.verdict, "negligible");
    EXPECT_LT(r.relative_change, 0.1);
}

TEST(Sensitivity, VerdictNeedsBothSignificanceAndSize) {
    // Detectable but small: 2 levels x 50 seeds, effect 0.6 against a scatter
    // of 1 (alternating +-1): t = 0.6 / sqrt(2/50) = 3, p ~ 0.003, but
    // ratio 0.6 < 2 -> "small": detected, but small next to one run's scatter.
    std::vector<SensitivityObservation> obs;
    for (std::uint64_t s = 0; s < 50; ++s) {
        const double e = (s % 2 == 0) ? 1.0 : -1.0;
        obs.push_back({1.0, s, 100.0 + e});
        obs.push_back({2.0, s, 100.6 + e});
    }
    SensitivityRow r = sensitivity_row("p", "m", obs);
    EXPECT_LT(r.p_value, 0.05);
    EXPECT_LT(r.ratio, 2.0);
    EXPECT_EQ(r.verdict, "small");
    // The floor is an option: with min_ratio 0.5 the same row is significant,
    // and with 0 every detected effect is.
    EXPECT_EQ(sensitivity_row("p", "m", obs, {0.05, 0.5}).verdict, "significant");
    EXPECT_EQ(sensitivity_verdict(r.p_value, r.ratio, {0.05, 0.0}), "significant");
    // Not detected is "negligible" whatever its ratio.
    EXPECT_EQ(sensitivity_verdict(0.2, 10.0, {}), "negligible");
    EXPECT_EQ(sensitivity_verdict(0.05, 10.0, {}), "negligible");  // p < alpha is strict
    // Large but not detectable: 2 x 2, ratio 2.47, F = ratio^2 = 6.125 on
    // (1, 2) df: p = 1 - sqrt(f / (2 + f)) = 0.1318.
    r = sensitivity_row("p", "m", table({1.0, 2.0}, {{10.0, 12.0}, {13.5, 15.5}}));
    EXPECT_NEAR(r.ratio, 3.5 / std::sqrt(2.0), 1e-12);
    EXPECT_NEAR(r.p_value, 1.0 - std::sqrt(6.125 / 8.125), 1e-12);
    EXPECT_EQ(r.verdict, "negligible");
    // A stricter alpha turns a significant row negligible.
    const auto hand = table({1.0, 2.0, 3.0}, {{2, 3, 4}, {4, 5, 6}, {6, 7, 8}});
    EXPECT_EQ(sensitivity_row("p", "m", hand, {0.005, 2.0}).verdict, "negligible");  // p = 0.008
    EXPECT_EQ(sensitivity_row("p", "m", hand, {0.05, 5.0}).verdict, "small");        // ratio 4 <= 5
}

TEST(Sensitivity, NoReplicationIsUndetermined) {
    // One seed per level: a 50 % change but no measure of the seed scatter.
    const auto obs = table({1.0, 2.0, 3.0}, {{100.0}, {125.0}, {150.0}});
    const SensitivityRow r = sensitivity_row("p", "m", obs);
    EXPECT_EQ(r.verdict, "undetermined");
    EXPECT_NEAR(r.relative_change, 0.4, 1e-14);  // 50 / 125
    EXPECT_TRUE(std::isnan(r.seed_scatter));
    EXPECT_TRUE(std::isnan(r.p_value));
    EXPECT_TRUE(std::isnan(r.ratio));
    // One level with replicates: no effect can be measured either.
    EXPECT_EQ(sensitivity_row("p", "m", table({1.0}, {{1.0, 2.0, 3.0}})).verdict, "undetermined");
}

TEST(Sensitivity, DegenerateSpreads) {
    // All values equal (uneven level sizes): no effect.
    SensitivityRow r = sensitivity_row("p", "m", table({1.0, 2.0}, {{0.1, 0.1, 0.1}, {0.1, 0.1}}));
    EXPECT_EQ(r.f_statistic, 0.0);
    EXPECT_EQ(r.p_value, 1.0);
    EXPECT_EQ(r.relative_change, 0.0);
    EXPECT_EQ(r.verdict, "negligible");
    // Levels differ, no scatter within: F infinite, significant.
    r = sensitivity_row("p", "m", table({1.0, 2.0}, {{5.0, 5.0}, {7.0, 7.0}}));
    EXPECT_TRUE(std::isinf(r.f_statistic));
    EXPECT_EQ(r.p_value, 0.0);
    EXPECT_EQ(r.verdict, "significant");
    // Grand mean 0: relative fields are NaN, the verdict still stands.
    r = sensitivity_row("p", "m", table({1.0, 2.0}, {{-2.0, -1.5}, {1.5, 2.0}}));
    EXPECT_TRUE(std::isnan(r.relative_change));
    EXPECT_EQ(r.verdict, "significant");
}

TEST(Sensitivity, InvalidInputsThrow) {
    EXPECT_THROW((void)sensitivity_row("p", "m", {}), std::invalid_argument);
    EXPECT_THROW((void)sensitivity_row("p", "m", {{1.0, 1, NAN}}), std::invalid_argument);
    const auto ok = table({1.0, 2.0}, {{1.0, 2.0}, {3.0, 4.0}});
    EXPECT_THROW((void)sensitivity_row("p", "m", ok, {0.0, 2.0}), std::invalid_argument);
    EXPECT_THROW((void)sensitivity_row("p", "m", ok, {0.05, -1.0}), std::invalid_argument);
}

TEST(Sensitivity, NormalQuantileTabulated) {
    // Tables give z to 6 decimals: z_0.975 = 1.959964, z_0.8 = 0.841621, so
    // they are met to their rounding (5e-7); a tolerance of 1e-6.
    EXPECT_NEAR(normal_quantile(0.975), 1.959964, 1e-6);
    EXPECT_NEAR(normal_quantile(0.8), 0.841621, 1e-6);
    // More digits (the inverse of erfc to double precision, e.g. R's qnorm):
    // held to 1e-12.
    EXPECT_NEAR(normal_quantile(0.975), 1.959963984540054, 1e-12);
    EXPECT_NEAR(normal_quantile(0.8), 0.8416212335729143, 1e-12);
    EXPECT_NEAR(normal_quantile(0.995), 2.5758293035489, 1e-12);   // upper tail region (p > 0.97575)
    EXPECT_NEAR(normal_quantile(0.999), 3.090232306167813, 1e-12);
    EXPECT_NEAR(normal_quantile(0.01), -2.3263478740408408, 1e-12);  // lower tail region
    EXPECT_NEAR(normal_quantile(1e-10), -6.361340902404056, 1e-10);
    EXPECT_EQ(normal_quantile(0.5), 0.0);
    for (const double p : {1e-8, 0.001, 0.02425, 0.1, 0.3, 0.6, 0.9, 0.97575, 0.9999}) {
        EXPECT_NEAR(normal_quantile(p), -normal_quantile(1.0 - p), 1e-9 * (1.0 + std::abs(normal_quantile(p)))) << p;
        EXPECT_NEAR(0.5 * std::erfc(-normal_quantile(p) / std::sqrt(2.0)), p, 1e-14 + 1e-12 * p) << p;
    }
    for (const double p : std::vector<double>{0.0, 1.0, -0.1, 1.5, std::nan("")}) EXPECT_THROW((void)normal_quantile(p), std::invalid_argument) << p;
}

TEST(Sensitivity, MinimumDetectableDifferenceFormula) {
    // (z_0.975 + z_0.8) = 2.801585218112968; sd 1, n 2: 2.801585 * sqrt(2 / 2).
    const double z = 1.959963984540054 + 0.8416212335729143;
    EXPECT_NEAR(minimum_detectable_difference(1.0, 2.0, 0.05), z, 1e-12);
    EXPECT_NEAR(minimum_detectable_difference(1.0, 2.0, 0.05, 0.8), z, 1e-12);
    // The sd enters linearly and the seeds per level as 1 / sqrt(n): dropping
    // either from the formula breaks these.
    EXPECT_NEAR(minimum_detectable_difference(3.0, 2.0, 0.05), 3.0 * z, 1e-12);
    EXPECT_NEAR(minimum_detectable_difference(1.0, 8.0, 0.05), 0.5 * z, 1e-12);
    EXPECT_NEAR(minimum_detectable_difference(2.5, 18.0, 0.05), 2.5 * z / 3.0, 1e-12);
    EXPECT_EQ(minimum_detectable_difference(0.0, 3.0, 0.05), 0.0);
    // alpha 0.01, power 0.9: z_0.995 + z_0.9 = 2.5758293035489 + 1.2815515655446004
    EXPECT_NEAR(minimum_detectable_difference(1.0, 2.0, 0.01, 0.9), 2.5758293035489 + 1.2815515655446004, 1e-12);
    EXPECT_THROW((void)minimum_detectable_difference(-1.0, 3.0, 0.05), std::invalid_argument);
    EXPECT_THROW((void)minimum_detectable_difference(1.0, 0.0, 0.05), std::invalid_argument);
    EXPECT_THROW((void)minimum_detectable_difference(1.0, 3.0, 0.0), std::invalid_argument);
    EXPECT_THROW((void)minimum_detectable_difference(1.0, 3.0, 0.05, 1.0), std::invalid_argument);
}

TEST(Sensitivity, MinimumDetectableEffectHandComputed) {
    // The table of HandComputedAnova: pooled sd 1, 3 seeds per level, grand
    // mean 5: MDE = 2.801585218 * 1 * sqrt(2/3) = 2.287484752 (45.75 % of 5).
    const SensitivityRow r = sensitivity_row("p", "m", table({1e-3, 2e-3, 3e-3}, {{2, 3, 4}, {4, 5, 6}, {6, 7, 8}}));
    EXPECT_NEAR(r.min_detectable_effect, 2.287484751766896, 1e-9);
    EXPECT_NEAR(r.min_detectable_effect_rel, 2.287484751766896 / 5.0, 1e-10);
    // Same means, the seeds doubled in spread: sd 2, MDE doubles.
    const SensitivityRow wide = sensitivity_row("p", "m", table({1e-3, 2e-3, 3e-3}, {{1, 3, 5}, {3, 5, 7}, {5, 7, 9}}));
    EXPECT_NEAR(wide.min_detectable_effect, 2.0 * 2.287484751766896, 1e-9);
    // Same sd (1), 12 seeds per level instead of 3: MDE halves (sqrt(2/12) = sqrt(2/3) / 2).
    std::vector<double> lo, mid, hi;
    for (int i = 0; i < 4; ++i)
        for (const double d : {-1.0, 0.0, 1.0}) {
            lo.push_back(3.0 + d);
            mid.push_back(5.0 + d);
            hi.push_back(7.0 + d);
        }
    const SensitivityRow many = sensitivity_row("p", "m", table({1e-3, 2e-3, 3e-3}, {lo, mid, hi}));
    // pooled sd with 12 per level: SSW = 3 * 4 * 2 = 24 on 33 dof
    const double sd12 = std::sqrt(24.0 / 33.0);
    EXPECT_NEAR(many.min_detectable_effect, 2.801585218112968 * sd12 * std::sqrt(2.0 / 12.0), 1e-9);
    EXPECT_LT(many.min_detectable_effect, 0.5 * r.min_detectable_effect);
    // Unequal levels {2,3,4} {6,8}: the smallest level (2 runs) sets n; SSW = 2 + 2
    // on 3 dof, sd = sqrt(4/3): MDE = 2.801585218 * sqrt(4/3) * sqrt(2/2) = 3.234991960.
    const SensitivityRow u = sensitivity_row("p", "m", table({1.0, 2.0}, {{2, 3, 4}, {6, 8}}));
    EXPECT_NEAR(u.min_detectable_effect, 3.234991959670397, 1e-9);
    // A stricter alpha and a higher power widen it: z_0.995 + z_0.9 over z_0.975 + z_0.8.
    const SensitivityRow strict =
        sensitivity_row("p", "m", table({1e-3, 2e-3, 3e-3}, {{2, 3, 4}, {4, 5, 6}, {6, 7, 8}}), {0.01, 2.0, 0.9});
    EXPECT_NEAR(strict.min_detectable_effect, (2.5758293035489 + 1.2815515655446004) * std::sqrt(2.0 / 3.0), 1e-9);
    // No replication: undefined.
    const SensitivityRow none = sensitivity_row("p", "m", table({1.0, 2.0}, {{1.0}, {2.0}}));
    EXPECT_TRUE(std::isnan(none.min_detectable_effect));
    EXPECT_TRUE(std::isnan(none.min_detectable_effect_rel));
    EXPECT_THROW((void)sensitivity_row("p", "m", table({1.0, 2.0}, {{1, 2}, {3, 4}}), {0.05, 2.0, 1.0}),
                 std::invalid_argument);
}

TEST(Sensitivity, CsvFields) {
    const auto header = sensitivity_csv_header();
    const SensitivityRow r =
        sensitivity_row("bond.radius", "peak_shear_force_N", table({1e-3, 2e-3, 3e-3}, {{2, 3, 4}, {4, 5, 6}, {6, 7, 8}}));
    const auto fields = sensitivity_csv_fields(r);
    ASSERT_EQ(fields.size(), header.size());
    auto field = [&](const std::string& name) {
        for (std::size_t i = 0; i < header.size(); ++i)
            if (header[i] == name) return fields[i];
        ADD_FAILURE() << "no column " << name;
        return std::string();
    };
    EXPECT_EQ(field("parameter"), "bond.radius");
    EXPECT_EQ(field("levels"), "3");
    EXPECT_EQ(field("parameter_min"), "0.001");
    EXPECT_EQ(std::stod(field("relative_change_pct")), 80.0);
    EXPECT_NEAR(std::stod(field("seed_scatter_pct")), 20.0, 1e-12);
    EXPECT_NEAR(std::stod(field("min_detectable_effect_metric_unit")), 2.287484751766896, 1e-9);
    EXPECT_NEAR(std::stod(field("min_detectable_effect_pct")), 100.0 * 2.287484751766896 / 5.0, 1e-8);
    EXPECT_EQ(field("f_statistic"), "12");
    EXPECT_EQ(field("verdict"), "significant");
    // NaN -> empty field, text with a comma -> quoted
    const SensitivityRow u = sensitivity_row("a,b", "m", table({1.0, 2.0}, {{1.0}, {2.0}}));
    const auto uf = sensitivity_csv_fields(u);
    EXPECT_EQ(uf[0], "\"a,b\"");
    for (std::size_t i = 0; i < header.size(); ++i) {
        if (header[i] == "p_value" || header[i] == "seed_scatter_pct" ||
            header[i] == "min_detectable_effect_metric_unit" || header[i] == "min_detectable_effect_pct") {
            EXPECT_EQ(uf[i], "") << header[i];
        }
    }
}

}  // namespace
}  // namespace shearlab
