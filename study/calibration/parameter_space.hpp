// The parameters a calibration fits and the unit cube the search works in.
//
// Each parameter p has bounds [lower, upper] and a scale; the search, the
// surrogate and the posterior all work in u in [0, 1]:
//   linear  u = (p - lower) / (upper - lower)
//   log     u = ln(p / lower) / ln(upper / lower)     (lower > 0)
// A log scale suits a parameter whose range spans decades (a modulus, a
// stiffness): equal steps in u are equal ratios of p, so the surrogate's one
// length scale per dimension means the same thing across the range.
//
// latin_hypercube: n points in [0, 1]^d, one in each of the n equal strata of
// every dimension (McKay, Beckman & Conover 1979), the position inside a
// stratum and the pairing of strata drawn from a std::mt19937_64 seeded with
// `seed` (its raw output, fixed by the standard, so a seed gives the same
// design on every platform). Of `candidates` such designs the one with the
// largest smallest pairwise distance is kept (maximin, Morris & Mitchell
// 1995): a spread-out start leaves no corner of a small budget unexplored.
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

namespace shearlab {

enum class ParameterScale { linear, log };

struct CalibrationParameter {
    std::string name;
    double lower = 0.0;
    double upper = 1.0;
    ParameterScale scale = ParameterScale::linear;
    std::string unit = "-";

    // std::invalid_argument naming the parameter for bounds not finite,
    // lower >= upper, or lower <= 0 on a log scale.
    void validate() const;
    [[nodiscard]] double to_unit(double value) const;
    [[nodiscard]] double from_unit(double u) const;
};

[[nodiscard]] std::vector<double> to_unit(const std::vector<CalibrationParameter>& ps, const std::vector<double>& values);
[[nodiscard]] std::vector<double> from_unit(const std::vector<CalibrationParameter>& ps, const std::vector<double>& u);

// n points (rows) of dimension d; n >= 1, d >= 1.
[[nodiscard]] std::vector<std::vector<double>> latin_hypercube(std::size_t n, std::size_t d, std::uint64_t seed,
                                                               std::size_t candidates = 20);

// A uniform number in [0, 1) from the raw 53 high bits of a std::mt19937_64 draw
// (portable, unlike std::uniform_real_distribution).
[[nodiscard]] double unit_uniform(std::uint64_t raw);

}  // namespace shearlab
