#include "core/eigen_dense.hpp"

#include <unsupported/Eigen/SpecialFunctions>

#include "study/analysis/sensitivity.hpp"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <limits>
#include <set>
#include <stdexcept>

#include "core/vec.hpp"
#include "study/io/json_reader.hpp"

namespace shearlab {

namespace {

constexpr double k_nan = std::numeric_limits<double>::quiet_NaN();
constexpr double k_inf = std::numeric_limits<double>::infinity();

// x / |g| as a fraction; 0 / 0 is 0, anything else over 0 is NaN.
double relative(double x, double g) {
    if (g != 0.0) return x / std::abs(g);
    return x == 0.0 ? 0.0 : k_nan;
}

std::string csv_number(double x) {
    if (std::isnan(x)) return "";
    if (std::isinf(x)) return x > 0 ? "inf" : "-inf";
    if (x == 0.0) x = 0.0;  // -0 prints as 0
    char buf[32];
    const auto r = std::to_chars(buf, buf + sizeof buf, x);
    return std::string(buf, r.ptr);
}

std::string csv_text(const std::string& s) {
    if (s.find_first_of(",\"\n\r") == std::string::npos) return s;
    std::string q = "\"";
    for (const char ch : s) {
        if (ch == '"') q += '"';
        q += ch;
    }
    return q + "\"";
}

}  // namespace

double regularized_incomplete_beta(double a, double b, double x) {
    if (!(std::isfinite(a) && a > 0.0 && std::isfinite(b) && b > 0.0))
        throw std::invalid_argument("regularized_incomplete_beta: a and b must be finite and > 0, got a = " +
                                    format_number(a) + ", b = " + format_number(b));
    if (!(x >= 0.0 && x <= 1.0))
        throw std::invalid_argument("regularized_incomplete_beta: x must be in [0, 1], got " + format_number(x));
    if (x == 0.0) return 0.0;
    if (x == 1.0) return 1.0;
    return Eigen::numext::betainc(a, b, x);
}

double normal_quantile(double p) {
    if (!(p > 0.0 && p < 1.0))
        throw std::invalid_argument("normal_quantile: p must be in (0, 1), got " + format_number(p));
    return Eigen::numext::ndtri(p);
}

double student_t_quantile(double p, double dof) {
    if (!(p > 0.0 && p < 1.0))
        throw std::invalid_argument("student_t_quantile: p must be in (0, 1), got " + format_number(p));
    if (!(std::isfinite(dof) && dof > 0.0))
        throw std::invalid_argument("student_t_quantile: dof must be finite and > 0, got " + format_number(dof));
    if (p == 0.5) return 0.0;
    // the two-sided tail 2 min(p, 1 - p) = I_x(dof/2, 1/2), increasing in x
    const double target = 2.0 * std::min(p, 1.0 - p);
    double lo = 0.0, hi = 1.0;
    for (int it = 0; it < 1100 && lo < hi; ++it) {
        const double mid = 0.5 * (lo + hi);
        if (mid <= lo || mid >= hi) break;  // the two ends are adjacent doubles
        if (regularized_incomplete_beta(0.5 * dof, 0.5, mid) < target) lo = mid;
        else hi = mid;
    }
    const double x = 0.5 * (lo + hi);
    const double t = std::sqrt(dof * (1.0 - x) / x);
    return p > 0.5 ? t : -t;
}

double minimum_detectable_difference(double sd, double n, double alpha, double power) {
    if (!(std::isfinite(sd) && sd >= 0.0))
        throw std::invalid_argument("minimum_detectable_difference: sd must be finite and >= 0, got " +
                                    format_number(sd));
    if (!(std::isfinite(n) && n > 0.0))
        throw std::invalid_argument("minimum_detectable_difference: n must be finite and > 0, got " +
                                    format_number(n));
    if (!(alpha > 0.0 && alpha < 1.0))
        throw std::invalid_argument("minimum_detectable_difference: alpha must be in (0, 1), got " +
                                    format_number(alpha));
    if (!(power > 0.0 && power < 1.0))
        throw std::invalid_argument("minimum_detectable_difference: power must be in (0, 1), got " +
                                    format_number(power));
    const double z = normal_quantile(1.0 - 0.5 * alpha) + normal_quantile(power);
    return z * sd * std::sqrt(2.0 / n);
}

double f_distribution_sf(double f, double d1, double d2) {
    if (!(std::isfinite(d1) && d1 > 0.0 && std::isfinite(d2) && d2 > 0.0))
        throw std::invalid_argument("f_distribution_sf: the degrees of freedom must be finite and > 0, got " +
                                    format_number(d1) + ", " + format_number(d2));
    if (std::isnan(f)) return k_nan;
    if (f <= 0.0) return 1.0;
    if (std::isinf(f)) return 0.0;
    return regularized_incomplete_beta(0.5 * d2, 0.5 * d1, d2 / (d2 + d1 * f));
}

std::string sensitivity_verdict(double p_value, double ratio, const SensitivityOptions& opt) {
    if (!(p_value < opt.alpha)) return "negligible";
    return ratio > opt.min_ratio ? "significant" : "small";
}

SensitivityRow sensitivity_row(const std::string& parameter, const std::string& metric,
                               const std::vector<SensitivityObservation>& obs, const SensitivityOptions& opt) {
    const std::string where = "sensitivity of " + metric + " to " + parameter + ": ";
    if (!(opt.alpha > 0.0 && opt.alpha < 1.0))
        throw std::invalid_argument(where + "alpha must be in (0, 1), got " + format_number(opt.alpha));
    if (!(std::isfinite(opt.min_ratio) && opt.min_ratio >= 0.0))
        throw std::invalid_argument(where + "min_ratio must be finite and >= 0, got " + format_number(opt.min_ratio));
    if (!(opt.power > 0.0 && opt.power < 1.0))
        throw std::invalid_argument(where + "power must be in (0, 1), got " + format_number(opt.power));
    if (obs.empty()) throw std::invalid_argument(where + "no observations");
    for (std::size_t i = 0; i < obs.size(); ++i)
        if (!std::isfinite(obs[i].parameter_value) || !std::isfinite(obs[i].value))
            throw std::invalid_argument(where + "observation " + std::to_string(i) + " is not finite");

    std::vector<SensitivityObservation> sorted = obs;
    std::stable_sort(sorted.begin(), sorted.end(),
                     [](const auto& l, const auto& r) { return l.parameter_value < r.parameter_value; });
    // Sums are taken about the first value so that identical values give
    // exactly zero spread whatever the group sizes.
    const double y_ref = sorted.front().value;
    struct Level {
        double parameter;
        std::size_t begin, end;  // range in `sorted`
        double mean = 0.0;       // about y_ref
    };
    std::vector<Level> levels;
    for (std::size_t i = 0; i < sorted.size(); ++i) {
        const double v = sorted[i].parameter_value;
        if (levels.empty() || std::abs(v - levels.back().parameter) >
                                  1e-12 * std::max(std::abs(v), std::abs(levels.back().parameter)))
            levels.push_back({v, i, i});
        levels.back().end = i + 1;
    }
    double total = 0.0;
    for (Level& l : levels) {
        double s = 0.0;
        for (std::size_t i = l.begin; i < l.end; ++i) s += sorted[i].value - y_ref;
        total += s;
        l.mean = s / static_cast<double>(l.end - l.begin);
    }
    const std::size_t n = sorted.size();
    const std::size_t k = levels.size();
    const double g = total / static_cast<double>(n);  // about y_ref
    double ssb = 0.0, ssw = 0.0;
    double mean_lo = levels.front().mean, mean_hi = levels.front().mean;
    std::size_t smallest_level = n;
    for (const Level& l : levels) smallest_level = std::min(smallest_level, l.end - l.begin);
    for (const Level& l : levels) {
        ssb += static_cast<double>(l.end - l.begin) * (l.mean - g) * (l.mean - g);
        for (std::size_t i = l.begin; i < l.end; ++i) {
            const double r = sorted[i].value - y_ref - l.mean;
            ssw += r * r;
        }
        mean_lo = std::min(mean_lo, l.mean);
        mean_hi = std::max(mean_hi, l.mean);
    }
    std::set<std::uint64_t> seeds;
    for (const auto& o : obs) seeds.insert(o.seed);

    SensitivityRow row;
    row.parameter = parameter;
    row.metric = metric;
    row.levels = k;
    row.seeds = seeds.size();
    row.observations = n;
    row.min_value = levels.front().parameter;
    row.max_value = levels.back().parameter;
    row.mean_at_min = y_ref + levels.front().mean;
    row.mean_at_max = y_ref + levels.back().mean;
    row.grand_mean = y_ref + g;
    const double range = mean_hi - mean_lo;
    row.relative_change = relative(range, row.grand_mean);
    row.signed_change = relative(levels.back().mean - levels.front().mean, row.grand_mean);

    const bool replicated = n > k;
    if (replicated) {
        const double pooled_sd = std::sqrt(ssw / static_cast<double>(n - k));
        row.seed_scatter = relative(pooled_sd, row.grand_mean);
        row.ratio = pooled_sd > 0.0 ? range / pooled_sd : (range > 0.0 ? k_inf : 0.0);
        row.min_detectable_effect =
            minimum_detectable_difference(pooled_sd, static_cast<double>(smallest_level), opt.alpha, opt.power);
        row.min_detectable_effect_rel = relative(row.min_detectable_effect, row.grand_mean);
    } else {
        row.seed_scatter = k_nan;
        row.ratio = k_nan;
        row.min_detectable_effect = k_nan;
        row.min_detectable_effect_rel = k_nan;
    }
    if (replicated && k >= 2) {
        if (ssb == 0.0) {  // no difference between the level means (includes all values equal)
            row.f_statistic = 0.0;
            row.p_value = 1.0;
        } else if (ssw == 0.0) {  // means differ, no scatter within a level
            row.f_statistic = k_inf;
            row.p_value = 0.0;
        } else {
            const double df_b = static_cast<double>(k - 1);
            const double df_w = static_cast<double>(n - k);
            row.f_statistic = (ssb / df_b) / (ssw / df_w);
            row.p_value = f_distribution_sf(row.f_statistic, df_b, df_w);
        }
        row.verdict = sensitivity_verdict(row.p_value, row.ratio, opt);
    } else {
        row.f_statistic = k_nan;
        row.p_value = k_nan;
        row.verdict = "undetermined";
    }
    return row;
}

std::vector<std::string> sensitivity_csv_header() {
    return {"parameter",          "metric",           "levels",         "seeds",
            "observations",       "parameter_min",    "parameter_max",  "mean_at_min",
            "mean_at_max",        "grand_mean",       "relative_change_pct", "signed_change_pct",
            "seed_scatter_pct",   "min_detectable_effect_metric_unit", "min_detectable_effect_pct",
            "effect_to_scatter_ratio", "f_statistic", "p_value",
            "verdict"};
}

std::vector<std::string> sensitivity_csv_fields(const SensitivityRow& r) {
    return {csv_text(r.parameter),
            csv_text(r.metric),
            std::to_string(r.levels),
            std::to_string(r.seeds),
            std::to_string(r.observations),
            csv_number(r.min_value),
            csv_number(r.max_value),
            csv_number(r.mean_at_min),
            csv_number(r.mean_at_max),
            csv_number(r.grand_mean),
            csv_number(100.0 * r.relative_change),
            csv_number(100.0 * r.signed_change),
            csv_number(100.0 * r.seed_scatter),
            csv_number(r.min_detectable_effect),
            csv_number(100.0 * r.min_detectable_effect_rel),
            csv_number(r.ratio),
            csv_number(r.f_statistic),
            csv_number(r.p_value),
            csv_text(r.verdict)};
}

}  // namespace shearlab
