// The calibration's building blocks without a simulator: the unit-cube map
// and the Latin hypercube, the Gaussian process against closed forms and an
// analytic quadratic, expected improvement, and the posterior sampler against
// analytic densities.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <numbers>
#include <random>
#include <vector>

#include "core/eigen_dense.hpp"

#include "study/calibration/acquisition.hpp"
#include "study/calibration/gaussian_process.hpp"
#include "study/calibration/parameter_space.hpp"
#include "study/calibration/posterior.hpp"

namespace shearlab {
namespace {

// Gaussian numbers from the raw std::mt19937_64 output (portable).
double gauss(std::mt19937_64& g) {
    const double a = std::max(unit_uniform(g()), 1e-300), b = unit_uniform(g());
    return std::sqrt(-2.0 * std::log(a)) * std::cos(2.0 * std::numbers::pi * b);
}

TEST(ParameterSpace, LinearAndLogMaps) {
    const CalibrationParameter lin{"mu", 0.2, 0.8, ParameterScale::linear, "-"};
    EXPECT_DOUBLE_EQ(lin.to_unit(0.5), 0.5);
    EXPECT_DOUBLE_EQ(lin.from_unit(0.25), 0.35);
    const CalibrationParameter lg{"G", 1e6, 1e8, ParameterScale::log, "Pa"};
    EXPECT_NEAR(lg.from_unit(0.5), 1e7, 1e-6);  // the geometric mean
    EXPECT_NEAR(lg.to_unit(1e7), 0.5, 1e-15);
    EXPECT_NEAR(lg.from_unit(lg.to_unit(3.3e6)), 3.3e6, 1e-6);
    const CalibrationParameter bad{"G", 0.0, 1e8, ParameterScale::log, "Pa"};
    EXPECT_THROW(bad.validate(), std::invalid_argument);
    const CalibrationParameter flipped{"mu", 0.8, 0.2, ParameterScale::linear, "-"};
    EXPECT_THROW(flipped.validate(), std::invalid_argument);
}

TEST(ParameterSpace, LatinHypercubeHasOnePointPerStratum) {
    const std::size_t n = 12, d = 3;
    const auto pts = latin_hypercube(n, d, 42);
    ASSERT_EQ(pts.size(), n);
    for (std::size_t k = 0; k < d; ++k) {
        std::vector<int> count(n, 0);
        for (const auto& p : pts) {
            ASSERT_GE(p[k], 0.0);
            ASSERT_LT(p[k], 1.0);
            ++count[static_cast<std::size_t>(p[k] * static_cast<double>(n))];
        }
        for (int c : count) EXPECT_EQ(c, 1);
    }
    EXPECT_EQ(latin_hypercube(n, d, 42), pts);  // a seed fixes the design
    EXPECT_NE(latin_hypercube(n, d, 43), pts);
}

// With given hyperparameters the posterior is the closed form: for two points
// the 2 x 2 inverse is written out here.
TEST(GaussianProcess, TwoPointPosteriorMatchesClosedForm) {
    Eigen::MatrixXd X(2, 1);
    X << 0.2, 0.6;
    Eigen::VectorXd y(2);
    y << 1.0, 3.0;  // standardised: z = (-1, 1), mean 2, sd 1
    const GpHyperparameters h{{0.5}, 1.5, 0.2};
    const GaussianProcess gp(X, y, h);
    const double k12 = matern52(0.16 / 0.25, 1.5);
    const double a = 1.5 + 0.2, det = a * a - k12 * k12;
    // (K + s_n^2 I)^-1 = [a, -k12; -k12, a] / det; alpha = inv z.
    const double al1 = (a * -1.0 - k12 * 1.0) / det, al2 = (-k12 * -1.0 + a * 1.0) / det;
    for (double xs : {0.2, 0.45, 0.9}) {
        const double k1 = matern52((xs - 0.2) * (xs - 0.2) / 0.25, 1.5);
        const double k2 = matern52((xs - 0.6) * (xs - 0.6) / 0.25, 1.5);
        const double mean = 2.0 + k1 * al1 + k2 * al2;
        const double var = 1.5 - (k1 * (a * k1 - k12 * k2) + k2 * (-k12 * k1 + a * k2)) / det;
        Eigen::VectorXd q(1);
        q << xs;
        const GpPrediction p = gp.predict(q);
        EXPECT_NEAR(p.mean, mean, 1e-12) << xs;
        EXPECT_NEAR(p.variance, var, 1e-12) << xs;
    }
    // With noise the mean at a training point is pulled toward the prior
    // mean, and the latent variance there is below the noise variance.
    Eigen::VectorXd q(1);
    q << 0.2;
    const GpPrediction p = gp.predict(q);
    EXPECT_GT(p.mean, 1.0);
    EXPECT_LT(p.variance, 0.2);
    EXPECT_GT(p.variance, 0.0);
}

// f(u) = (u0 - 0.3)^2 + 2 (u1 - 0.7)^2 + noise of sd 0.01 on 30 design points.
struct QuadraticData {
    Eigen::MatrixXd X;
    Eigen::VectorXd y;
};
QuadraticData quadratic(std::size_t n, double noise_sd, std::uint64_t seed) {
    const auto pts = latin_hypercube(n, 2, seed);
    std::mt19937_64 g(seed + 1);
    QuadraticData q{Eigen::MatrixXd(static_cast<Eigen::Index>(n), 2), Eigen::VectorXd(static_cast<Eigen::Index>(n))};
    for (std::size_t i = 0; i < n; ++i) {
        const auto ii = static_cast<Eigen::Index>(i);
        q.X(ii, 0) = pts[i][0];
        q.X(ii, 1) = pts[i][1];
        q.y(ii) = std::pow(pts[i][0] - 0.3, 2) + 2.0 * std::pow(pts[i][1] - 0.7, 2) + noise_sd * gauss(g);
    }
    return q;
}

TEST(GaussianProcess, RecoversTheOptimumOfANoisyQuadratic) {
    const QuadraticData q = quadratic(30, 0.01, 5);
    const GaussianProcess gp = GaussianProcess::fit(q.X, q.y, GpOptions{});
    const Eigen::VectorXd u = minimise_posterior_mean(gp, AcquisitionOptions{});
    // The noise moves a quadratic's fitted minimum by about sd / (curvature *
    // spread) ~ 0.01 / (2 * 0.3) ~ 0.02 per coordinate; 0.05 is 2.5 of that.
    EXPECT_NEAR(u(0), 0.3, 0.05);
    EXPECT_NEAR(u(1), 0.7, 0.05);
    // The fitted noise sd is of the order of the true 0.01 (a factor 3 either
    // way: 30 points estimate a variance to about +-25 %, and the kernel
    // absorbs part of it).
    const double sd = std::sqrt(gp.noise_variance());
    EXPECT_GT(sd, 0.01 / 3.0);
    EXPECT_LT(sd, 0.01 * 3.0);
    // Maximum likelihood: better than the optimiser's fixed start.
    const Eigen::VectorXd z = (q.y.array() - q.y.mean()) / std::sqrt((q.y.array() - q.y.mean()).square().mean());
    EXPECT_GE(gp.log_marginal_likelihood(), GaussianProcess::log_marginal_likelihood(q.X, z, {{0.3, 0.3}, 1.0, 0.01}));
}

TEST(GaussianProcess, FixedNoiseIsKept) {
    const QuadraticData q = quadratic(20, 0.01, 9);
    GpOptions o;
    o.fixed_noise_variance = 4e-4;
    const GaussianProcess gp = GaussianProcess::fit(q.X, q.y, o);
    EXPECT_NEAR(gp.noise_variance(), 4e-4, 1e-12);
}

TEST(GaussianProcess, KrigingBelieverRemovesTheVarianceAtThePoint) {
    const QuadraticData q = quadratic(12, 0.0, 3);
    const GaussianProcess gp = GaussianProcess::fit(q.X, q.y, GpOptions{});
    Eigen::VectorXd x(2);
    x << 0.95, 0.05;
    const GpPrediction before = gp.predict(x);
    const GaussianProcess b = gp.with_observation(x, before.mean);
    const GpPrediction after = b.predict(x);
    EXPECT_NEAR(after.mean, before.mean, 1e-6 * (1.0 + std::abs(before.mean)));
    EXPECT_LT(after.variance, 0.1 * before.variance);
}

TEST(Acquisition, ExpectedImprovementClosedForm) {
    // mu = incumbent: EI = s phi(0) = s / sqrt(2 pi).
    EXPECT_NEAR(expected_improvement({1.0, 0.04}, 1.0), 0.2 / std::sqrt(2.0 * std::numbers::pi), 1e-15);
    // No variance: the plain improvement.
    EXPECT_DOUBLE_EQ(expected_improvement({0.5, 0.0}, 1.0), 0.5);
    EXPECT_DOUBLE_EQ(expected_improvement({1.5, 0.0}, 1.0), 0.0);
    // t = 1: (b - mu) Phi(1) + s phi(1), Phi(1) = 0.841344746, phi(1) = 0.241970725.
    EXPECT_NEAR(expected_improvement({0.0, 1.0}, 1.0), 0.841344746 + 0.241970725, 1e-8);
}

TEST(Acquisition, BatchPointsAreDistinct) {
    const QuadraticData q = quadratic(10, 0.0, 11);
    const GaussianProcess gp = GaussianProcess::fit(q.X, q.y, GpOptions{});
    const BatchProposal b = propose_batch(gp, 3, AcquisitionOptions{});
    ASSERT_EQ(b.points.size(), 3u);
    for (std::size_t i = 0; i < 3; ++i)
        for (std::size_t j = 0; j < i; ++j) EXPECT_GT((b.points[i] - b.points[j]).norm(), 1e-3);
}

// A correlated Gaussian well inside the cube: intervals mean +- 1.645 sd.
TEST(Posterior, GaussianIntervalsAndCorrelation) {
    const double m0 = 0.4, m1 = 0.6, s0 = 0.02, s1 = 0.05, rho = 0.5;
    const auto logp = [&](const Eigen::VectorXd& u) {
        const double a = (u(0) - m0) / s0, b = (u(1) - m1) / s1;
        return -(a * a - 2.0 * rho * a * b + b * b) / (2.0 * (1.0 - rho * rho));
    };
    const PosteriorSummary s = sample_posterior(logp, 2, PosteriorOptions{});
    EXPECT_GE(s.ess, 400.0);
    // A 5 % quantile from ESS >= 400 weighted samples has a standard error of
    // sqrt(0.05 * 0.95 / ESS) / phi(1.645) sd = 0.11 sd: 0.35 sd is 3 of them.
    EXPECT_NEAR(s.intervals[0].lower, m0 - 1.645 * s0, 0.35 * s0);
    EXPECT_NEAR(s.intervals[0].upper, m0 + 1.645 * s0, 0.35 * s0);
    EXPECT_NEAR(s.intervals[1].lower, m1 - 1.645 * s1, 0.35 * s1);
    EXPECT_NEAR(s.intervals[1].upper, m1 + 1.645 * s1, 0.35 * s1);
    EXPECT_NEAR(s.intervals[0].median, m0, 0.2 * s0);
    // A correlation from ESS >= 400 has a standard error (1 - rho^2)/sqrt(ESS) <= 0.04.
    EXPECT_NEAR(s.correlation(0, 1), rho, 0.12);
    EXPECT_TRUE(s.intervals[0].identified);
    EXPECT_TRUE(s.intervals[1].identified);
    EXPECT_EQ(s.draws.size(), 1000u);
}

TEST(Posterior, FlatDirectionIsNotIdentified) {
    const auto logp = [](const Eigen::VectorXd& u) { return -0.5 * std::pow((u(0) - 0.5) / 0.03, 2); };
    const PosteriorSummary s = sample_posterior(logp, 2, PosteriorOptions{});
    EXPECT_TRUE(s.intervals[0].identified);
    EXPECT_FALSE(s.intervals[1].identified);
    // A uniform marginal's central 90 % spans 0.9 of the bounds (+-0.03 for the
    // sampling error of two quantiles from ESS >= 400).
    EXPECT_NEAR(s.intervals[1].fraction, 0.9, 0.03);
    EXPECT_TRUE(s.intervals[1].at_lower_bound || s.intervals[1].lower < 0.08);
}

// The equal mixture of two normalised posteriors, whatever their own
// normalisations (the log densities are given up to different constants).
// Two narrow Gaussians at 0.3 and 0.7 (sd 0.02): each holds half the mass,
// so the mixture's 5 % quantile is the first's 10 % quantile,
// 0.3 - 1.2816 * 0.02 = 0.2744, and its 95 % the second's 90 %, 0.7256.
// A Gaussian (sd 0.01 at 0.5) mixed with a flat density: P(u < x) =
// x / 2 below 0.47, so the 90 % interval is 0.1-0.9 and the parameter is not
// identified, as the flat half says. Tolerance 0.01: the sampling error of a
// quantile from ESS >= 400 per component in the tails of one component.
TEST(Posterior, EqualMixtureOfTwoPosteriors) {
    const auto a = [](const Eigen::VectorXd& u) { return 50.0 - 0.5 * std::pow((u(0) - 0.3) / 0.02, 2); };
    const auto b = [](const Eigen::VectorXd& u) { return -3.0 - 0.5 * std::pow((u(0) - 0.7) / 0.02, 2); };
    const PosteriorSummary m = sample_posterior_mixture({a, b}, 1, PosteriorOptions{});
    EXPECT_NEAR(m.intervals[0].lower, 0.3 - 1.2816 * 0.02, 0.01);
    EXPECT_NEAR(m.intervals[0].upper, 0.7 + 1.2816 * 0.02, 0.01);
    EXPECT_NEAR(m.mean(0), 0.5, 0.01);
    const auto narrow = [](const Eigen::VectorXd& u) { return -0.5 * std::pow((u(0) - 0.5) / 0.01, 2); };
    const auto flat = [](const Eigen::VectorXd&) { return 0.0; };
    const PosteriorSummary f = sample_posterior_mixture({narrow, flat}, 1, PosteriorOptions{});
    EXPECT_NEAR(f.intervals[0].lower, 0.1, 0.02);
    EXPECT_NEAR(f.intervals[0].upper, 0.9, 0.02);
    EXPECT_FALSE(f.intervals[0].identified);
    // One density alone is its own posterior.
    const PosteriorSummary one = sample_posterior_mixture({narrow}, 1, PosteriorOptions{});
    EXPECT_NEAR(one.intervals[0].upper - one.intervals[0].lower, 2 * 1.645 * 0.01, 0.003);
    EXPECT_THROW((void)sample_posterior_mixture({}, 1, PosteriorOptions{}), std::invalid_argument);
}

TEST(Posterior, VeryNarrowPeakIsFound) {
    // sd 0.002 of the cube: the uniform stage sees ~1 useful sample, the
    // adaptive stages must shrink onto it.
    const auto logp = [](const Eigen::VectorXd& u) {
        return -0.5 * (std::pow((u(0) - 0.71) / 0.002, 2) + std::pow((u(1) - 0.33) / 0.002, 2));
    };
    const PosteriorSummary s = sample_posterior(logp, 2, PosteriorOptions{});
    EXPECT_GE(s.ess, 400.0);
    EXPECT_NEAR(s.intervals[0].upper - s.intervals[0].lower, 2 * 1.645 * 0.002, 0.35 * 2 * 0.002);
    EXPECT_NEAR(s.intervals[1].median, 0.33, 0.001);
}

TEST(Posterior, WeightedQuantile) {
    EXPECT_DOUBLE_EQ(weighted_quantile({3.0, 1.0, 2.0}, {1.0, 1.0, 2.0}, 0.5), 2.0);
    EXPECT_DOUBLE_EQ(weighted_quantile({3.0, 1.0, 2.0}, {1.0, 1.0, 2.0}, 0.2), 1.0);
    EXPECT_DOUBLE_EQ(weighted_quantile({3.0, 1.0, 2.0}, {1.0, 1.0, 2.0}, 0.9), 3.0);
}

}  // namespace
}  // namespace shearlab
