// Least-squares fits: exact recovery of known polynomials at the scales the
// study meets (bond radii ~1e-3 m, moduli ~1e8 Pa), R^2 and standard errors
// against hand calculations and the closed forms of simple linear regression,
// and the Mohr-Coulomb cohesion and friction angle with their errors.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <random>
#include <stdexcept>
#include <vector>

#include "core/vec.hpp"
#include "study/analysis/fits.hpp"

namespace shearlab {
namespace {

std::vector<double> linspace(double a, double b, std::size_t n) {
    std::vector<double> x(n);
    for (std::size_t i = 0; i < n; ++i) x[i] = a + (b - a) * static_cast<double>(i) / static_cast<double>(n - 1);
    return x;
}

std::vector<double> poly(const std::vector<double>& x, const std::vector<double>& c) {
    std::vector<double> y(x.size());
    for (std::size_t i = 0; i < x.size(); ++i) {
        double v = 0.0;
        for (std::size_t k = c.size(); k-- > 0;) v = v * x[i] + c[k];
        y[i] = v;
    }
    return y;
}

// Uniform noise on [-a, a] from the raw std::mt19937 output (fixed by the standard).
std::vector<double> noise(std::size_t n, double a, std::uint32_t seed) {
    std::mt19937 g(seed);
    std::vector<double> e(n);
    for (double& v : e) v = a * (2.0 * (static_cast<double>(g()) / 4294967296.0) - 1.0);
    return e;
}

// The closed forms of simple linear regression y = b0 + b1 x.
struct SimpleRegression {
    double b0, b1, s, se_b0, se_b1, r2;
};
SimpleRegression simple_regression(const std::vector<double>& x, const std::vector<double>& y) {
    const double n = static_cast<double>(x.size());
    double xm = 0.0, ym = 0.0;
    for (std::size_t i = 0; i < x.size(); ++i) {
        xm += x[i] / n;
        ym += y[i] / n;
    }
    double sxx = 0.0, sxy = 0.0, syy = 0.0;
    for (std::size_t i = 0; i < x.size(); ++i) {
        sxx += (x[i] - xm) * (x[i] - xm);
        sxy += (x[i] - xm) * (y[i] - ym);
        syy += (y[i] - ym) * (y[i] - ym);
    }
    SimpleRegression r;
    r.b1 = sxy / sxx;
    r.b0 = ym - r.b1 * xm;
    const double ssr = syy - r.b1 * sxy;
    r.s = std::sqrt(ssr / (n - 2.0));
    r.se_b1 = r.s / std::sqrt(sxx);
    r.se_b0 = r.s * std::sqrt(1.0 / n + xm * xm / sxx);
    r.r2 = 1.0 - ssr / syy;
    return r;
}

// Exact data: the relative error of each coefficient is set by rounding and
// the conditioning of the monomial basis in the original units (about 10 for
// these ranges after centring), so 1e-9 leaves a wide margin yet catches a
// wrong mapping of the coefficients back to x.
void expect_recovers(const std::vector<double>& x, const std::vector<double>& c) {
    const PolyFit f = fit_polynomial(x, poly(x, c), static_cast<int>(c.size()) - 1);
    ASSERT_EQ(f.coef.size(), c.size());
    for (std::size_t k = 0; k < c.size(); ++k) EXPECT_NEAR(f.coef[k], c[k], 1e-9 * std::abs(c[k])) << "c" << k;
    EXPECT_NEAR(f.r2, 1.0, 1e-12);
    // SEs of an exact fit are rounding noise: far below the coefficients.
    for (std::size_t k = 0; k < c.size(); ++k) EXPECT_LT(f.se[k], 1e-9 * std::abs(c[k])) << "se" << k;
}

TEST(FitPolynomial, RecoversQuadraticAtBondRadiusScale) {
    // y = 2 + 3e3 x - 4e6 x^2 on x = 0.5e-3 .. 1.5e-3 m: every term is O(1).
    expect_recovers(linspace(0.5e-3, 1.5e-3, 11), {2.0, 3e3, -4e6});
}

TEST(FitPolynomial, RecoversCubicAtBondRadiusScale) {
    expect_recovers(linspace(0.5e-3, 1.5e-3, 9), {-1.0, 2e3, 5e6, -3e9});
}

TEST(FitPolynomial, RecoversQuadraticAndCubicAtModulusScale) {
    // x = shear modulus 5e7 .. 1.5e8 Pa
    const auto x = linspace(5e7, 1.5e8, 12);
    expect_recovers(x, {150.0, 2e-6, -4e-15});
    expect_recovers(x, {1.0, 2e-8, 3e-16, -1e-24});
}

TEST(FitPolynomial, HandComputedLinearExample) {
    // x = 1..5, y = 2 4 5 4 5: x_mean 3, y_mean 4, Sxx 10, Sxy 6, slope 0.6,
    // intercept 2.2; fitted 2.8 3.4 4.0 4.6 5.2, residuals -0.8 0.6 1 -0.6 -0.2,
    // SSR 2.4, SST 6, R^2 0.6, adj R^2 1 - 0.4 * 4/3 = 0.46667, s^2 = 2.4/3 = 0.8,
    // se_slope = sqrt(0.8 / 10) = 0.28284, se_intercept = sqrt(0.8 (1/5 + 9/10)) = 0.93808.
    const PolyFit f = fit_polynomial({1, 2, 3, 4, 5}, {2, 4, 5, 4, 5}, 1);
    EXPECT_NEAR(f.coef[0], 2.2, 1e-13);
    EXPECT_NEAR(f.coef[1], 0.6, 1e-13);
    EXPECT_NEAR(f.r2, 0.6, 1e-13);
    EXPECT_NEAR(f.adj_r2, 1.0 - 0.4 * 4.0 / 3.0, 1e-13);
    EXPECT_NEAR(f.residual_std, std::sqrt(0.8), 1e-13);
    EXPECT_NEAR(f.se[1], std::sqrt(0.08), 1e-13);
    EXPECT_NEAR(f.se[0], std::sqrt(0.8 * 1.1), 1e-13);
    EXPECT_EQ(f.n, 5u);
    EXPECT_EQ(f.degree, 1);
}

TEST(FitPolynomial, StandardErrorsMatchTheSimpleRegressionClosedForm) {
    // Noisy line at bond-radius scale; closed forms computed independently above.
    const auto x = linspace(0.5e-3, 1.5e-3, 15);
    auto y = poly(x, {80.0, 4e4});
    const auto e = noise(x.size(), 3.0, 11u);
    for (std::size_t i = 0; i < y.size(); ++i) y[i] += e[i];
    const PolyFit f = fit_polynomial(x, y, 1);
    const SimpleRegression r = simple_regression(x, y);
    EXPECT_NEAR(f.coef[0], r.b0, 1e-10 * std::abs(r.b0));
    EXPECT_NEAR(f.coef[1], r.b1, 1e-10 * std::abs(r.b1));
    EXPECT_NEAR(f.se[0], r.se_b0, 1e-9 * r.se_b0);
    EXPECT_NEAR(f.se[1], r.se_b1, 1e-9 * r.se_b1);
    EXPECT_NEAR(f.residual_std, r.s, 1e-9 * r.s);
    EXPECT_NEAR(f.r2, r.r2, 1e-12);
    EXPECT_GT(f.se[1], 0.0);
}

TEST(FitPolynomial, QuadraticStandardErrorsMatchTheNormalEquations) {
    // For well-conditioned x (order 1) the explicit (X^T X)^-1 is accurate:
    // an independent check of the covariance mapping through the scaling.
    const auto x = linspace(-1.0, 2.0, 9);
    auto y = poly(x, {1.0, -2.0, 0.5});
    const auto e = noise(x.size(), 0.2, 5u);
    for (std::size_t i = 0; i < y.size(); ++i) y[i] += e[i];
    const PolyFit f = fit_polynomial(x, y, 2);
    double m[3][3] = {};
    for (const double xi : x)
        for (int r = 0; r < 3; ++r)
            for (int c = 0; c < 3; ++c) m[r][c] += std::pow(xi, r + c);
    // inverse of the symmetric 3x3 by cofactors
    const double det = m[0][0] * (m[1][1] * m[2][2] - m[1][2] * m[2][1]) -
                       m[0][1] * (m[1][0] * m[2][2] - m[1][2] * m[2][0]) +
                       m[0][2] * (m[1][0] * m[2][1] - m[1][1] * m[2][0]);
    const double inv_diag[3] = {(m[1][1] * m[2][2] - m[1][2] * m[2][1]) / det,
                                (m[0][0] * m[2][2] - m[0][2] * m[2][0]) / det,
                                (m[0][0] * m[1][1] - m[0][1] * m[1][0]) / det};
    double ssr = 0.0;
    const auto fitted = poly(x, f.coef);
    for (std::size_t i = 0; i < x.size(); ++i) ssr += (y[i] - fitted[i]) * (y[i] - fitted[i]);
    const double s2 = ssr / (static_cast<double>(x.size()) - 3.0);
    for (int k = 0; k < 3; ++k) EXPECT_NEAR(f.se[static_cast<std::size_t>(k)], std::sqrt(s2 * inv_diag[k]), 1e-10) << k;
}

TEST(FitPolynomial, ExactlyDeterminedFitHasNoStandardErrors) {
    const PolyFit f = fit_polynomial({1.0, 2.0, 4.0}, {3.0, 1.0, 3.0}, 2);
    // through the 3 points: y = 7 - 5 x + x^2
    EXPECT_NEAR(f.coef[0], 7.0, 1e-12);
    EXPECT_NEAR(f.coef[1], -5.0, 1e-12);
    EXPECT_NEAR(f.coef[2], 1.0, 1e-12);
    EXPECT_NEAR(f.r2, 1.0, 1e-12);
    EXPECT_TRUE(std::isnan(f.adj_r2));
    EXPECT_TRUE(std::isnan(f.residual_std));
    for (const double s : f.se) EXPECT_TRUE(std::isnan(s));
    const nlohmann::json j = to_json(f);
    EXPECT_TRUE(j.at("standard_errors").at(0).is_null());
    EXPECT_TRUE(j.at("adj_r2").is_null());
    EXPECT_EQ(j.at("coefficients").size(), 3u);
    EXPECT_EQ(j.at("n").get<std::size_t>(), 3u);
}

TEST(FitPolynomial, ConstantDataHasRSquaredOne) {
    const PolyFit f = fit_polynomial({1.0, 2.0, 3.0, 4.0}, {0.1, 0.1, 0.1, 0.1}, 1);
    EXPECT_DOUBLE_EQ(f.r2, 1.0);
    EXPECT_DOUBLE_EQ(f.adj_r2, 1.0);
    EXPECT_NEAR(f.coef[0], 0.1, 1e-15);
    EXPECT_NEAR(f.coef[1], 0.0, 1e-15);
}

TEST(FitPolynomial, InvalidInputsThrow) {
    EXPECT_THROW((void)fit_polynomial({1.0, 2.0}, {1.0, 2.0}, 2), std::invalid_argument);  // n <= degree
    EXPECT_THROW((void)fit_polynomial({}, {}, 0), std::invalid_argument);
    EXPECT_THROW((void)fit_polynomial({1.0, 2.0, 3.0}, {1.0, 2.0}, 1), std::invalid_argument);
    EXPECT_THROW((void)fit_polynomial({1.0, 2.0, 3.0}, {1.0, 2.0, 3.0}, -1), std::invalid_argument);
    EXPECT_THROW((void)fit_polynomial({1.0, 1.0, 2.0, 2.0}, {1.0, 2.0, 3.0, 4.0}, 2), std::invalid_argument);
    EXPECT_THROW((void)fit_polynomial({1.0, NAN, 3.0}, {1.0, 2.0, 3.0}, 1), std::invalid_argument);
    EXPECT_NO_THROW((void)fit_polynomial({1.0, 1.0, 2.0}, {1.0, 2.0, 3.0}, 1));  // 2 distinct x suffice
}

TEST(MohrCoulomb, RecoversExactCohesionAndFrictionAngle) {
    // c = 12 kPa, phi = 32 deg at sigma = 50, 100, 200, 400 kPa.
    const double c = 12e3, phi = 32.0;
    const std::vector<double> sigma = {50e3, 100e3, 200e3, 400e3};
    std::vector<double> tau;
    for (const double s : sigma) tau.push_back(c + s * std::tan(phi * k_pi / 180.0));
    const MohrCoulombFit f = fit_mohr_coulomb(sigma, tau);
    EXPECT_NEAR(f.cohesion_Pa, c, 1e-6);  // ~1e-10 relative, rounding only
    EXPECT_NEAR(f.friction_angle_deg, phi, 1e-10);
    EXPECT_NEAR(f.r2, 1.0, 1e-12);
    EXPECT_LT(f.friction_angle_se_deg, 1e-9);
    EXPECT_EQ(f.n, 4u);
}

TEST(MohrCoulomb, StandardErrorsAreTheRegressionErrorsTransformed) {
    const std::vector<double> sigma = {50e3, 100e3, 150e3, 200e3, 300e3, 400e3};
    std::vector<double> tau;
    const auto e = noise(sigma.size(), 4e3, 23u);
    for (std::size_t i = 0; i < sigma.size(); ++i) tau.push_back(20e3 + 0.6 * sigma[i] + e[i]);
    const MohrCoulombFit f = fit_mohr_coulomb(sigma, tau);
    const SimpleRegression r = simple_regression(sigma, tau);
    EXPECT_NEAR(f.cohesion_Pa, r.b0, 1e-9 * std::abs(r.b0));
    EXPECT_NEAR(f.cohesion_se_Pa, r.se_b0, 1e-9 * r.se_b0);
    EXPECT_NEAR(f.friction_angle_deg, std::atan(r.b1) * 180.0 / k_pi, 1e-10);
    const double se_phi = r.se_b1 / (1.0 + r.b1 * r.b1) * 180.0 / k_pi;
    EXPECT_NEAR(f.friction_angle_se_deg, se_phi, 1e-9 * se_phi);
    EXPECT_GT(f.friction_angle_se_deg, 0.1);  // the noise is real: a non-trivial error
    EXPECT_NEAR(f.r2, r.r2, 1e-12);
    const nlohmann::json j = to_json(f);
    EXPECT_NEAR(j.at("friction_angle_deg").get<double>(), f.friction_angle_deg, 1e-12);
    EXPECT_NEAR(j.at("cohesion_se_Pa").get<double>(), f.cohesion_se_Pa, 1e-9);
    EXPECT_EQ(j.at("n").get<std::size_t>(), 6u);
}

TEST(MohrCoulomb, TwoPointsGiveNoStandardErrors) {
    const MohrCoulombFit f = fit_mohr_coulomb({100e3, 200e3}, {70e3, 120e3});
    EXPECT_NEAR(f.cohesion_Pa, 20e3, 1e-6);
    EXPECT_NEAR(f.friction_angle_deg, std::atan(0.5) * 180.0 / k_pi, 1e-10);
    EXPECT_TRUE(std::isnan(f.friction_angle_se_deg));
    EXPECT_TRUE(to_json(f).at("cohesion_se_Pa").is_null());
    EXPECT_THROW((void)fit_mohr_coulomb({100e3}, {70e3}), std::invalid_argument);
}

}  // namespace
}  // namespace shearlab
