// Gaussian-process regression with a noise term: the surrogate of a noisy,
// expensive objective (a DEM misfit whose value changes with the packing seed).
//
// Model (Rasmussen & Williams 2006, "Gaussian Processes for Machine
// Learning", ch. 2 and 5): observations y_i = f(x_i) + e_i, e_i ~ N(0, s_n^2),
// f ~ GP(m, k), on inputs x in the unit cube [0, 1]^d. y is standardised
// (z = (y - mean(y)) / sd(y)), the prior mean is m = 0 in z, and the kernel is
// the anisotropic Matern 5/2
//     k(x, x') = s_f^2 (1 + sqrt5 r + 5 r^2 / 3) exp(-sqrt5 r),
//     r^2 = sum_k (x_k - x'_k)^2 / l_k^2,
// twice differentiable (a misfit surface is smooth, but the squared
// exponential's infinite smoothness makes it overconfident between points).
// A long length scale l_k says the objective hardly changes along x_k.
//
// Posterior of the latent f at x* (eq. 2.25-2.26 of R&W):
//     mean  k*^T (K + s_n^2 I)^-1 z,   var  k(x*, x*) - k*^T (K + s_n^2 I)^-1 k*
// returned in the units of y. The hyperparameters (l_1..l_d, s_f^2, s_n^2)
// maximise the log marginal likelihood (eq. 5.8)
//     log p(z | X) = -z^T Ky^-1 z / 2 - sum log diag(L) - n/2 log 2 pi,
// Ky = L L^T, over log-parameters in bounds, by NLopt's BOBYQA from a fixed
// start and `restarts` further starts drawn from a seeded generator. The
// noise is either fitted (with a floor that keeps Ky well conditioned) or
// fixed (a variance the caller knows from seed replicates).
#pragma once

#include <cstddef>
#include <cstdint>
#include <optional>
#include <vector>

#include "core/eigen_dense.hpp"

namespace shearlab {

struct GpOptions {
    std::optional<double> fixed_noise_variance;  // in units of y^2; nullopt: fitted
    double min_noise_fraction = 1e-6;  // floor of s_n^2 / var(y) when fitted
    double max_noise_fraction = 1.0;   // ceiling of s_n^2 / var(y) when fitted
    double min_length = 0.03;          // bounds of every l_k (unit-cube lengths)
    double max_length = 20.0;
    int restarts = 3;
    int max_evaluations = 400;  // per start
    std::uint64_t seed = 1;
};

struct GpHyperparameters {
    std::vector<double> length_scales;
    double signal_variance = 1.0;  // s_f^2, standardised units
    double noise_variance = 1e-2;  // s_n^2, standardised units
};

struct GpPrediction {
    double mean = 0.0;
    double variance = 0.0;  // of the latent f, units of y^2
};

class GaussianProcess {
public:
    // Fits the hyperparameters. X: n x d (rows in [0, 1]^d), y: n values;
    // n >= 2 and y not all equal. std::invalid_argument otherwise.
    [[nodiscard]] static GaussianProcess fit(const Eigen::MatrixXd& X, const Eigen::VectorXd& y, const GpOptions& opt);
    // Given hyperparameters, no fitting; standardisation from y.
    GaussianProcess(const Eigen::MatrixXd& X, const Eigen::VectorXd& y, const GpHyperparameters& h);

    [[nodiscard]] GpPrediction predict(const Eigen::VectorXd& x) const;
    [[nodiscard]] double predict_mean(const Eigen::VectorXd& x) const;
    // The same hyperparameters and standardisation with one more observation
    // (the "kriging believer" of a batch: Ginsbourger et al. 2010).
    [[nodiscard]] GaussianProcess with_observation(const Eigen::VectorXd& x, double y) const;

    [[nodiscard]] const GpHyperparameters& hyperparameters() const { return h_; }
    [[nodiscard]] double noise_variance() const { return h_.noise_variance * scale_ * scale_; }  // units of y^2
    [[nodiscard]] double log_marginal_likelihood() const { return lml_; }
    [[nodiscard]] const Eigen::MatrixXd& inputs() const { return X_; }
    [[nodiscard]] const Eigen::VectorXd& outputs() const { return y_; }

    // log p(z | X) for given hyperparameters (NaN-free: -inf when Ky is not
    // positive definite), exposed for the tests.
    [[nodiscard]] static double log_marginal_likelihood(const Eigen::MatrixXd& X, const Eigen::VectorXd& z,
                                                        const GpHyperparameters& h);

private:
    GaussianProcess(const Eigen::MatrixXd& X, const Eigen::VectorXd& y, const GpHyperparameters& h, double mean,
                    double scale);
    void factorise();
    [[nodiscard]] Eigen::VectorXd cross_kernel(const Eigen::VectorXd& x) const;

    Eigen::MatrixXd X_;
    Eigen::VectorXd y_;
    GpHyperparameters h_;
    double mean_ = 0.0, scale_ = 1.0;
    Eigen::LLT<Eigen::MatrixXd> llt_;
    Eigen::VectorXd alpha_;  // Ky^-1 z
    double lml_ = 0.0;
};

// The Matern 5/2 kernel value for squared scaled distance r2.
[[nodiscard]] double matern52(double r2, double signal_variance);

}  // namespace shearlab
