// Sampling a posterior over the calibration parameters in the unit cube, and
// what a calibration reports from it: intervals, correlation, identifiability.
//
// The density is known up to a constant, log p(u) (a flat prior on the cube
// times the likelihood the calibrator builds from its surrogate). It is
// sampled by adaptive importance sampling (Cappe et al. 2004, population
// Monte Carlo): stage 0 draws uniformly in the cube; each next stage draws
// from the defensive mixture (Hesterberg 1995)
//     q(u) = 0.9 N(m, 4 C + s_k^2 I) restricted to the cube + 0.1 uniform,
// m and C the weighted mean and covariance of the stage before, s_k a floor
// of 0.05 / 4^k (so a posterior much narrower than the cube is found in a
// few stages), until the effective sample size ESS = (sum w)^2 / sum w^2
// reaches min_ess. The uniform part keeps the weights p / q bounded in the
// tails. The normalisation of the restricted normal is estimated from its
// acceptance rate.
//
// Reported per parameter (unit coordinates; the caller maps them back): the
// weighted median and the central `level` interval (weighted quantiles), and
// "identified" when that interval spans at most `identifiable_fraction` of the
// bounds: a flat posterior spans `level` of them (0.9), so an interval over
// 0.6 of the bounds says the data hardly constrain the parameter and its
// value would be a false precision. An interval ending within 1 % of a bound
// is flagged at that bound (the bounds, not the data, close it).
#pragma once

#include <cstddef>
#include <cstdint>
#include <functional>
#include <vector>

#include "core/eigen_dense.hpp"

namespace shearlab {

struct PosteriorOptions {
    std::size_t samples = 4096;  // per stage
    int max_stages = 6;
    double min_ess = 400.0;
    double level = 0.9;
    double identifiable_fraction = 0.6;
    std::size_t draws = 1000;  // resampled draws returned (for propagation)
    std::uint64_t seed = 1;
};

struct ParameterInterval {
    double median = 0.0;  // unit coordinates
    double lower = 0.0;
    double upper = 1.0;
    double fraction = 1.0;  // upper - lower
    bool identified = false;
    bool at_lower_bound = false;
    bool at_upper_bound = false;
};

struct PosteriorSummary {
    std::vector<ParameterInterval> intervals;
    Eigen::VectorXd mean;         // unit coordinates
    Eigen::MatrixXd covariance;   // unit coordinates
    Eigen::MatrixXd correlation;
    double ess = 0.0;
    int stages = 0;
    std::vector<Eigen::VectorXd> draws;  // equally weighted (systematic resampling)
};

// log_density: unnormalised log p(u) for u in [0, 1]^d (-inf allowed).
// std::invalid_argument for d == 0 or an option out of range;
// std::runtime_error when every sample has zero density.
[[nodiscard]] PosteriorSummary sample_posterior(const std::function<double(const Eigen::VectorXd&)>& log_density,
                                                std::size_t d, const PosteriorOptions& opt);

// An equal mixture of the normalised posteriors of several densities over
// the same cube (each sampled as above, its weights summing to 1 / m): for
// two approximations of one likelihood whose failures differ, the mixture's
// interval is narrow only where both are. Exceptions as sample_posterior.
[[nodiscard]] PosteriorSummary sample_posterior_mixture(
    const std::vector<std::function<double(const Eigen::VectorXd&)>>& log_densities, std::size_t d,
    const PosteriorOptions& opt);

// The q-quantile of weighted values (weights >= 0, not all 0): the smallest
// value whose cumulative weight reaches q of the total.
[[nodiscard]] double weighted_quantile(const std::vector<double>& values, const std::vector<double>& weights,
                                       double q);

}  // namespace shearlab
