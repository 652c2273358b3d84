#include "study/calibration/gaussian_process.hpp"

#include <cmath>
#include <limits>
#include <numbers>
#include <random>
#include <stdexcept>

#include "study/calibration/nlopt_minimize.hpp"
#include "study/calibration/parameter_space.hpp"

namespace shearlab {
namespace {

Eigen::MatrixXd kernel_matrix(const Eigen::MatrixXd& X, const GpHyperparameters& h) {
    const Eigen::Index n = X.rows(), d = X.cols();
    Eigen::MatrixXd K(n, n);
    for (Eigen::Index i = 0; i < n; ++i) {
        for (Eigen::Index j = 0; j <= i; ++j) {
            double r2 = 0.0;
            for (Eigen::Index k = 0; k < d; ++k) {
                const double t = (X(i, k) - X(j, k)) / h.length_scales[static_cast<std::size_t>(k)];
                r2 += t * t;
            }
            K(i, j) = K(j, i) = matern52(r2, h.signal_variance);
        }
        K(i, i) += h.noise_variance;
    }
    return K;
}

void check_data(const Eigen::MatrixXd& X, const Eigen::VectorXd& y) {
    if (X.rows() < 2 || X.rows() != y.size() || X.cols() < 1)
        throw std::invalid_argument("GaussianProcess: at least 2 observations, one row of X per value of y");
    if (!X.allFinite() || !y.allFinite()) throw std::invalid_argument("GaussianProcess: non-finite input or output");
}

double standard_deviation(const Eigen::VectorXd& y) {
    const double m = y.mean();
    return std::sqrt((y.array() - m).square().sum() / static_cast<double>(y.size()));
}

}  // namespace

double matern52(double r2, double signal_variance) {
    const double r = std::sqrt(5.0 * r2);
    return signal_variance * (1.0 + r + r * r / 3.0) * std::exp(-r);
}

double GaussianProcess::log_marginal_likelihood(const Eigen::MatrixXd& X, const Eigen::VectorXd& z,
                                                const GpHyperparameters& h) {
    const Eigen::LLT<Eigen::MatrixXd> llt(kernel_matrix(X, h));
    if (llt.info() != Eigen::Success) return -std::numeric_limits<double>::infinity();
    const Eigen::VectorXd a = llt.solve(z);
    const double logdet_half = llt.matrixLLT().diagonal().array().log().sum();
    const double v = -0.5 * z.dot(a) - logdet_half - 0.5 * static_cast<double>(z.size()) * std::log(2.0 * std::numbers::pi);
    return std::isfinite(v) ? v : -std::numeric_limits<double>::infinity();
}

GaussianProcess::GaussianProcess(const Eigen::MatrixXd& X, const Eigen::VectorXd& y, const GpHyperparameters& h)
    : X_(X), y_(y), h_(h) {
    check_data(X, y);
    mean_ = y.mean();
    scale_ = standard_deviation(y);
    if (!(scale_ > 0.0)) scale_ = 1.0;
    factorise();
}

GaussianProcess::GaussianProcess(const Eigen::MatrixXd& X, const Eigen::VectorXd& y, const GpHyperparameters& h,
                                 double mean, double scale)
    : X_(X), y_(y), h_(h), mean_(mean), scale_(scale) {
    factorise();
}

void GaussianProcess::factorise() {
    if (h_.length_scales.size() != static_cast<std::size_t>(X_.cols()))
        throw std::invalid_argument("GaussianProcess: one length scale per input dimension");
    llt_.compute(kernel_matrix(X_, h_));
    if (llt_.info() != Eigen::Success) throw std::runtime_error("GaussianProcess: the kernel matrix is not positive definite");
    const Eigen::VectorXd z = (y_.array() - mean_) / scale_;
    alpha_ = llt_.solve(z);
    lml_ = -0.5 * z.dot(alpha_) - llt_.matrixLLT().diagonal().array().log().sum() -
           0.5 * static_cast<double>(z.size()) * std::log(2.0 * std::numbers::pi);
}

GaussianProcess GaussianProcess::fit(const Eigen::MatrixXd& X, const Eigen::VectorXd& y, const GpOptions& opt) {
    check_data(X, y);
    const double sd = standard_deviation(y);
    if (!(sd > 0.0)) throw std::invalid_argument("GaussianProcess::fit: every observation is the same");
    const Eigen::VectorXd z = (y.array() - y.mean()) / sd;
    const std::size_t d = static_cast<std::size_t>(X.cols());
    const bool fit_noise = !opt.fixed_noise_variance.has_value();
    const double fixed_noise = fit_noise ? 0.0 : *opt.fixed_noise_variance / (sd * sd);
    if (!fit_noise && !(fixed_noise >= 0.0)) throw std::invalid_argument("GaussianProcess::fit: negative noise variance");

    // Log-parameters: ln l_1..ln l_d, ln s_f^2 [, ln s_n^2].
    std::vector<double> lo, hi, x0;
    for (std::size_t k = 0; k < d; ++k) {
        lo.push_back(std::log(opt.min_length));
        hi.push_back(std::log(opt.max_length));
        x0.push_back(std::log(0.3));
    }
    lo.push_back(std::log(0.05));  // s_f^2 of standardised data: from a twentieth to 20 times the variance
    hi.push_back(std::log(20.0));
    x0.push_back(0.0);
    if (fit_noise) {
        lo.push_back(std::log(opt.min_noise_fraction));
        hi.push_back(std::log(opt.max_noise_fraction));
        x0.push_back(std::log(std::max(1e-2, opt.min_noise_fraction)));
    }
    const auto unpack = [&](const std::vector<double>& p) {
        GpHyperparameters h;
        for (std::size_t k = 0; k < d; ++k) h.length_scales.push_back(std::exp(p[k]));
        h.signal_variance = std::exp(p[d]);
        // A fixed noise still gets a jitter of 1e-10 of the variance so that Ky
        // factorises when two inputs coincide (seed replicates).
        h.noise_variance = fit_noise ? std::exp(p[d + 1]) : std::max(fixed_noise, 1e-10);
        return h;
    };
    const auto objective = [&](const std::vector<double>& p) {
        const double v = log_marginal_likelihood(X, z, unpack(p));
        return std::isfinite(v) ? -v : 1e300;
    };
    std::mt19937_64 g(opt.seed);
    NloptResult best = nlopt_minimize(objective, x0, lo, hi, NLOPT_LN_BOBYQA, opt.max_evaluations, 1e-4);
    for (int r = 0; r < opt.restarts; ++r) {
        std::vector<double> s(lo.size());
        for (std::size_t i = 0; i < s.size(); ++i) s[i] = lo[i] + unit_uniform(g()) * (hi[i] - lo[i]);
        const NloptResult res = nlopt_minimize(objective, s, lo, hi, NLOPT_LN_BOBYQA, opt.max_evaluations, 1e-4);
        if (res.value < best.value) best = res;
    }
    return GaussianProcess(X, y, unpack(best.x), y.mean(), sd);
}

Eigen::VectorXd GaussianProcess::cross_kernel(const Eigen::VectorXd& x) const {
    const Eigen::Index n = X_.rows();
    Eigen::VectorXd k(n);
    for (Eigen::Index i = 0; i < n; ++i) {
        double r2 = 0.0;
        for (Eigen::Index j = 0; j < X_.cols(); ++j) {
            const double t = (X_(i, j) - x(j)) / h_.length_scales[static_cast<std::size_t>(j)];
            r2 += t * t;
        }
        k(i) = matern52(r2, h_.signal_variance);
    }
    return k;
}

double GaussianProcess::predict_mean(const Eigen::VectorXd& x) const {
    return mean_ + scale_ * cross_kernel(x).dot(alpha_);
}

GpPrediction GaussianProcess::predict(const Eigen::VectorXd& x) const {
    const Eigen::VectorXd k = cross_kernel(x);
    const Eigen::VectorXd v = llt_.matrixL().solve(k);
    GpPrediction p;
    p.mean = mean_ + scale_ * k.dot(alpha_);
    p.variance = std::max(0.0, h_.signal_variance - v.squaredNorm()) * scale_ * scale_;
    return p;
}

GaussianProcess GaussianProcess::with_observation(const Eigen::VectorXd& x, double y) const {
    Eigen::MatrixXd X(X_.rows() + 1, X_.cols());
    X << X_, x.transpose();
    Eigen::VectorXd yy(y_.size() + 1);
    yy << y_, y;
    return GaussianProcess(X, yy, h_, mean_, scale_);
}

}  // namespace shearlab
