#include "study/analysis/fits.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>

#include "core/eigen_dense.hpp"  // before any other Eigen header: see there

#include "core/vec.hpp"

namespace shearlab {

namespace {

constexpr double k_nan = std::numeric_limits<double>::quiet_NaN();

nlohmann::json number_or_null(double x) { return std::isfinite(x) ? nlohmann::json(x) : nlohmann::json(nullptr); }

}  // namespace

PolyFit fit_polynomial(const std::vector<double>& x, const std::vector<double>& y, int degree) {
    if (x.size() != y.size())
        throw std::invalid_argument("fit_polynomial: x has " + std::to_string(x.size()) + " values but y has " +
                                    std::to_string(y.size()));
    if (degree < 0) throw std::invalid_argument("fit_polynomial: the degree must be >= 0, got " + std::to_string(degree));
    const std::size_t n = x.size();
    const auto p = static_cast<std::size_t>(degree) + 1;
    if (n < p)
        throw std::invalid_argument("fit_polynomial: a degree-" + std::to_string(degree) + " fit needs at least " +
                                    std::to_string(p) + " points, got " + std::to_string(n));
    for (std::size_t i = 0; i < n; ++i)
        if (!std::isfinite(x[i]) || !std::isfinite(y[i]))
            throw std::invalid_argument("fit_polynomial: point " + std::to_string(i) + " is not finite");
    std::vector<double> sorted = x;
    std::sort(sorted.begin(), sorted.end());
    const auto distinct = static_cast<std::size_t>(std::unique(sorted.begin(), sorted.end()) - sorted.begin());
    if (distinct < p)
        throw std::invalid_argument("fit_polynomial: a degree-" + std::to_string(degree) + " fit needs at least " +
                                    std::to_string(p) + " distinct x values, got " + std::to_string(distinct));

    // Centre and scale: t = (x - xm) / xs lies in [-1, 1].
    double xm = 0.0;
    for (const double v : x) xm += v;
    xm /= static_cast<double>(n);
    double xs = 0.0;
    for (const double v : x) xs = std::max(xs, std::abs(v - xm));
    if (xs == 0.0) xs = 1.0;  // a single distinct x (degree 0)

    const auto rows = static_cast<Eigen::Index>(n);
    const auto cols = static_cast<Eigen::Index>(p);
    Eigen::MatrixXd v(rows, cols);
    Eigen::VectorXd b(rows);
    for (Eigen::Index i = 0; i < rows; ++i) {
        const double t = (x[static_cast<std::size_t>(i)] - xm) / xs;
        double pw = 1.0;
        for (Eigen::Index k = 0; k < cols; ++k, pw *= t) v(i, k) = pw;
        b(i) = y[static_cast<std::size_t>(i)];
    }
    const Eigen::ColPivHouseholderQR<Eigen::MatrixXd> qr(v);
    if (qr.rank() < cols)
        throw std::invalid_argument("fit_polynomial: the x values are too close together for a degree-" +
                                    std::to_string(degree) + " fit (rank " + std::to_string(qr.rank()) + " < " +
                                    std::to_string(p) + ")");
    const Eigen::VectorXd a = qr.solve(b);  // coefficients in t

    // Goodness of fit.
    const Eigen::VectorXd resid = b - v * a;
    const double ssr = resid.squaredNorm();
    const double ym = b.mean();
    const double sst = (b.array() - ym).square().sum();
    const bool y_constant = b.maxCoeff() == b.minCoeff();
    PolyFit f;
    f.degree = degree;
    f.n = n;
    f.r2 = y_constant ? 1.0 : 1.0 - ssr / sst;
    const std::size_t dof = n - p;
    f.residual_std = dof > 0 ? std::sqrt(ssr / static_cast<double>(dof)) : k_nan;
    f.adj_r2 = dof > 0 ? 1.0 - (1.0 - f.r2) * static_cast<double>(n - 1) / static_cast<double>(dof) : k_nan;

    // Covariance of a: s^2 (V^T V)^-1 with V P = Q R, so (V^T V)^-1 = P R^-1 R^-T P^T.
    Eigen::MatrixXd cov_a = Eigen::MatrixXd::Constant(cols, cols, k_nan);
    if (dof > 0) {
        const Eigen::MatrixXd r = qr.matrixR().topLeftCorner(cols, cols).triangularView<Eigen::Upper>();
        const Eigen::MatrixXd r_inv =
            r.triangularView<Eigen::Upper>().solve(Eigen::MatrixXd::Identity(cols, cols));
        const Eigen::MatrixXd g = r_inv * r_inv.transpose();
        cov_a = qr.colsPermutation() * g * qr.colsPermutation().transpose();
        cov_a *= f.residual_std * f.residual_std;
    }

    // Back to x: sum_k a_k ((x - xm)/xs)^k = sum_j c_j x^j with
    // c_j = sum_{k >= j} a_k C(k, j) (-xm)^(k-j) / xs^k, i.e. c = T a.
    Eigen::MatrixXd tm = Eigen::MatrixXd::Zero(cols, cols);
    for (Eigen::Index k = 0; k < cols; ++k) {
        const double inv_scale = std::pow(xs, -static_cast<double>(k));
        double binom = 1.0;  // C(k, j), built from j = k downwards: C(k, j-1) = C(k, j) j / (k - j + 1)
        for (Eigen::Index j = k; j >= 0; --j) {
            tm(j, k) = binom * std::pow(-xm, static_cast<double>(k - j)) * inv_scale;
            if (j > 0) binom = binom * static_cast<double>(j) / static_cast<double>(k - j + 1);
        }
    }
    const Eigen::VectorXd c = tm * a;
    f.coef.assign(c.data(), c.data() + cols);
    f.se.resize(p);
    if (dof > 0) {
        const Eigen::MatrixXd cov_c = tm * cov_a * tm.transpose();
        for (Eigen::Index k = 0; k < cols; ++k) f.se[static_cast<std::size_t>(k)] = std::sqrt(std::max(0.0, cov_c(k, k)));
    } else {
        std::fill(f.se.begin(), f.se.end(), k_nan);
    }
    return f;
}

MohrCoulombFit fit_mohr_coulomb(const std::vector<double>& normal_stress_Pa, const std::vector<double>& shear_stress_Pa) {
    const PolyFit line = fit_polynomial(normal_stress_Pa, shear_stress_Pa, 1);
    const double slope = line.coef[1];
    MohrCoulombFit m;
    m.cohesion_Pa = line.coef[0];
    m.cohesion_se_Pa = line.se[0];
    m.friction_angle_deg = std::atan(slope) * 180.0 / k_pi;
    // d(atan s)/ds = 1 / (1 + s^2)
    m.friction_angle_se_deg = line.se[1] / (1.0 + slope * slope) * 180.0 / k_pi;
    m.r2 = line.r2;
    m.n = line.n;
    return m;
}

nlohmann::json to_json(const PolyFit& f) {
    nlohmann::json coef = nlohmann::json::array();
    nlohmann::json se = nlohmann::json::array();
    for (const double c : f.coef) coef.push_back(number_or_null(c));
    for (const double s : f.se) se.push_back(number_or_null(s));
    return {{"degree", f.degree},          {"coefficients", coef},
            {"standard_errors", se},       {"r2", number_or_null(f.r2)},
            {"adj_r2", number_or_null(f.adj_r2)}, {"residual_std", number_or_null(f.residual_std)},
            {"n", f.n}};
}

nlohmann::json to_json(const MohrCoulombFit& f) {
    return {{"cohesion_Pa", number_or_null(f.cohesion_Pa)},
            {"cohesion_se_Pa", number_or_null(f.cohesion_se_Pa)},
            {"friction_angle_deg", number_or_null(f.friction_angle_deg)},
            {"friction_angle_se_deg", number_or_null(f.friction_angle_se_deg)},
            {"r2", number_or_null(f.r2)},
            {"n", f.n}};
}

}  // namespace shearlab
