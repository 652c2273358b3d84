#include "study/calibration/posterior.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <numeric>
#include <random>
#include <stdexcept>

#include "study/calibration/parameter_space.hpp"

namespace shearlab {
namespace {

constexpr double k_defensive = 0.1;  // weight of the uniform component

struct Stage {
    std::vector<Eigen::VectorXd> u;
    std::vector<double> log_w;
};

// Box-Muller on the portable uniforms (std::normal_distribution is unspecified).
double standard_normal(std::mt19937_64& g) {
    const double a = std::max(unit_uniform(g()), 1e-300), b = unit_uniform(g());
    return std::sqrt(-2.0 * std::log(a)) * std::cos(2.0 * std::numbers::pi * b);
}

bool in_cube(const Eigen::VectorXd& u) { return (u.array() >= 0.0).all() && (u.array() <= 1.0).all(); }

std::vector<double> normalised_weights(const std::vector<double>& log_w) {
    const double mx = *std::max_element(log_w.begin(), log_w.end());
    if (!std::isfinite(mx)) throw std::runtime_error("sample_posterior: every sample has zero density");
    std::vector<double> w(log_w.size());
    for (std::size_t i = 0; i < w.size(); ++i) w[i] = std::isfinite(log_w[i]) ? std::exp(log_w[i] - mx) : 0.0;
    return w;
}

double effective_sample_size(const std::vector<double>& w) {
    double s = 0.0, s2 = 0.0;
    for (double v : w) {
        s += v;
        s2 += v * v;
    }
    return s2 > 0.0 ? s * s / s2 : 0.0;
}

void moments(const Stage& st, const std::vector<double>& w, Eigen::VectorXd& m, Eigen::MatrixXd& c) {
    const Eigen::Index d = st.u.front().size();
    const double sw = std::accumulate(w.begin(), w.end(), 0.0);
    m = Eigen::VectorXd::Zero(d);
    for (std::size_t i = 0; i < w.size(); ++i) m += w[i] / sw * st.u[i];
    c = Eigen::MatrixXd::Zero(d, d);
    for (std::size_t i = 0; i < w.size(); ++i) {
        const Eigen::VectorXd e = st.u[i] - m;
        c += w[i] / sw * e * e.transpose();
    }
}

}  // namespace

double weighted_quantile(const std::vector<double>& values, const std::vector<double>& weights, double q) {
    if (values.size() != weights.size() || values.empty())
        throw std::invalid_argument("weighted_quantile: one weight per value, at least one value");
    std::vector<std::size_t> idx(values.size());
    std::iota(idx.begin(), idx.end(), std::size_t{0});
    std::sort(idx.begin(), idx.end(), [&](std::size_t a, std::size_t b) { return values[a] < values[b]; });
    const double total = std::accumulate(weights.begin(), weights.end(), 0.0);
    if (!(total > 0.0)) throw std::invalid_argument("weighted_quantile: the weights sum to zero");
    double cum = 0.0;
    for (std::size_t i : idx) {
        cum += weights[i];
        if (cum >= q * total) return values[i];
    }
    return values[idx.back()];
}

namespace {

// The adaptive importance sampler: the last stage's samples and their
// normalised weights (summing to 1), its ESS and stage count.
struct Weighted {
    Stage st;
    std::vector<double> w;
    double ess = 0.0;
    int stages = 0;
};

Weighted sample_weighted(const std::function<double(const Eigen::VectorXd&)>& log_density, std::size_t d,
                         const PosteriorOptions& opt, std::mt19937_64& g) {
    if (d == 0 || opt.samples < 10 || opt.max_stages < 1 || !(opt.level > 0.0 && opt.level < 1.0))
        throw std::invalid_argument("sample_posterior: d >= 1, samples >= 10, max_stages >= 1, level in (0, 1)");
    const Eigen::Index di = static_cast<Eigen::Index>(d);
    Stage st;
    for (std::size_t i = 0; i < opt.samples; ++i) {
        Eigen::VectorXd u(di);
        for (Eigen::Index k = 0; k < di; ++k) u(k) = unit_uniform(g());
        st.log_w.push_back(log_density(u));
        st.u.push_back(std::move(u));
    }
    std::vector<double> w = normalised_weights(st.log_w);
    double ess = effective_sample_size(w);
    Eigen::VectorXd m;
    Eigen::MatrixXd c;
    moments(st, w, m, c);
    int stage = 1;
    for (; stage < opt.max_stages && ess < opt.min_ess; ++stage) {
        const double floor_sd = 0.05 / std::pow(4.0, stage - 1);
        Eigen::MatrixXd cov = 4.0 * c + floor_sd * floor_sd * Eigen::MatrixXd::Identity(di, di);
        const Eigen::LLT<Eigen::MatrixXd> llt(cov);
        const Eigen::MatrixXd L = llt.matrixL();
        const double log_norm = -0.5 * static_cast<double>(d) * std::log(2.0 * std::numbers::pi) -
                                L.diagonal().array().log().sum();
        Stage next;
        std::size_t tried = 0, accepted = 0;
        while (next.u.size() < opt.samples) {
            Eigen::VectorXd u(di);
            if (unit_uniform(g()) < k_defensive) {
                for (Eigen::Index k = 0; k < di; ++k) u(k) = unit_uniform(g());
                next.u.push_back(u);
                continue;
            }
            // Rejection inside the cube, counted for the normalisation; a
            // proposal that is almost all outside gives up and draws uniformly.
            for (int attempt = 0; attempt < 1000; ++attempt) {
                Eigen::VectorXd e(di);
                for (Eigen::Index k = 0; k < di; ++k) e(k) = standard_normal(g);
                u = m + L * e;
                ++tried;
                if (in_cube(u)) {
                    ++accepted;
                    break;
                }
            }
            if (!in_cube(u))
                for (Eigen::Index k = 0; k < di; ++k) u(k) = unit_uniform(g());
            next.u.push_back(u);
        }
        const double z = accepted > 0 ? static_cast<double>(accepted) / static_cast<double>(tried) : 1.0;
        for (const Eigen::VectorXd& u : next.u) {
            const Eigen::VectorXd e = llt.matrixL().solve(u - m);
            const double qn = std::exp(log_norm - 0.5 * e.squaredNorm()) / z;
            const double q = (1.0 - k_defensive) * qn + k_defensive;
            next.log_w.push_back(log_density(u) - std::log(q));
        }
        std::vector<double> wn = normalised_weights(next.log_w);
        st = std::move(next);
        w = std::move(wn);
        ess = effective_sample_size(w);
        moments(st, w, m, c);
    }
    Weighted out;
    const double total = std::accumulate(w.begin(), w.end(), 0.0);
    for (double& v : w) v /= total;
    out.st = std::move(st);
    out.w = std::move(w);
    out.ess = ess;
    out.stages = stage;
    return out;
}

PosteriorSummary summarise(const Stage& st, const std::vector<double>& w, double ess, int stages,
                           const PosteriorOptions& opt, std::mt19937_64& g) {
    const Eigen::Index di = st.u.front().size();
    Eigen::VectorXd m;
    Eigen::MatrixXd c;
    moments(st, w, m, c);

    PosteriorSummary s;
    s.ess = ess;
    s.stages = stages;
    s.mean = m;
    s.covariance = c;
    s.correlation = Eigen::MatrixXd::Identity(di, di);
    for (Eigen::Index i = 0; i < di; ++i)
        for (Eigen::Index j = 0; j < di; ++j)
            if (i != j && c(i, i) > 0.0 && c(j, j) > 0.0) s.correlation(i, j) = c(i, j) / std::sqrt(c(i, i) * c(j, j));
    const double a = 0.5 * (1.0 - opt.level);
    for (Eigen::Index k = 0; k < di; ++k) {
        std::vector<double> v(st.u.size());
        for (std::size_t i = 0; i < v.size(); ++i) v[i] = st.u[i](k);
        ParameterInterval pi;
        pi.median = weighted_quantile(v, w, 0.5);
        pi.lower = weighted_quantile(v, w, a);
        pi.upper = weighted_quantile(v, w, 1.0 - a);
        pi.fraction = pi.upper - pi.lower;
        pi.identified = pi.fraction <= opt.identifiable_fraction;
        pi.at_lower_bound = pi.lower < 0.01;
        pi.at_upper_bound = pi.upper > 0.99;
        s.intervals.push_back(pi);
    }
    // Systematic resampling: draws with equal weight, for propagating the
    // parameter uncertainty to derived quantities (c and phi).
    const double total = std::accumulate(w.begin(), w.end(), 0.0);
    const double step = total / static_cast<double>(std::max<std::size_t>(opt.draws, 1));
    double target = unit_uniform(g()) * step, cum = 0.0;
    for (std::size_t i = 0; i < st.u.size() && s.draws.size() < opt.draws; ++i) {
        cum += w[i];
        while (cum > target && s.draws.size() < opt.draws) {
            s.draws.push_back(st.u[i]);
            target += step;
        }
    }
    return s;
}

}  // namespace

PosteriorSummary sample_posterior(const std::function<double(const Eigen::VectorXd&)>& log_density, std::size_t d,
                                  const PosteriorOptions& opt) {
    std::mt19937_64 g(opt.seed);
    const Weighted s = sample_weighted(log_density, d, opt, g);
    return summarise(s.st, s.w, s.ess, s.stages, opt, g);
}

PosteriorSummary sample_posterior_mixture(
    const std::vector<std::function<double(const Eigen::VectorXd&)>>& log_densities, std::size_t d,
    const PosteriorOptions& opt) {
    if (log_densities.empty()) throw std::invalid_argument("sample_posterior_mixture: no density");
    std::mt19937_64 g(opt.seed);
    Stage all;
    std::vector<double> w;
    int stages = 0;
    const double share = 1.0 / static_cast<double>(log_densities.size());
    for (const auto& f : log_densities) {
        Weighted s = sample_weighted(f, d, opt, g);
        stages = std::max(stages, s.stages);
        for (std::size_t i = 0; i < s.w.size(); ++i) {
            all.u.push_back(std::move(s.st.u[i]));
            w.push_back(share * s.w[i]);
        }
    }
    return summarise(all, w, effective_sample_size(w), stages, opt, g);
}

}  // namespace shearlab
