// Least-squares fits for the sensitivity study (issue 5): a polynomial in one
// variable (a metric against a parameter) and the Mohr-Coulomb line of shear
// strength against normal stress.
//
// fit_polynomial solves ordinary least squares y = c0 + c1 x + ... + cp x^p
// with a column-pivoting Householder QR on the Vandermonde matrix of the
// centred and scaled variable t = (x - mean(x)) / max|x - mean(x)|, so that
// x of order 1e-3 (a bond radius in m) or 1e8 (a modulus in Pa) is as well
// conditioned as x of order 1; the coefficients and their covariance are then
// mapped back to the original x (binomial expansion), so coef and se are in
// the units of x and y.
//   se        standard errors, sqrt(diag(s^2 (X^T X)^-1)), s^2 = SSR / (n - p),
//             p = degree + 1 fitted coefficients;
//   r2        1 - SSR / SST; when every y is the same (SST = 0) the fit is
//             exact and r2 = 1 (there is no variation left to explain);
//   adj_r2    1 - (1 - r2) (n - 1) / (n - p);
//   residual_std  s.
// With n == degree + 1 the fit interpolates: r2 = 1, but s, se and adj_r2 are
// undefined and are NaN (to_json writes null).
#pragma once

#include <cstddef>
#include <vector>

#include <nlohmann/json.hpp>

namespace shearlab {

struct PolyFit {
    int degree = 0;
    std::vector<double> coef;  // c0, c1, ..., c_degree: y = c0 + c1 x + ...
    std::vector<double> se;    // standard error of each coefficient (NaN when n == degree + 1)
    double r2 = 0.0;
    double adj_r2 = 0.0;        // NaN when n == degree + 1
    double residual_std = 0.0;  // s = sqrt(SSR / (n - degree - 1)), NaN when n == degree + 1
    std::size_t n = 0;
};

// Throws std::invalid_argument for x and y of different lengths, a non-finite
// value, a degree < 0, n <= degree (underdetermined), or fewer than degree + 1
// distinct x values (the columns are then dependent).
[[nodiscard]] PolyFit fit_polynomial(const std::vector<double>& x, const std::vector<double>& y, int degree);

// tau = c + sigma tan(phi): the degree-1 fit of shear stress against normal
// stress. friction_angle_deg = atan(slope); its standard error by the delta
// method, se_phi = se_slope / (1 + slope^2) rad, in degrees. The standard
// errors are NaN for n == 2 (two points fix the line exactly).
struct MohrCoulombFit {
    double cohesion_Pa = 0.0;
    double cohesion_se_Pa = 0.0;
    double friction_angle_deg = 0.0;
    double friction_angle_se_deg = 0.0;
    double r2 = 0.0;
    std::size_t n = 0;
};

// Throws std::invalid_argument as fit_polynomial (at least 2 distinct normal stresses).
[[nodiscard]] MohrCoulombFit fit_mohr_coulomb(const std::vector<double>& normal_stress_Pa,
                                              const std::vector<double>& shear_stress_Pa);

// {degree, coefficients, standard_errors, r2, adj_r2, residual_std, n}; NaN -> null.
[[nodiscard]] nlohmann::json to_json(const PolyFit& f);
// {cohesion_Pa, cohesion_se_Pa, friction_angle_deg, friction_angle_se_deg, r2, n}; NaN -> null.
[[nodiscard]] nlohmann::json to_json(const MohrCoulombFit& f);

}  // namespace shearlab
