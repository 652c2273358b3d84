#include "core/eigen_dense.hpp"

#include "study/calibration/effect_selection.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <limits>
#include <stdexcept>
#include <utility>

#include "study/analysis/curve_metrics.hpp"
#include "study/analysis/sensitivity.hpp"
#include "study/calibration/nlopt_minimize.hpp"
#include "study/io/measured_curve.hpp"
#include "study/io/output.hpp"

namespace shearlab {

double FittedParameter::range_low() const {
    if (!std::isfinite(lower)) return std::numeric_limits<double>::quiet_NaN();
    return std::isfinite(stderr_value) ? std::clamp(value - 2.0 * stderr_value, lower, upper) : lower;
}
double FittedParameter::range_high() const {
    if (!std::isfinite(upper)) return std::numeric_limits<double>::quiet_NaN();
    return std::isfinite(stderr_value) ? std::clamp(value + 2.0 * stderr_value, lower, upper) : upper;
}

namespace {

constexpr double k_inf = std::numeric_limits<double>::infinity();

// One test on its fixed common grid.
struct GridTest {
    std::string name;
    std::vector<double> x, measured, measured_v, sd;
    std::vector<std::vector<double>> reps;  // the seed replicates on x (or none)
    double range = 1.0;
    double peak_measured = 0.0;
    double h = 0.0;
    const LoopTest* source = nullptr;
};

void check_signal(const SignalCurve& c, const std::string& who) {
    if (c.x_m.size() < 2 || c.force_N.size() != c.x_m.size() ||
        (!c.vertical_m.empty() && c.vertical_m.size() != c.x_m.size()))
        throw std::invalid_argument(who + ": at least 2 points, force (and vertical) as long as x");
    for (std::size_t i = 0; i < c.x_m.size(); ++i)
        if (!std::isfinite(c.x_m[i]) || !std::isfinite(c.force_N[i]) ||
            (!c.vertical_m.empty() && !std::isfinite(c.vertical_m[i])) || (i > 0 && !(c.x_m[i] > c.x_m[i - 1])))
            throw std::invalid_argument(who + ": x must be finite and increasing, F and v finite (point " +
                                        std::to_string(i + 1) + ")");
}

// y(x) of (xs, ys) on the increasing grid q, linear, extrapolated linearly
// beyond the ends (one pass: both are increasing).
std::vector<double> onto(const std::vector<double>& xs, const std::vector<double>& ys, const std::vector<double>& q) {
    std::vector<double> out(q.size());
    const std::size_t n = xs.size();
    std::size_t j = 0;
    for (std::size_t i = 0; i < q.size(); ++i) {
        while (j + 2 < n && xs[j + 1] < q[i]) ++j;
        const double t = (q[i] - xs[j]) / (xs[j + 1] - xs[j]);
        out[i] = ys[j] + t * (ys[j + 1] - ys[j]);
    }
    return out;
}

double peak_of(const std::vector<double>& f, double h, double cutoff) {
    const std::vector<double> s = spectral_lowpass(f, h, cutoff);
    return *std::max_element(s.begin(), s.end());
}

std::vector<GridTest> make_grids(const std::vector<LoopTest>& tests, const SelectionOptions& opt) {
    std::vector<GridTest> g;
    for (const LoopTest& t : tests) {
        check_signal(t.measured, "measured curve of '" + t.name + "'");
        check_signal(t.model, "model curve of '" + t.name + "'");
        if (!t.model_sd_N.empty() && t.model_sd_N.size() != t.model.x_m.size())
            throw std::invalid_argument("seed band of '" + t.name + "': one value per model point");
        const double lo = std::max(t.measured.x_m.front(), t.model.x_m.front());
        const double hi = std::min(t.measured.x_m.back(), t.model.x_m.back());
        std::size_t inside = 0;
        for (const double x : t.measured.x_m)
            if (x >= lo && x <= hi) ++inside;
        double h = opt.grid_step_m;
        if (!(h > 0.0)) h = inside > 1 ? (hi - lo) / static_cast<double>(inside - 1) : 0.0;
        if (!(hi > lo) || !(h > 0.0) || (hi - lo) / h < 7.0)
            throw std::invalid_argument("'" + t.name + "': the common range of measured and model holds fewer than 8 grid points");
        GridTest gt;
        gt.name = t.name;
        gt.source = &t;
        gt.h = h;
        const std::size_t n = static_cast<std::size_t>(std::floor((hi - lo) / h * (1.0 + 1e-12))) + 1;
        for (std::size_t i = 0; i < n; ++i) gt.x.push_back(lo + h * static_cast<double>(i));
        gt.x.back() = std::min(gt.x.back(), hi);
        for (const double x : gt.x) gt.measured.push_back(interpolate_linear(t.measured.x_m, t.measured.force_N, x));
        if (!t.measured.vertical_m.empty())
            for (const double x : gt.x)
                gt.measured_v.push_back(interpolate_linear(t.measured.x_m, t.measured.vertical_m, x));
        if (!t.model_sd_N.empty()) gt.sd = onto(t.model.x_m, t.model_sd_N, gt.x);
        for (const std::vector<double>& r : t.model_replicates_N) {
            if (r.size() != t.model.x_m.size())
                throw std::invalid_argument("seed replicate of '" + t.name + "': one value per model point");
            gt.reps.push_back(onto(t.model.x_m, r, gt.x));
        }
        const auto [a, b] = std::minmax_element(gt.measured.begin(), gt.measured.end());
        gt.range = *b - *a;
        if (!(gt.range > 0.0)) throw std::invalid_argument("'" + t.name + "': the measured force does not vary");
        gt.peak_measured = peak_of(gt.measured, h, opt.peak_cutoff_m);
        g.push_back(std::move(gt));
    }
    return g;
}

// A candidate's parameter vector: its effects' parameters in order, then the
// force scale when it has one.
struct Layout {
    std::vector<const EffectDefinition*> effects;  // in registry order
    std::vector<EffectParameter> params;           // flat
    bool scale = false;
    // the last `levels` parameters are one force scale per test, in test
    // order (0: one scale for every test, the last parameter)
    std::size_t levels = 0;
};

Layout layout_of(std::vector<const EffectDefinition*> effects, const SelectionOptions& opt) {
    const auto& reg = effect_registry();
    auto pos = [&reg](const EffectDefinition* e) { return e - reg.data(); };
    std::sort(effects.begin(), effects.end(), [&pos](auto* a, auto* b) { return pos(a) < pos(b); });
    Layout l;
    l.effects = effects;
    bool scaling = false;
    for (const EffectDefinition* e : effects) {
        l.params.insert(l.params.end(), e->parameters.begin(), e->parameters.end());
        scaling = scaling || e->scales_force;
    }
    if (opt.force_scale && !scaling) {
        l.scale = true;
        l.params.push_back({"force_scale", "-", opt.scale_lower, opt.scale_upper, 1.0});
    }
    return l;
}

// The layout of the effects with a force scale of its own for every one of
// `tests` tests instead of one shared scale; nullopt when the effects carry
// no scale (a force factor: with a level per test it has nothing of its own).
std::optional<Layout> layout_with_levels(const std::vector<const EffectDefinition*>& effects,
                                         const SelectionOptions& opt, std::size_t tests) {
    Layout l = layout_of(effects, opt);
    if (!l.scale) return std::nullopt;
    const EffectParameter one = l.params.back();
    l.params.pop_back();
    for (std::size_t t = 0; t < tests; ++t) l.params.push_back(one);
    l.levels = tests;
    return l;
}

// The model with the effects at p, on each test's grid: force and vertical.
struct Curves {
    std::vector<std::vector<double>> force, vertical;
};

Curves evaluate(const Layout& l, const std::vector<double>& p, const std::vector<GridTest>& g,
                const std::vector<SignalCurve>* models = nullptr) {
    Curves c;
    for (std::size_t t = 0; t < g.size(); ++t) {
        SignalCurve s = models ? (*models)[t] : g[t].source->model;
        if (l.scale) {
            const double k = l.levels > 0 ? p[p.size() - l.levels + t] : p.back();
            for (double& f : s.force_N) f *= k;
        }
        std::size_t at = 0;
        for (const EffectDefinition* e : l.effects) {
            const std::vector<double> q(p.begin() + static_cast<std::ptrdiff_t>(at),
                                        p.begin() + static_cast<std::ptrdiff_t>(at + e->parameters.size()));
            at += e->parameters.size();
            s = e->apply(s, q, g[t].source->context);
        }
        c.force.push_back(onto(s.x_m, s.force_N, g[t].x));
        c.vertical.push_back(s.vertical_m.empty() ? std::vector<double>{} : onto(s.x_m, s.vertical_m, g[t].x));
    }
    return c;
}

double misfit_of(const Curves& c, const std::vector<GridTest>& g) {
    double s = 0.0;
    for (std::size_t t = 0; t < g.size(); ++t) {
        double ss = 0.0;
        for (std::size_t i = 0; i < g[t].x.size(); ++i) {
            const double e = (g[t].measured[i] - c.force[t][i]) / g[t].range;
            ss += e * e;
        }
        s += ss / static_cast<double>(g[t].x.size());
    }
    return s / static_cast<double>(g.size());
}

ErrorSummary errors_of(const Curves& c, const std::vector<GridTest>& g, const SelectionOptions& opt) {
    ErrorSummary e;
    double sn = 0.0, sp = 0.0;
    for (std::size_t t = 0; t < g.size(); ++t) {
        double ss = 0.0;
        for (std::size_t i = 0; i < g[t].x.size(); ++i) {
            const double r = (g[t].measured[i] - c.force[t][i]) / g[t].range;
            ss += r * r;
        }
        const double nrmse = std::sqrt(ss / static_cast<double>(g[t].x.size()));
        const double pk = peak_of(c.force[t], g[t].h, opt.peak_cutoff_m) / g[t].peak_measured - 1.0;
        e.names.push_back(g[t].name);
        e.test_nrmse.push_back(nrmse);
        e.test_peak_error_rel.push_back(pk);
        sn += nrmse * nrmse;
        sp += pk * pk;
    }
    e.nrmse = std::sqrt(sn / static_cast<double>(g.size()));
    e.peak_error_rel = std::sqrt(sp / static_cast<double>(g.size()));
    return e;
}

std::vector<ResidualInput> residual_inputs(const Curves& c, const std::vector<GridTest>& g) {
    std::vector<ResidualInput> in;
    for (std::size_t t = 0; t < g.size(); ++t) {
        ResidualInput r;
        r.name = g[t].name;
        r.normal_load_N = g[t].source->context.normal_load_N > 0.0 ? g[t].source->context.normal_load_N
                                                                    : std::numeric_limits<double>::quiet_NaN();
        r.x_m = g[t].x;
        r.measured_N = g[t].measured;
        r.model_N = c.force[t];
        r.model_sd_N = g[t].sd;
        r.measured_v_m = g[t].measured_v;  // the events read it alone; the dilation residual with the model's
        if (!g[t].measured_v.empty() && !c.vertical[t].empty()) r.model_v_m = c.vertical[t];
        in.push_back(std::move(r));
    }
    return in;
}

double van_der_corput(std::size_t i, std::size_t base) {
    double f = 1.0, r = 0.0;
    while (i > 0) {
        f /= static_cast<double>(base);
        r += f * static_cast<double>(i % base);
        i /= base;
    }
    return r;
}

struct Fit {
    std::vector<double> p;
    double misfit = k_inf;
    std::size_t evaluations = 0;
};

// `start`: an extra first start in physical units (empty: none).
Fit fit_layout(const Layout& l, const std::vector<GridTest>& g, const SelectionOptions& opt,
               const std::vector<double>& start = {}) {
    const std::size_t k = l.params.size();
    auto physical = [&l](const std::vector<double>& u) {
        std::vector<double> p(u.size());
        for (std::size_t i = 0; i < u.size(); ++i)
            p[i] = l.params[i].lower + std::clamp(u[i], 0.0, 1.0) * (l.params[i].upper - l.params[i].lower);
        return p;
    };
    const auto f = [&](const std::vector<double>& u) { return misfit_of(evaluate(l, physical(u), g), g); };
    static constexpr std::size_t primes[] = {2, 3, 5, 7, 11, 13, 17, 19};
    Fit best;
    const std::vector<double> lo(k, 0.0), hi(k, 1.0);
    const bool given = start.size() == k;
    for (std::size_t s = 0; s < std::max<std::size_t>(opt.starts, 1) + (given ? 1 : 0); ++s) {
        std::vector<double> u0(k);
        for (std::size_t i = 0; i < k; ++i) {
            const double span = l.params[i].upper - l.params[i].lower;
            if (given && s == 0) u0[i] = std::clamp((start[i] - l.params[i].lower) / span, 0.0, 1.0);
            else if (s == (given ? 1u : 0u)) u0[i] = (l.params[i].neutral - l.params[i].lower) / span;
            else u0[i] = van_der_corput(s - (given ? 1 : 0), primes[i % 8]);
        }
        // BOBYQA needs two dimensions at least; one parameter is searched by
        // Nelder-Mead's bounded cousin (Rowan's Sbplx).
        const nlopt_algorithm alg = k >= 2 ? NLOPT_LN_BOBYQA : NLOPT_LN_SBPLX;
        const NloptResult r = nlopt_minimize(f, u0, lo, hi, alg, opt.max_evaluations, 1e-8, 0.0);
        best.evaluations += static_cast<std::size_t>(r.evaluations);
        if (r.value < best.misfit) {
            best.misfit = r.value;
            best.p = physical(r.x);
        }
    }
    return best;
}

// Leave one test out: the layout fitted on the other tests, its misfit on
// the left-out one, the mean over the tests (NaN below 3 tests).
double cv_misfit_of(const Layout& l, const std::vector<GridTest>& g, const SelectionOptions& opt) {
    if (g.size() < 3) return std::numeric_limits<double>::quiet_NaN();
    double s = 0.0;
    for (std::size_t t = 0; t < g.size(); ++t) {
        std::vector<GridTest> rest;
        for (std::size_t u = 0; u < g.size(); ++u)
            if (u != t) rest.push_back(g[u]);
        const std::vector<GridTest> one{g[t]};
        std::vector<double> p;
        if (!l.params.empty()) p = fit_layout(l, rest, opt).p;
        s += misfit_of(evaluate(l, p, one), one);
    }
    return s / static_cast<double>(g.size());
}

// e = (F_meas - F_eff) / R_t over all tests, concatenated.
Eigen::VectorXd residual_vector(const Curves& c, const std::vector<GridTest>& g) {
    std::size_t n = 0;
    for (const GridTest& t : g) n += t.x.size();
    Eigen::VectorXd e(static_cast<Eigen::Index>(n));
    Eigen::Index at = 0;
    for (std::size_t t = 0; t < g.size(); ++t)
        for (std::size_t i = 0; i < g[t].x.size(); ++i) e(at++) = (g[t].measured[i] - c.force[t][i]) / g[t].range;
    return e;
}

// Sandwich standard errors (header comment), inflated by n / n_eff.
std::vector<double> standard_errors(const Layout& l, const std::vector<double>& p, const std::vector<GridTest>& g,
                                    double n_eff) {
    const std::size_t k = p.size();
    const Eigen::VectorXd e0 = residual_vector(evaluate(l, p, g), g);
    const Eigen::Index n = e0.size();
    Eigen::MatrixXd J(n, static_cast<Eigen::Index>(k));
    for (std::size_t j = 0; j < k; ++j) {
        const EffectParameter& q = l.params[j];
        const double step = 1e-3 * (q.upper - q.lower);
        std::vector<double> a = p, b = p;
        a[j] = std::min(q.upper, p[j] + step);
        b[j] = std::max(q.lower, p[j] - step);
        const Eigen::VectorXd ea = residual_vector(evaluate(l, a, g), g);
        const Eigen::VectorXd eb = residual_vector(evaluate(l, b, g), g);
        J.col(static_cast<Eigen::Index>(j)) = (ea - eb) / (a[j] - b[j]);
    }
    Eigen::VectorXd w(n);
    Eigen::Index at = 0;
    for (const GridTest& t : g)
        for (std::size_t i = 0; i < t.x.size(); ++i)
            w(at++) = static_cast<double>(n) / (static_cast<double>(g.size()) * static_cast<double>(t.x.size()));
    const Eigen::MatrixXd A = J.transpose() * w.asDiagonal() * J;
    const Eigen::MatrixXd B = J.transpose() * w.cwiseProduct(w).asDiagonal() * J;
    std::vector<double> se(k, k_inf);
    const Eigen::FullPivLU<Eigen::MatrixXd> lu(A);
    if (!lu.isInvertible() || static_cast<Eigen::Index>(k) >= n) return se;
    const Eigen::MatrixXd Ai = lu.inverse();
    const double sigma2 = e0.squaredNorm() / static_cast<double>(n - static_cast<Eigen::Index>(k));
    const double inflate = static_cast<double>(n) / std::max(1.0, n_eff);
    const Eigen::MatrixXd cov = sigma2 * inflate * (Ai * B * Ai);
    for (std::size_t j = 0; j < k; ++j) {
        const double v = cov(static_cast<Eigen::Index>(j), static_cast<Eigen::Index>(j));
        se[j] = v >= 0.0 && std::isfinite(v) ? std::sqrt(v) : k_inf;
    }
    return se;
}

double summed_n_eff(const Curves& c, const std::vector<GridTest>& g) {
    double ne = 0.0;
    for (std::size_t t = 0; t < g.size(); ++t) {
        std::vector<double> r(g[t].x.size());
        for (std::size_t i = 0; i < r.size(); ++i) r[i] = g[t].measured[i] - c.force[t][i];
        ne += effective_sample_size(r);
    }
    return ne;
}

double runs_z_of(const Curves& c, const std::vector<GridTest>& g) {
    std::vector<double> r;
    for (std::size_t t = 0; t < g.size(); ++t)
        for (std::size_t i = 0; i < g[t].x.size(); ++i) r.push_back(g[t].measured[i] - c.force[t][i]);
    return runs_test_z(r);
}

std::string join_names(const std::vector<const EffectDefinition*>& e) {
    std::string s;
    for (const EffectDefinition* d : e) {
        if (!s.empty()) s += '+';
        s += d->name;
    }
    return s;
}

// One candidate fitted, with its curves kept for the report.
// The candidate's fit includes the overall force scale.
// BIC on the effective sample size: n_e ln S + k ln n_e.
// S is floored at 1e-8 (an NRMSE of 0.01 %, below any instrument's
// resolution): below it ln S would reward the optimiser's round-off, and a
// noise-free record would prefer whichever fit stopped closest to zero.
double bic_of(double s, std::size_t k, double n_e) {
    return n_e * std::log(std::max(s, 1e-8)) + static_cast<double>(k) * std::log(n_e);
}

// A fitted value within 1e-6 of the range from a bound of it.
bool at_bound_of(double v, double lower, double upper) {
    return v <= lower + 1e-6 * (upper - lower) || v >= upper - 1e-6 * (upper - lower);
}

// Appends a clause to a candidate's note ("; " between clauses).
void add_note(CandidateResult& c, const std::string& text) {
    if (!c.note.empty()) c.note += "; ";
    c.note += text;
}

bool carries_scale(const CandidateResult& c) {
    return std::any_of(c.parameters.begin(), c.parameters.end(),
                       [](const FittedParameter& q) { return q.name == "force_scale"; });
}

struct Scored {
    CandidateResult result;
    Curves curves;
    std::vector<const EffectDefinition*> effects;  // an apparatus candidate's rows
    std::vector<double> p;                         // its fitted parameters (physical)
    bool nested_done = false;                      // the fit with a level per test (select_effect)
    double nested_misfit = std::numeric_limits<double>::quiet_NaN();
    std::size_t nested_k = 0;
};

Scored score_apparatus(const std::vector<const EffectDefinition*>& effects, const std::vector<GridTest>& g,
                       const SelectionOptions& opt) {
    const auto t0 = std::chrono::steady_clock::now();
    const Layout l = layout_of(effects, opt);
    Scored s;
    CandidateResult& c = s.result;
    c.name = join_names(l.effects);
    for (const EffectDefinition* e : l.effects) c.effects.push_back(e->name);
    c.site = "apparatus";
    const Fit f = fit_layout(l, g, opt);
    s.curves = evaluate(l, f.p, g);
    s.effects = l.effects;
    s.p = f.p;
    c.fitted = true;
    c.misfit = f.misfit;
    c.k = l.params.size();
    c.evaluations = f.evaluations;
    c.n_eff_after = summed_n_eff(s.curves, g);
    c.runs_z_after = runs_z_of(s.curves, g);
    const std::vector<double> se = standard_errors(l, f.p, g, c.n_eff_after);
    std::size_t at = 0;
    for (const EffectDefinition* e : l.effects)
        for (const EffectParameter& q : e->parameters) {
            FittedParameter fp;
            fp.name = e->name;
            fp.name += '.';
            fp.name += q.name;
            fp.unit = q.unit;
            fp.value = f.p[at];
            fp.stderr_value = se[at];
            fp.at_bound = at_bound_of(f.p[at], q.lower, q.upper);
            fp.lower = q.lower;
            fp.upper = q.upper;
            c.parameters.push_back(fp);
            ++at;
        }
    if (l.scale)
        c.parameters.push_back(
            {"force_scale", "-", f.p.back(), se.back(), at_bound_of(f.p.back(), opt.scale_lower, opt.scale_upper)});
    if (opt.cross_validation) c.cv_misfit = cv_misfit_of(l, g, opt);
    c.error_after = errors_of(s.curves, g, opt);
    c.wall_time_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    return s;
}

Scored score_dem(const EffectDefinition& e, const std::vector<GridTest>& g, const SelectionOptions& opt,
                 const DemRefit& dem) {
    Scored s;
    CandidateResult& c = s.result;
    c.name = e.name;
    c.effects = {e.name};
    c.site = "dem";
    if (!dem) {
        c.note = "not re-simulated: no DEM refit was given";
        return s;
    }
    const auto t0 = std::chrono::steady_clock::now();
    const DemRefitResult r = dem(e);
    c.dem_runs = r.runs;
    if (!r.ok || r.model.size() != g.size() || r.values.size() != e.parameters.size()) {
        // a refit that made no run was not attempted (e.g. its key is calibrated already)
        c.note = r.ok            ? "the DEM refit returned the wrong number of curves or values"
                 : r.runs == 0 ? "not re-simulated: " + r.error
                               : "DEM refit failed: " + r.error;
        return s;
    }
    for (std::size_t t = 0; t < g.size(); ++t) check_signal(r.model[t], "re-simulated curve of '" + g[t].name + "'");
    Layout l;  // the re-simulated curves as they are: no apparatus effect
    s.curves = evaluate(l, {}, g, &r.model);
    c.fitted = true;
    c.misfit = misfit_of(s.curves, g);
    c.k = e.parameters.size();
    c.n_eff_after = summed_n_eff(s.curves, g);
    c.runs_z_after = runs_z_of(s.curves, g);
    for (std::size_t i = 0; i < e.parameters.size(); ++i) {
        FittedParameter fp;
        fp.name = e.name;
        fp.name += '.';
        fp.name += e.parameters[i].name;
        fp.unit = e.parameters[i].unit;
        fp.value = r.values[i];
        fp.stderr_value = i < r.stderrs.size() ? r.stderrs[i] : k_inf;
        fp.lower = e.parameters[i].lower;
        fp.upper = e.parameters[i].upper;
        c.parameters.push_back(fp);
    }
    c.error_after = errors_of(s.curves, g, opt);
    c.wall_time_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    return s;
}

double noise_misfit(const std::vector<GridTest>& g, const PooledResidualStats& before) {
    bool band = true;
    for (const GridTest& t : g) band = band && !t.sd.empty();
    double s = 0.0;
    for (std::size_t t = 0; t < g.size(); ++t) {
        double ms = 0.0;
        if (band) {
            for (const double v : g[t].sd) ms += v * v;
            ms /= static_cast<double>(g[t].sd.size());
        }
        // no band, or a band of zero (one replicate, or none): the measured
        // record's own point-to-point noise
        if (!(ms > 0.0)) ms = before.tests[t].noise_var_vn_N2;
        s += ms / (g[t].range * g[t].range);
    }
    return s / static_cast<double>(g.size());
}

// The seed noise correlated along x (every test has two or more replicates;
// see the header): per test, phi the pooled lag-1 autocorrelation of the
// replicates' deviations from their mean, and the residual's covariance
// under "no effect"
//   Sigma_ij = (1 + 1/R) s_i s_j phi^|i-j| + sigma_m^2 delta_ij,
// sigma_m^2 the white measurement noise (von Neumann's estimate of the
// residual less the seed noise's own share, (1 + 1/R) mean(s^2) (1 - phi)).
// The covariance depends on the replicates and on the residual before any
// effect only, so its Cholesky factors L are made once and whiten every
// candidate's residual, e = L^-1 r: under no effect e is white with unit
// variance.
struct Whitener {
    std::vector<Eigen::LLT<Eigen::MatrixXd>> factors;  // per test; none: the white model
    std::vector<double> phi, measurement_sd_N;         // per test
    double band_dof = 0.0;  // sum over tests of (R - 1) max(1, n (1 - phi) / (1 + phi))
    [[nodiscard]] bool active() const { return !factors.empty(); }
    // L^-1 (measured - curves) of test t
    [[nodiscard]] Eigen::VectorXd whiten(const std::vector<GridTest>& g, const Curves& c, std::size_t t) const {
        Eigen::VectorXd r(static_cast<Eigen::Index>(g[t].x.size()));
        for (std::size_t i = 0; i < g[t].x.size(); ++i) r(static_cast<Eigen::Index>(i)) = g[t].measured[i] - c.force[t][i];
        return factors[t].matrixL().solve(r);
    }
    // sum over tests of |L^-1 (measured - curves)|^2
    [[nodiscard]] double ss(const std::vector<GridTest>& g, const Curves& c) const {
        double s = 0.0;
        for (std::size_t t = 0; t < g.size(); ++t) s += whiten(g, c, t).squaredNorm();
        return s;
    }
};

Whitener make_whitener(const std::vector<GridTest>& g, const PooledResidualStats& before) {
    for (const GridTest& t : g)
        if (t.reps.size() < 2 || t.sd.empty()) return {};
    Whitener wh;
    for (std::size_t t = 0; t < g.size(); ++t) {
        const GridTest& gt = g[t];
        const std::size_t n = gt.x.size();
        const double reps = static_cast<double>(gt.reps.size());
        std::vector<double> mean(n, 0.0);
        for (const auto& r : gt.reps)
            for (std::size_t i = 0; i < n; ++i) mean[i] += r[i] / reps;
        double num = 0.0, den = 0.0;
        for (std::size_t i = 0; i < n; ++i)
            for (const auto& r : gt.reps) {
                const double d = r[i] - mean[i];
                den += d * d;
                if (i + 1 < n) num += d * (r[i + 1] - mean[i + 1]);
            }
        const double phi = den > 0.0 ? std::clamp(num / den, 0.0, 0.995) : 0.0;
        // the seed band's degrees of freedom: R - 1 per independent stretch
        wh.band_dof += (reps - 1.0) * std::max(1.0, static_cast<double>(n) * (1.0 - phi) / (1.0 + phi));
        const double inflate = 1.0 + 1.0 / reps;
        // the band smoothed along x: from R replicates each point's variance
        // has R - 1 degrees of freedom, and 1 / s^2 of so few has no finite
        // mean (a point where the replicates happen to agree would dominate
        // Q); the rms over a window of +-max(5, n / 10) points keeps its shape
        const std::size_t w = std::max<std::size_t>(5, n / 10);
        std::vector<double> band(n);
        for (std::size_t i = 0; i < n; ++i) {
            const std::size_t a = i > w ? i - w : 0, b = std::min(n - 1, i + w);
            double v = 0.0;
            for (std::size_t j = a; j <= b; ++j) v += gt.sd[j] * gt.sd[j];
            band[i] = std::sqrt(v / static_cast<double>(b - a + 1));
        }
        double ms = 0.0;
        for (const double s : band) ms += s * s / static_cast<double>(n);
        const double sigma_m2 = std::max(0.0, before.tests[t].noise_var_vn_N2 - inflate * ms * (1.0 - phi));
        std::vector<double> phi_pow(n);
        for (std::size_t k = 0; k < n; ++k) phi_pow[k] = std::pow(phi, static_cast<double>(k));
        Eigen::MatrixXd cov(static_cast<Eigen::Index>(n), static_cast<Eigen::Index>(n));
        for (std::size_t i = 0; i < n; ++i)
            for (std::size_t j = 0; j < n; ++j)
                cov(static_cast<Eigen::Index>(i), static_cast<Eigen::Index>(j)) =
                    inflate * band[i] * band[j] * phi_pow[i > j ? i - j : j - i] + (i == j ? sigma_m2 : 0.0);
        // a seed band of zero at a point (the replicates agree exactly, as at
        // the origin) is kept positive definite by a floor far below the noise
        const double floor_v = 1e-12 * std::max(cov.diagonal().maxCoeff(), 1e-300);
        for (std::size_t i = 0; i < n; ++i)
            cov(static_cast<Eigen::Index>(i), static_cast<Eigen::Index>(i)) += floor_v;
        Eigen::LLT<Eigen::MatrixXd> llt(cov);
        if (llt.info() != Eigen::Success) return {};
        wh.factors.push_back(std::move(llt));
        wh.phi.push_back(phi);
        wh.measurement_sd_N.push_back(std::sqrt(sigma_m2));
    }
    return wh;
}

// The noise check of the residual measured - curves through the whitener:
// Q = sum e^2 / n and the runs test of e, read as in the white case. Q is a
// ratio of the residual's mean square to a seed band estimated from R
// replicates: under no effect about F(n, nu), nu the band's degrees of
// freedom; the bound is its quantile at the runs test's z (3: one-sided
// 0.13 %), and never below the white check's ratio.
NoiseCheck correlated_noise_check(const Whitener& wh, const std::vector<GridTest>& g, const Curves& c,
                                  const SelectionOptions& opt) {
    NoiseCheck nc;
    if (!wh.active()) return nc;
    nc.model = "correlated";
    std::vector<double> white;
    double q = 0.0, phi_sum = 0.0;
    std::size_t n_all = 0;
    for (std::size_t t = 0; t < g.size(); ++t) {
        const Eigen::VectorXd e = wh.whiten(g, c, t);
        q += e.squaredNorm();
        for (Eigen::Index i = 0; i < e.size(); ++i) white.push_back(e(i));
        phi_sum += wh.phi[t] * static_cast<double>(e.size());
        n_all += static_cast<std::size_t>(e.size());
    }
    nc.per_test_phi = wh.phi;
    nc.per_test_measurement_sd_N = wh.measurement_sd_N;
    nc.q = q / static_cast<double>(n_all);
    nc.phi = phi_sum / static_cast<double>(n_all);
    nc.runs_z = runs_test_z(white);
    nc.band_dof = wh.band_dof;
    nc.q_bound = std::max(opt.noise_variance_ratio,
                          f_quantile_upper(static_cast<double>(n_all), wh.band_dof, opt.noise_runs_z));
    nc.consistent = nc.runs_z >= -opt.noise_runs_z && nc.q <= nc.q_bound;
    return nc;
}

struct Support {
    double delta_bic = 0.0, reduction = 0.0, removed = 0.0;
    bool ok = false;
};

// after_is_noise: the residual after the candidate passes the noise check;
// then the error reduction is not required (when the noise dominates the
// error, removing all the structure may still reduce it little).
Support support(double s_before, std::size_t k_before, double s_after, std::size_t k_after, double n_e,
                double s_noise, bool after_is_noise, const SelectionOptions& opt) {
    Support r;
    const double floor_s = 1e-300;
    r.delta_bic = bic_of(s_before, k_before, n_e) - bic_of(s_after, k_after, n_e);
    r.reduction = 1.0 - std::sqrt(std::max(s_after, 0.0) / std::max(s_before, floor_s));
    // the share of the misfit above the noise's that the effect takes out; a
    // fit that goes below the noise's level has taken it all (100 %, not more)
    r.removed = s_before > s_noise ? std::min(1.0, (s_before - s_after) / (s_before - s_noise)) : 0.0;
    r.ok = r.delta_bic >= opt.bic_threshold && (r.reduction >= opt.min_error_reduction || after_is_noise) &&
           r.removed >= opt.min_structure_removed;
    return r;
}

std::string fmt(double v, int digits = 3) {
    if (std::isnan(v)) return "n/a";  // an empty window (no post-peak part), a statistic not made
    char buf[64];
    std::snprintf(buf, sizeof buf, "%.*g", digits, v);
    return buf;
}

std::vector<std::string> describe(const PooledResidualStats& p, const SelectionOptions& opt) {
    std::vector<std::string> d;
    {
        std::string s = "runs test z = ";
        s += fmt(p.runs_z);
        s += p.runs_z < -opt.noise_runs_z ? " (long runs: structure)" : " (consistent with noise)";
        d.push_back(s);
    }
    {
        std::string s = "variance ratio to the noise = ";
        s += fmt(std::isfinite(p.variance_ratio) ? p.variance_ratio : p.noise_ratio_vn);
        s += std::isfinite(p.variance_ratio) ? " (seed band)" : " (von Neumann estimate)";
        d.push_back(s);
    }
    for (const ResidualStats& t : p.tests) {
        std::string s = t.name;
        s += ": dominant wavelength ";
        s += fmt(t.spectrum.dominant_wavelength_m * 1e3);
        s += " mm holding ";
        s += fmt(100.0 * t.spectrum.dominant_share, 2);
        s += " % of the variance; correlation with force ";
        s += fmt(t.corr_force, 2);
        s += ", displacement ";
        s += fmt(t.corr_displacement, 2);
        s += ", slope ";
        s += fmt(t.corr_slope, 2);
        s += "; mean residual pre-peak / peak / post-peak ";
        s += fmt(t.mean_pre_peak_N);
        s += " / ";
        s += fmt(t.mean_peak_N);
        s += " / ";
        s += fmt(t.mean_post_peak_N);
        s += " N";
        if (t.has_dilation) {
            s += "; dilation residual mean ";
            s += fmt(t.dilation_mean_m * 1e3);
            s += " mm";
        }
        d.push_back(s);
        for (const ResidualEvent& e : t.events) {
            std::string w = t.name;
            w += ": an abrupt drop of the measured force by ";
            w += fmt(-e.change_N);
            w += " N against the model (";
            w += fmt(e.change_sd, 2);
            w += " sd of one step) between ";
            w += fmt(e.x_start_m * 1e3);
            w += " and ";
            w += fmt(e.x_end_m * 1e3);
            w += " mm";
            if (e.has_vertical) {
                w += ", the vertical displacement changing by ";
                w += fmt(e.vertical_change_m * 1e3);
                w += " mm (";
                w += fmt(e.vertical_change_sd, 2);
                w += " sd of one step) over the same points";
            }
            w += ": a local event of the record, which no smooth effect makes";
            d.push_back(w);
        }
    }
    if (p.load_scaling.kind != "n/a") {
        std::string s = "across normal loads: ";
        s += p.load_scaling.kind;
        s += " (mean residual = ";
        s += fmt(p.load_scaling.mean_intercept_N);
        s += " N + ";
        s += fmt(p.load_scaling.mean_slope);
        s += " x load, R^2 = ";
        s += fmt(p.load_scaling.mean_r2, 2);
        s += ")";
        d.push_back(s);
    }
    return d;
}

}  // namespace

// The upper z-quantile of F(n1, n2): the f with P(F > f) = Phi(-z), from the
// F distribution function I_x(n1/2, n2/2), x = n1 f / (n1 f + n2) (the
// regularized incomplete beta function, study/analysis/sensitivity.hpp),
// inverted in x by bisection to double precision. +inf for n2 <= 0.
// (Paulson's normal approximation is 40 % high at n2 = 5 and has no finite
// value below n2 = 2.5: EffectSelection.FQuantile*, FewReplicates*.)
double f_quantile_upper(double n1, double n2, double z) {
    if (!(n1 > 0.0) || !(n2 > 0.0) || !std::isfinite(n1) || !std::isfinite(n2))
        return std::numeric_limits<double>::infinity();
    const double p = 0.5 * std::erfc(-z / std::sqrt(2.0));  // Phi(z), the lower probability
    double lo = 0.0, hi = 1.0;
    for (int it = 0; it < 200 && hi - lo > 1e-17; ++it) {
        const double mid = 0.5 * (lo + hi);
        if (regularized_incomplete_beta(0.5 * n1, 0.5 * n2, mid) < p)
            lo = mid;
        else
            hi = mid;
    }
    const double x = 0.5 * (lo + hi);
    if (!(x < 1.0)) return std::numeric_limits<double>::infinity();
    return n2 * x / (n1 * (1.0 - x));
}

SelectionReport select_effect(const std::vector<LoopTest>& tests, const std::vector<const EffectDefinition*>& candidates,
                              const SelectionOptions& opt, const DemRefit& dem) {
    if (tests.empty()) throw std::invalid_argument("effect selection: no test");
    if (candidates.empty()) throw std::invalid_argument("effect selection: no candidate");
    SelectionReport rep;
    rep.options = opt;
    const std::vector<GridTest> g = make_grids(tests, opt);
    const Layout none;
    const Curves base = evaluate(none, {}, g);
    rep.misfit_before = misfit_of(base, g);
    rep.error_before = errors_of(base, g, opt);
    rep.residual_before = analyse_residuals(residual_inputs(base, g), opt.residual);
    rep.misfit_noise = noise_misfit(g, rep.residual_before);
    if (opt.cross_validation && g.size() >= 3) rep.cv_misfit_before = rep.misfit_before;
    const Whitener whitener = make_whitener(g, rep.residual_before);
    // A residual whose mean square is at most a quarter of the noise's (its
    // rms at most half the noise sd), or below the BIC's floor of S, is consistent with
    // the noise whatever its runs: structure below the model's own noise cannot
    // be told from it (a noise-free record fitted to round-off has long runs of
    // nothing).
    const auto below_noise = [&rep](double misfit) { return misfit <= std::max(0.25 * rep.misfit_noise, 1e-8); };
    {
        const PooledResidualStats& p = rep.residual_before;
        const double ratio = std::isfinite(p.variance_ratio) ? p.variance_ratio : p.noise_ratio_vn;
        rep.noise_consistent_before =
            (p.runs_z >= -opt.noise_runs_z && ratio <= opt.noise_variance_ratio) || below_noise(rep.misfit_before);
        rep.noise_check = correlated_noise_check(whitener, g, base, opt);
        if (rep.noise_check.model == "correlated")
            rep.noise_consistent_before = rep.noise_check.consistent || below_noise(rep.misfit_before);
    }

    // Singles.
    std::vector<Scored> scored;
    for (const EffectDefinition* e : candidates) {
        if (e->site == EffectSite::apparatus) scored.push_back(score_apparatus({e}, g, opt));
        else scored.push_back(score_dem(*e, g, opt, dem));
    }
    // n_e: from the residual after the candidate with the smallest misfit.
    // A first value from the singles ranks them for the pairs; the final one
    // includes the pairs (when the truth is a pair, the best single leaves
    // structure that would count as correlation and weaken every criterion).
    const auto n_e_of = [&rep](const std::vector<Scored>& all) {
        const Scored* most = nullptr;
        for (const Scored& s : all)
            if (s.result.fitted && (most == nullptr || s.result.misfit < most->result.misfit)) most = &s;
        return most ? most->result.n_eff_after : rep.residual_before.n_eff;
    };
    double ne = std::max(n_e_of(scored), 2.0);
    const auto is_noise = [&](CandidateResult& c) {
        c.noise_consistent_after =
            (c.runs_z_after >= -opt.noise_runs_z && c.misfit <= opt.noise_variance_ratio * rep.misfit_noise) ||
            below_noise(c.misfit);
        return c.noise_consistent_after;
    };
    // The force scale alone (the calibrated level refitted, no effect): a
    // candidate carrying the scale must also beat it, or its evidence is the
    // scale's and not the effect's.
    std::optional<Scored> scale_only;
    if (opt.force_scale) {
        scale_only = score_apparatus({}, g, opt);
        scale_only->result.name = "force_scale";
        scale_only->result.note = "reference: the calibrated force level refitted, no effect";
        // The calibrated level is itself uncertain (a friction the data
        // cannot pin leaves the level free within its interval): with
        // correlated seed noise the check is also read after the level is
        // refitted, one parameter the calibration already had.
        if (rep.noise_check.model == "correlated" && !rep.noise_check.consistent) {
            const NoiseCheck scaled = correlated_noise_check(whitener, g, scale_only->curves, opt);
            rep.noise_check.q_scaled = scaled.q;
            rep.noise_check.runs_z_scaled = scaled.runs_z;
            if (scaled.model == "correlated" && scaled.consistent) {
                rep.noise_check.consistent = true;
                rep.noise_check.after_scale = true;
                rep.noise_consistent_before = true;
            }
        }
    }
    // A level of its own for every test (2 tests or more): each test's
    // calibrated level refitted alone, one parameter per test. The measured
    // specimens are independent packings, each stronger or weaker than the
    // model's mean; a candidate that explains the residual no better than
    // that, for its parameter count, is fitted to the specimens' levels.
    std::optional<CandidateResult> levels;
    if (opt.force_scale && opt.level_per_test && g.size() >= 2) {
        const auto t0 = std::chrono::steady_clock::now();
        CandidateResult c;
        c.name = "level_per_test";
        c.site = "apparatus";
        c.note = "reference: every test's calibrated force level refitted on its own, no effect";
        c.fitted = true;
        c.k = g.size();
        const Layout one_scale = layout_of({}, opt);
        std::vector<std::vector<double>> force(g.size()), vertical(g.size());
        double s_sum = 0.0;
        for (std::size_t t = 0; t < g.size(); ++t) {
            const std::vector<GridTest> one{g[t]};
            const Fit f = fit_layout(one_scale, one, opt);
            s_sum += f.misfit;
            c.evaluations += f.evaluations;
            c.parameters.push_back({"force_scale." + g[t].name, "-", f.p.back(), k_inf,
                                    at_bound_of(f.p.back(), opt.scale_lower, opt.scale_upper)});
            const Curves ct = evaluate(one_scale, f.p, one);
            force[t] = ct.force[0];
            vertical[t] = ct.vertical[0];
        }
        c.misfit = s_sum / static_cast<double>(g.size());
        Curves all;
        all.force = std::move(force);
        all.vertical = std::move(vertical);
        c.error_after = errors_of(all, g, opt);
        c.wall_time_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
        levels = std::move(c);
    }
    // The candidate fitted with a level of its own for every test (its
    // effect's parameters shared, one force scale per test), once per
    // candidate: what the effect explains beyond the specimens' levels.
    const auto nested_fit = [&](Scored& s) {
        if (s.nested_done) return;
        s.nested_done = true;
        if (!levels || !opt.level_per_test_nested || s.result.site != "apparatus" || s.effects.empty()) return;
        const std::optional<Layout> l = layout_with_levels(s.effects, opt, g.size());
        if (!l) return;
        std::vector<double> start(s.p.begin(), s.p.end() - 1);  // the effect's values, then its scale per test
        for (std::size_t t = 0; t < g.size(); ++t) start.push_back(s.p.back());
        const Fit f = fit_layout(*l, g, opt, start);
        s.nested_misfit = f.misfit;
        s.nested_k = l->params.size();
        s.result.evaluations += f.evaluations;
    };
    const auto vs_levels = [&](Scored& s) {
        CandidateResult& c = s.result;
        c.beats_levels = true;
        c.delta_bic_beyond_levels = std::numeric_limits<double>::quiet_NaN();
        if (!levels) return true;
        c.delta_bic_vs_levels = bic_of(levels->misfit, levels->k, ne) - c.bic;
        c.beats_levels = c.delta_bic_vs_levels >= 0.0;
        if (c.beats_levels) return true;
        // Or nested: the effect, added to a level of its own for every test,
        // must explain more than those levels alone, by the criterion's
        // threshold (a shared effect whose signature is not a level: an
        // offset at the start of every record, a shift of the rise).
        nested_fit(s);
        if (std::isfinite(s.nested_misfit)) {
            c.delta_bic_beyond_levels = bic_of(levels->misfit, levels->k, ne) - bic_of(s.nested_misfit, s.nested_k, ne);
            if (c.delta_bic_beyond_levels >= opt.bic_threshold) {
                c.beats_levels = true;
                return true;
            }
        }
        add_note(c, "not better than a level of its own for every test (Delta BIC " + fmt(c.delta_bic_vs_levels) +
                        (std::isfinite(c.delta_bic_beyond_levels)
                             ? ", and " + fmt(c.delta_bic_beyond_levels) + " added to those levels"
                             : std::string()) +
                        ")");
        return false;
    };
    const auto vs_scale = [&](CandidateResult& c) {
        c.beats_scale = true;
        if (!carries_scale(c) || !scale_only) return true;
        const CandidateResult& m = scale_only->result;
        const Support vs = support(m.misfit, m.k, c.misfit, c.k, ne, rep.misfit_noise, false, opt);
        c.delta_bic_vs_scale = vs.delta_bic;
        // Only the criterion: the scale may take most of the error, and what
        // is left for the effect can be small against the noise yet certain.
        c.beats_scale = vs.delta_bic >= opt.bic_threshold;
        if (c.beats_scale) return true;
        add_note(c, "not better than the force scale alone (Delta BIC " + fmt(vs.delta_bic) + ")");
        return false;
    };
    // member[i]: for a pair, the index of its better single; npos otherwise.
    constexpr std::size_t npos = static_cast<std::size_t>(-1);
    std::vector<std::size_t> member(scored.size(), npos);
    const double whitened_before = whitener.active() ? whitener.ss(g, base) : 0.0;
    const auto assess = [&](Scored& s, std::size_t m) {
        CandidateResult& c = s.result;
        if (!c.fitted) return;
        c.note.clear();
        const Support sp = support(rep.misfit_before, 0, c.misfit, c.k, ne, rep.misfit_noise, is_noise(c), opt);
        c.delta_bic = sp.delta_bic;
        c.bic = bic_of(c.misfit, c.k, ne);
        c.error_reduction = sp.reduction;
        c.structure_removed = sp.removed;
        bool ok = sp.ok;
        if (m != npos) {  // against its better member too
            const CandidateResult& b = scored[m].result;
            const Support vs = support(b.misfit, b.k, c.misfit, c.k, ne, rep.misfit_noise, is_noise(c), opt);
            if (!vs.ok) {
                c.note = "not better than ";
                c.note += b.name;
                c.note += " alone (Delta BIC ";
                c.note += fmt(vs.delta_bic);
                c.note += ")";
            }
            ok = ok && vs.ok;
        }
        // With correlated seed noise: the fit must take more out of the
        // whitened residual than k fitted parameters take out of noise,
        // Delta SS / k beyond F(k, nu)'s upper quantile (nu the band's
        // degrees of freedom), else the candidate is fitted to one packing.
        if (whitener.active() && c.k > 0) {
            c.whitened_delta_ss = whitened_before - whitener.ss(g, s.curves);
            const double kk = static_cast<double>(c.k);
            c.whitened_threshold = kk * f_quantile_upper(kk, whitener.band_dof, opt.noise_runs_z);
            if (!(c.whitened_delta_ss >= c.whitened_threshold)) {
                add_note(c, "within the correlated seed noise (whitened Delta SS " + fmt(c.whitened_delta_ss) + " < " +
                                fmt(c.whitened_threshold) + ")");
                ok = false;
            }
        }
        // Adequacy: the residual after the candidate must pass the noise
        // check of the decision `none` (through the whitener with correlated
        // seed noise). A candidate that takes the larger part of a residual
        // but leaves structure the noise cannot explain is not what the data
        // lack; the decision is then `unexplained`, with its share reported.
        const bool ok_before_adequacy = ok;
        c.adequate = true;
        if (opt.require_noise_after) {
            bool adequate = false;
            std::string stats;
            if (whitener.active()) {
                const NoiseCheck a = correlated_noise_check(whitener, g, s.curves, opt);
                adequate = (a.model == "correlated" && a.consistent) || below_noise(c.misfit);
                stats = "whitened runs z " + fmt(a.runs_z) + ", Q " + fmt(a.q) + " against " + fmt(a.q_bound);
            } else {
                adequate = is_noise(c);
                stats = "runs z " + fmt(c.runs_z_after) + ", misfit " +
                        fmt(rep.misfit_noise > 0.0 ? c.misfit / rep.misfit_noise : k_inf) + " times the noise's";
            }
            c.adequate = adequate;
            if (!adequate) {
                add_note(c, "structure remains after it (" + stats + ")");
                c.noise_check_after = stats;
                ok = false;
            }
        }
        // Cross-validation across the tests: the left-out tests predicted
        // better than by the model as it is, the force scale alone (when the
        // candidate carries it) and its better member (a pair).
        c.cv_passes = true;
        if (std::isfinite(c.cv_misfit)) {
            double ref = rep.cv_misfit_before;
            std::string against = "the model as it is";
            if (carries_scale(c) && scale_only && std::isfinite(scale_only->result.cv_misfit) &&
                scale_only->result.cv_misfit < ref) {
                ref = scale_only->result.cv_misfit;
                against = "the force scale alone";
            }
            if (m != npos && std::isfinite(scored[m].result.cv_misfit) && scored[m].result.cv_misfit < ref) {
                ref = scored[m].result.cv_misfit;
                against = scored[m].result.name + " alone";
            }
            c.cv_passes = c.cv_misfit < ref;
            if (!c.cv_passes) {
                add_note(c, "does not predict the left-out tests better than " + against + " (leave-one-test-out NRMSE " +
                                fmt(100.0 * std::sqrt(c.cv_misfit)) + " % against " + fmt(100.0 * std::sqrt(ref)) + " %)");
                ok = false;
            }
        }
        const bool scale_ok = vs_scale(c);
        const bool levels_ok = vs_levels(s);
        c.supported = scale_ok && levels_ok && ok;
        // supported but for what it leaves
        c.fails_only_adequacy = !c.adequate && ok_before_adequacy && c.cv_passes && scale_ok && levels_ok;
    };
    for (Scored& s : scored) assess(s, npos);
    // Pairs: among the best apparatus singles better than the model as it is,
    // and the best single with every other apparatus single (forward
    // selection: the second effect of a pair may explain little alone, the
    // part the first leaves).
    std::vector<std::size_t> order, all;
    for (std::size_t i = 0; i < scored.size(); ++i)
        if (scored[i].result.fitted && scored[i].result.site == "apparatus") all.push_back(i);
    std::sort(all.begin(), all.end(),
              [&scored](std::size_t a, std::size_t b) { return scored[a].result.delta_bic > scored[b].result.delta_bic; });
    for (const std::size_t i : all)
        if (scored[i].result.delta_bic > 0.0 && order.size() < opt.pair_candidates) order.push_back(i);
    std::vector<std::pair<std::size_t, std::size_t>> pairs;  // (better, other) by Delta BIC
    for (std::size_t a = 0; a < order.size(); ++a)
        for (std::size_t b = a + 1; b < order.size(); ++b) pairs.emplace_back(order[a], order[b]);
    if (!order.empty())
        for (const std::size_t i : all)
            if (i != order[0] && std::find(order.begin(), order.end(), i) == order.end()) pairs.emplace_back(order[0], i);
    for (const auto& [a, b] : pairs) {
        scored.push_back(score_apparatus({candidates[a], candidates[b]}, g, opt));
        member.push_back(a);
    }
    // The final n_e, and every candidate judged with it.
    ne = std::max(n_e_of(scored), 2.0);
    rep.n_eff_criterion = ne;
    for (std::size_t i = 0; i < scored.size(); ++i) assess(scored[i], member[i]);
    // A reference judged against the model as it is, with the final n_e.
    const auto judged = [&](CandidateResult c) {
        const Support sp = support(rep.misfit_before, 0, c.misfit, c.k, ne, rep.misfit_noise, false, opt);
        c.delta_bic = sp.delta_bic;
        c.bic = bic_of(c.misfit, c.k, ne);
        c.error_reduction = sp.reduction;
        c.structure_removed = sp.removed;
        return c;
    };
    if (scale_only) rep.force_scale_reference = judged(scale_only->result);
    if (levels) rep.level_per_test_reference = judged(*levels);

    const Scored* win = nullptr;
    const Scored* best_any = nullptr;
    for (const Scored& s : scored) {
        if (!s.result.fitted) continue;
        if (best_any == nullptr || s.result.delta_bic > best_any->result.delta_bic) best_any = &s;
        if (s.result.supported && (win == nullptr || s.result.delta_bic > win->result.delta_bic)) win = &s;
    }
    // Ambiguity: another candidate (not a pair holding the winner, nor a
    // member of the winning pair, nor one whose evidence is the force scale's,
    // nor a pair that is not supported against its better member)
    // within ambiguity_margin of its Delta BIC explains the residual about as
    // well: no name with confidence.
    const Scored* rival = nullptr;
    if (win) {
        const auto holds = [](const CandidateResult& a, const CandidateResult& b) {
            return std::all_of(b.effects.begin(), b.effects.end(), [&a](const std::string& e) {
                return std::find(a.effects.begin(), a.effects.end(), e) != a.effects.end();
            });
        };
        for (const Scored& s : scored) {
            // A pair that does not beat its better member is that member.
            if (&s == win || !s.result.fitted || !s.result.beats_scale || !s.result.beats_levels ||
                holds(s.result, win->result) ||
                holds(win->result, s.result) || (s.result.effects.size() > 1 && !s.result.supported))
                continue;
            if (s.result.delta_bic > win->result.delta_bic - opt.ambiguity_margin &&
                (rival == nullptr || s.result.delta_bic > rival->result.delta_bic))
                rival = &s;
        }
    }
    if (win && rival) {
        rep.error_after = rep.error_before;
        rep.residual_after = rep.residual_before;
        rep.decision = "unexplained";
        rep.reason = "ambiguous: ";
        rep.reason += win->result.name;
        rep.reason += " (Delta BIC ";
        rep.reason += fmt(win->result.delta_bic);
        rep.reason += ") and ";
        rep.reason += rival->result.name;
        rep.reason += " (Delta BIC ";
        rep.reason += fmt(rival->result.delta_bic);
        rep.reason += ") explain the residual alike; neither is named";
    } else if (win) {
        rep.decision = "effect";
        rep.effect = win->result.name;
        rep.effect_parameters = win->result.parameters;
        rep.error_after = win->result.error_after;
        rep.residual_after = analyse_residuals(residual_inputs(win->curves, g), opt.residual);
        rep.reason = win->result.name;
        rep.reason += ": Delta BIC ";
        rep.reason += fmt(win->result.delta_bic);
        rep.reason += ", error reduced by ";
        rep.reason += fmt(100.0 * win->result.error_reduction, 3);
        rep.reason += " %, ";
        rep.reason += fmt(100.0 * win->result.structure_removed, 3);
        rep.reason += " % of the structure removed";
    } else {
        rep.error_after = rep.error_before;
        rep.residual_after = rep.residual_before;
        if (rep.noise_consistent_before) {
            rep.decision = "none";
            rep.reason = "no candidate supported, and the residual is consistent with the model's noise";
        } else {
            rep.decision = "unexplained";
            rep.reason = "structure remains that no candidate removes";
            if (best_any) {
                rep.reason += "; the best, ";
                rep.reason += best_any->result.name;
                rep.reason += ", has Delta BIC ";
                rep.reason += fmt(best_any->result.delta_bic);
                rep.reason += " and removes ";
                rep.reason += fmt(100.0 * best_any->result.structure_removed, 3);
                rep.reason += " % of the structure";
                // the best supported but for what it leaves: the effect may be
                // there, beside structure the catalogue does not hold
                const Scored* part = nullptr;
                for (const Scored& s : scored)
                    if (s.result.fitted && s.result.fails_only_adequacy &&
                        (part == nullptr || s.result.delta_bic > part->result.delta_bic))
                        part = &s;
                if (part) {
                    rep.reason += "; ";
                    rep.reason += part->result.name;
                    rep.reason += " passes every condition but leaves structure the noise cannot explain (";
                    rep.reason += part->result.noise_check_after;
                    rep.reason += "): it may be in the data beside an effect the catalogue does not hold";
                }
            }
        }
    }
    rep.structure = describe(rep.decision == "effect" ? rep.residual_after : rep.residual_before, opt);
    for (std::size_t t = 0; t < g.size(); ++t) {
        LoopCurves lc;
        lc.name = g[t].name;
        lc.x_m = g[t].x;
        lc.measured_N = g[t].measured;
        lc.before_N = base.force[t];
        lc.after_N = rep.decision == "effect" && win ? win->curves.force[t] : base.force[t];
        const bool named = rep.decision == "effect" && win;
        // the vertical curves only where the record, the model and (when one is
        // named) the effect's curves all have them: never a "model after" that
        // the effect did not produce
        if (!g[t].measured_v.empty() && !base.vertical[t].empty() && (!named || !win->curves.vertical[t].empty())) {
            lc.measured_v_m = g[t].measured_v;
            lc.before_v_m = base.vertical[t];
            lc.after_v_m = named ? win->curves.vertical[t] : base.vertical[t];
        }
        rep.curves.push_back(std::move(lc));
    }
    for (Scored& s : scored) rep.candidates.push_back(std::move(s.result));
    return rep;
}

void withhold_effect(SelectionReport& r, const std::string& why) {
    if (r.decision != "effect" || !r.effect) return;
    r.withheld_effect = r.effect;
    r.withheld_reason = why;
    r.reason = "not named: " + *r.effect + " (" + r.reason + ") is supported, but " + why;
    r.decision = "unexplained";
    r.effect.reset();
    r.effect_parameters.clear();
    r.error_after = r.error_before;
    r.residual_after = r.residual_before;
    r.structure = describe(r.residual_before, r.options);
    for (LoopCurves& c : r.curves) {
        c.after_N = c.before_N;
        c.after_v_m = c.before_v_m;
    }
}

namespace {

nlohmann::json num(double v) { return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json(nullptr); }

nlohmann::json errors_json(const ErrorSummary& e) {
    nlohmann::json t = nlohmann::json::array();
    for (std::size_t i = 0; i < e.names.size(); ++i)
        t.push_back({{"name", e.names[i]}, {"nrmse", num(e.test_nrmse[i])}, {"peak_error_rel", num(e.test_peak_error_rel[i])}});
    return {{"nrmse", num(e.nrmse)}, {"peak_error_rel", num(e.peak_error_rel)}, {"tests", t}};
}

nlohmann::json params_json(const std::vector<FittedParameter>& ps) {
    nlohmann::json j = nlohmann::json::object();
    for (const FittedParameter& p : ps) {
        j[p.name] = {{"value", num(p.value)}, {"stderr", num(p.stderr_value)}, {"unit", p.unit}, {"at_bound", p.at_bound}};
        if (std::isfinite(p.lower)) j[p.name]["range_2se"] = {num(p.range_low()), num(p.range_high())};
    }
    return j;
}

}  // namespace

nlohmann::json to_json(const SelectionReport& r) {
    nlohmann::json j;
    j["decision"] = r.decision;
    j["effect"] = r.effect ? nlohmann::json(*r.effect) : nlohmann::json(nullptr);
    j["effect_parameters"] = params_json(r.effect_parameters);
    j["error_before"] = errors_json(r.error_before);
    j["error_after"] = errors_json(r.error_after);
    nlohmann::json c = nlohmann::json::array();
    for (const CandidateResult& x : r.candidates) {
        nlohmann::json e;
        e["name"] = x.name;
        e["effects"] = x.effects;
        e["site"] = x.site;
        e["fitted"] = x.fitted;
        if (!x.note.empty()) e["note"] = x.note;
        if (x.fitted) {
            e["criterion"] = {{"bic", num(x.bic)},
                              {"delta_bic", num(x.delta_bic)},
                              {"delta_bic_vs_force_scale", num(x.delta_bic_vs_scale)},
                              {"delta_bic_vs_level_per_test", num(x.delta_bic_vs_levels)},
                              {"delta_bic_beyond_level_per_test", num(x.delta_bic_beyond_levels)}};
            e["parameters_added"] = x.k;
            e["parameters"] = params_json(x.parameters);
            e["misfit"] = num(x.misfit);
            e["error_reduction"] = num(x.error_reduction);
            e["structure_removed"] = num(x.structure_removed);
            e["supported"] = x.supported;
            if (std::isfinite(x.whitened_delta_ss)) {
                e["whitened_delta_ss"] = x.whitened_delta_ss;
                e["whitened_threshold"] = num(x.whitened_threshold);
            }
            if (std::isfinite(x.cv_misfit))
                e["cross_validation"] = {{"left_out_nrmse", std::sqrt(x.cv_misfit)}, {"passes", x.cv_passes}};
            e["noise_consistent_after"] = x.noise_consistent_after;
            if (r.options.require_noise_after) e["leaves_noise_only"] = x.adequate;
            e["error_after"] = errors_json(x.error_after);
            e["residual_after"] = {{"n_eff", num(x.n_eff_after)}, {"runs_z", num(x.runs_z_after)}};
        }
        e["evaluations"] = x.evaluations;
        e["dem_runs"] = x.dem_runs;
        e["wall_time_s"] = x.wall_time_s;
        c.push_back(e);
    }
    j["candidates"] = c;
    j["residual_structure"] = {{"before", to_json(r.residual_before, true)},
                               {"after", to_json(r.residual_after, true)},
                               {"noise_consistent_before", r.noise_consistent_before},
                               {"noise_check",
                                r.noise_check.model == "correlated"
                                    ? nlohmann::json{{"model", "seed noise correlated along x (AR(1) from the replicates) "
                                                               "plus white measurement noise"},
                                                     {"phi", num(r.noise_check.phi)},
                                                     {"per_test_phi", r.noise_check.per_test_phi},
                                                     {"per_test_measurement_sd_N", r.noise_check.per_test_measurement_sd_N},
                                                     {"whitened_q", num(r.noise_check.q)},
                                                     {"whitened_q_bound", num(r.noise_check.q_bound)},
                                                     {"seed_band_dof", num(r.noise_check.band_dof)},
                                                     {"whitened_runs_z", num(r.noise_check.runs_z)},
                                                     {"whitened_q_level_refitted", num(r.noise_check.q_scaled)},
                                                     {"whitened_runs_z_level_refitted", num(r.noise_check.runs_z_scaled)},
                                                     {"consistent_after_level_refit", r.noise_check.after_scale},
                                                     {"consistent", r.noise_check.consistent}}
                                    : nlohmann::json{{"model", "white (no seed replicates)"}}},
                               {"description", r.structure}};
    const SelectionOptions& o = r.options;
    j["criterion"] = {{"name", "BIC on the effective sample size: n_e ln S + k ln n_e"},
                      {"n_e", num(r.n_eff_criterion)},
                      {"misfit_before", num(r.misfit_before)},
                      {"misfit_noise", num(r.misfit_noise)},
                      {"thresholds",
                       {{"delta_bic", o.bic_threshold},
                        {"min_error_reduction", o.min_error_reduction},
                        {"min_structure_removed", o.min_structure_removed},
                        {"noise_runs_z", o.noise_runs_z},
                        {"noise_variance_ratio", o.noise_variance_ratio},
                        {"ambiguity_margin", o.ambiguity_margin},
                        {"require_noise_after", o.require_noise_after}}},
                      {"cross_validation",
                       std::isfinite(r.cv_misfit_before)
                           ? nlohmann::json{{"kind", "leave one test out"},
                                            {"left_out_nrmse_before", std::sqrt(r.cv_misfit_before)},
                                            {"left_out_nrmse_force_scale",
                                             r.force_scale_reference ? num(std::sqrt(r.force_scale_reference->cv_misfit))
                                                                     : nlohmann::json(nullptr)}}
                           : nlohmann::json(nullptr)}};
    if (r.force_scale_reference) {
        const CandidateResult& f = *r.force_scale_reference;
        j["criterion"]["force_scale_reference"] = {{"delta_bic", num(f.delta_bic)},
                                                   {"misfit", num(f.misfit)},
                                                   {"parameters", params_json(f.parameters)},
                                                   {"error_after", errors_json(f.error_after)}};
    }
    if (r.level_per_test_reference) {
        const CandidateResult& f = *r.level_per_test_reference;
        j["criterion"]["level_per_test_reference"] = {{"bic", num(f.bic)},
                                                      {"delta_bic", num(f.delta_bic)},
                                                      {"misfit", num(f.misfit)},
                                                      {"parameters_added", f.k},
                                                      {"parameters", params_json(f.parameters)},
                                                      {"error_after", errors_json(f.error_after)}};
    }
    j["reason"] = r.reason;
    if (r.withheld_effect)
        j["withheld"] = {{"effect", *r.withheld_effect}, {"reason", r.withheld_reason}};
    return j;
}

void write_selection_report(const SelectionReport& r, const std::string& path) {
    write_text_atomic(path, to_json(r).dump(2) + "\n");
}

}  // namespace shearlab
