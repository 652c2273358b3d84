#include "study/calibration/acquisition.hpp"

#include <algorithm>
#include <cmath>
#include <functional>
#include <limits>
#include <numbers>
#include <stdexcept>

#include "study/calibration/nlopt_minimize.hpp"

namespace shearlab {
namespace {

std::vector<double> to_std(const Eigen::VectorXd& x) { return {x.data(), x.data() + x.size()}; }
Eigen::VectorXd to_eigen(const std::vector<double>& x) {
    return Eigen::Map<const Eigen::VectorXd>(x.data(), static_cast<Eigen::Index>(x.size()));
}

// Minimises f over [0, 1]^d: DIRECT-L, then BOBYQA from its result and from `start`.
Eigen::VectorXd search_cube(const std::function<double(const std::vector<double>&)>& f, std::size_t d,
                            const Eigen::VectorXd& start, const AcquisitionOptions& opt) {
    const std::vector<double> lo(d, 0.0), hi(d, 1.0);
    const NloptResult g = nlopt_minimize(f, std::vector<double>(d, 0.5), lo, hi, NLOPT_GN_DIRECT_L,
                                         opt.global_evaluations_per_dim * static_cast<int>(d), 1e-4);
    NloptResult best = nlopt_minimize(f, g.x, lo, hi, NLOPT_LN_BOBYQA, opt.local_evaluations, 1e-6);
    if (g.value < best.value) best = g;
    const NloptResult s = nlopt_minimize(f, to_std(start), lo, hi, NLOPT_LN_BOBYQA, opt.local_evaluations, 1e-6);
    if (s.value < best.value) best = s;
    return to_eigen(best.x);
}

Eigen::VectorXd best_evaluated(const GaussianProcess& gp) {
    const Eigen::MatrixXd& X = gp.inputs();
    Eigen::Index ib = 0;
    double b = std::numeric_limits<double>::infinity();
    for (Eigen::Index i = 0; i < X.rows(); ++i) {
        const double m = gp.predict_mean(X.row(i).transpose());
        if (m < b) {
            b = m;
            ib = i;
        }
    }
    return X.row(ib).transpose();
}

}  // namespace

double expected_improvement(const GpPrediction& p, double incumbent) {
    const double s = std::sqrt(p.variance);
    const double diff = incumbent - p.mean;
    if (!(s > 0.0)) return std::max(diff, 0.0);
    const double t = diff / s;
    const double pdf = std::exp(-0.5 * t * t) / std::sqrt(2.0 * std::numbers::pi);
    const double cdf = 0.5 * std::erfc(-t / std::numbers::sqrt2);
    return std::max(0.0, diff * cdf + s * pdf);
}

double plug_in_incumbent(const GaussianProcess& gp) {
    const Eigen::MatrixXd& X = gp.inputs();
    double b = std::numeric_limits<double>::infinity();
    for (Eigen::Index i = 0; i < X.rows(); ++i) b = std::min(b, gp.predict_mean(X.row(i).transpose()));
    return b;
}

BatchProposal propose_batch(const GaussianProcess& gp, std::size_t q, const AcquisitionOptions& opt) {
    if (q == 0) throw std::invalid_argument("propose_batch: q >= 1");
    const std::size_t d = static_cast<std::size_t>(gp.inputs().cols());
    BatchProposal out;
    GaussianProcess cur = gp;
    for (std::size_t j = 0; j < q; ++j) {
        const double b = plug_in_incumbent(cur);
        const auto f = [&](const std::vector<double>& x) {
            const GpPrediction p = cur.predict(to_eigen(x));
            if (opt.kind == AcquisitionKind::expected_improvement) return -expected_improvement(p, b);
            return p.mean - opt.kappa * std::sqrt(p.variance);
        };
        const Eigen::VectorXd x = search_cube(f, d, best_evaluated(cur), opt);
        out.points.push_back(x);
        out.expected_improvement.push_back(expected_improvement(cur.predict(x), b));
        if (j + 1 < q) cur = cur.with_observation(x, cur.predict_mean(x));
    }
    return out;
}

Eigen::VectorXd minimise_posterior_mean(const GaussianProcess& gp, const AcquisitionOptions& opt) {
    const std::size_t d = static_cast<std::size_t>(gp.inputs().cols());
    const Eigen::VectorXd start = best_evaluated(gp);
    const auto f = [&](const std::vector<double>& x) { return gp.predict_mean(to_eigen(x)); };
    const Eigen::VectorXd x = search_cube(f, d, start, opt);
    return gp.predict_mean(x) <= gp.predict_mean(start) ? x : start;
}

}  // namespace shearlab
