#include "study/calibration/parameter_space.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>
#include <random>
#include <stdexcept>

namespace shearlab {

void CalibrationParameter::validate() const {
    if (!std::isfinite(lower) || !std::isfinite(upper) || !(lower < upper))
        throw std::invalid_argument("parameter '" + name + "': the bounds must be finite with lower < upper");
    if (scale == ParameterScale::log && !(lower > 0.0))
        throw std::invalid_argument("parameter '" + name + "': a log scale needs lower > 0");
}

double CalibrationParameter::to_unit(double value) const {
    if (scale == ParameterScale::log) return std::log(value / lower) / std::log(upper / lower);
    return (value - lower) / (upper - lower);
}

double CalibrationParameter::from_unit(double u) const {
    if (scale == ParameterScale::log) return lower * std::exp(u * std::log(upper / lower));
    return lower + u * (upper - lower);
}

std::vector<double> to_unit(const std::vector<CalibrationParameter>& ps, const std::vector<double>& values) {
    if (ps.size() != values.size()) throw std::invalid_argument("to_unit: one value per parameter expected");
    std::vector<double> u(ps.size());
    for (std::size_t i = 0; i < ps.size(); ++i) u[i] = ps[i].to_unit(values[i]);
    return u;
}

std::vector<double> from_unit(const std::vector<CalibrationParameter>& ps, const std::vector<double>& u) {
    if (ps.size() != u.size()) throw std::invalid_argument("from_unit: one coordinate per parameter expected");
    std::vector<double> v(ps.size());
    for (std::size_t i = 0; i < ps.size(); ++i) v[i] = ps[i].from_unit(u[i]);
    return v;
}

double unit_uniform(std::uint64_t raw) { return static_cast<double>(raw >> 11) * 0x1.0p-53; }

std::vector<std::vector<double>> latin_hypercube(std::size_t n, std::size_t d, std::uint64_t seed,
                                                 std::size_t candidates) {
    if (n == 0 || d == 0) throw std::invalid_argument("latin_hypercube: n and d must be >= 1");
    std::mt19937_64 g(seed);
    std::vector<std::vector<double>> best;
    double best_min = -1.0;
    for (std::size_t c = 0; c < std::max<std::size_t>(candidates, 1); ++c) {
        std::vector<std::vector<double>> pts(n, std::vector<double>(d));
        for (std::size_t k = 0; k < d; ++k) {
            std::vector<std::size_t> perm(n);
            std::iota(perm.begin(), perm.end(), std::size_t{0});
            // Fisher-Yates with the raw draws (std::shuffle's use of the engine is unspecified).
            for (std::size_t i = n; i-- > 1;) std::swap(perm[i], perm[static_cast<std::size_t>(g() % (i + 1))]);
            for (std::size_t i = 0; i < n; ++i)
                pts[i][k] = (static_cast<double>(perm[i]) + unit_uniform(g())) / static_cast<double>(n);
        }
        double dmin = std::numeric_limits<double>::infinity();
        for (std::size_t i = 0; i < n; ++i)
            for (std::size_t j = 0; j < i; ++j) {
                double s = 0.0;
                for (std::size_t k = 0; k < d; ++k) s += (pts[i][k] - pts[j][k]) * (pts[i][k] - pts[j][k]);
                dmin = std::min(dmin, s);
            }
        if (dmin > best_min) {
            best_min = dmin;
            best = std::move(pts);
        }
    }
    return best;
}

}  // namespace shearlab
