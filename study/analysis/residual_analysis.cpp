#include "study/analysis/residual_analysis.hpp"

#include <algorithm>
#include <cmath>
#include <memory>
#include <mutex>
#include <stdexcept>

#include <fftw3.h>

#include "study/analysis/curve_metrics.hpp"
#include "study/analysis/fftw_util.hpp"

namespace shearlab {
namespace {

constexpr double k_nan = std::numeric_limits<double>::quiet_NaN();


double mean_of(const std::vector<double>& v) {
    if (v.empty()) return 0.0;
    double s = 0.0;
    for (const double x : v) s += x;
    return s / static_cast<double>(v.size());
}

double mean_or_nan(double sum, std::size_t n) { return n == 0 ? k_nan : sum / static_cast<double>(n); }

// Least squares y = a + b x; R^2 (0 when y is constant).
struct Line {
    double a = 0.0, b = 0.0, r2 = 0.0;
};
Line fit_line(const std::vector<double>& x, const std::vector<double>& y) {
    const double mx = mean_of(x), my = mean_of(y);
    double sxx = 0.0, sxy = 0.0, syy = 0.0;
    for (std::size_t i = 0; i < x.size(); ++i) {
        sxx += (x[i] - mx) * (x[i] - mx);
        sxy += (x[i] - mx) * (y[i] - my);
        syy += (y[i] - my) * (y[i] - my);
    }
    Line l;
    l.b = sxx > 0.0 ? sxy / sxx : 0.0;
    l.a = my - l.b * mx;
    l.r2 = (sxx > 0.0 && syy > 0.0) ? sxy * sxy / (sxx * syy) : 0.0;
    return l;
}

// 1.4826 times the median absolute deviation from the median: the sd of a
// normal sample, robust to the few large values an event makes.
double robust_sd(std::vector<double> v) {
    if (v.empty()) return 0.0;
    const auto mid = v.begin() + static_cast<std::ptrdiff_t>(v.size() / 2);
    std::nth_element(v.begin(), mid, v.end());
    const double med = *mid;
    for (double& x : v) x = std::abs(x - med);
    std::nth_element(v.begin(), mid, v.end());
    return 1.4826 * *mid;
}

std::vector<double> steps_of(const std::vector<double>& v) {
    std::vector<double> d;
    for (std::size_t i = 1; i < v.size(); ++i) d.push_back(v[i] - v[i - 1]);
    return d;
}

// The events of the header comment.
std::vector<ResidualEvent> find_events(const ResidualInput& in, const std::vector<double>& r, double range,
                                       const ResidualOptions& opt, double& sigma) {
    std::vector<ResidualEvent> out;
    const std::vector<double> d = steps_of(r);
    sigma = robust_sd(d);
    const double sigma_v = in.measured_v_m.empty() ? 0.0 : robust_sd(steps_of(in.measured_v_m));
    const auto flagged = [&](std::size_t i) {
        return in.measured_N[i + 1] < in.measured_N[i] && std::abs(d[i]) > opt.event_sd * sigma &&
               std::abs(d[i]) > opt.event_fraction * range;
    };
    std::size_t floor = 0;  // the previous event's end: events never overlap
    for (std::size_t i = 0; i < d.size(); ++i) {
        if (!flagged(i)) continue;
        // one event: flagged points closer than event_merge_m to the last one
        std::size_t j = i;
        for (std::size_t k = i + 1; k < d.size() && in.x_m[k] - in.x_m[j + 1] < opt.event_merge_m; ++k)
            if (flagged(k)) j = k;
        // its edges: the neighbouring steps that fall too, by more than 3 sd
        // (a drop spread over a few readings)
        std::size_t a = i;
        while (a > floor && d[a - 1] < -3.0 * sigma && in.measured_N[a] < in.measured_N[a - 1]) --a;
        while (j + 1 < d.size() && d[j + 1] < -3.0 * sigma && in.measured_N[j + 2] < in.measured_N[j + 1]) ++j;
        ResidualEvent e;
        e.x_start_m = in.x_m[a];
        e.x_end_m = in.x_m[j + 1];
        e.change_N = r[j + 1] - r[a];
        e.change_sd = sigma > 0.0 ? std::abs(e.change_N) / sigma : std::numeric_limits<double>::infinity();
        if (!in.measured_v_m.empty()) {
            e.has_vertical = true;
            e.vertical_change_m = in.measured_v_m[j + 1] - in.measured_v_m[a];
            e.vertical_change_sd = sigma_v > 0.0 ? std::abs(e.vertical_change_m) / sigma_v
                                                 : (e.vertical_change_m == 0.0 ? 0.0 : std::numeric_limits<double>::infinity());
        }
        out.push_back(e);
        i = j;
        floor = j + 1;
    }
    return out;
}

void check_input(const ResidualInput& in) {
    const std::size_t n = in.x_m.size();
    const std::string who = "residual analysis of '" + in.name + "'";
    if (n < 8) throw std::invalid_argument(who + ": at least 8 points");
    auto same = [&](const std::vector<double>& v, bool optional, const char* what) {
        if ((optional && v.empty())) return;
        if (v.size() != n) throw std::invalid_argument(who + ": " + what + " must have one value per grid point");
        for (const double x : v)
            if (!std::isfinite(x)) throw std::invalid_argument(who + ": a value of " + what + " that is not finite");
    };
    same(in.x_m, false, "x_m");
    same(in.measured_N, false, "measured_N");
    same(in.model_N, false, "model_N");
    same(in.model_sd_N, true, "model_sd_N");
    same(in.measured_v_m, true, "measured_v_m");
    same(in.model_v_m, true, "model_v_m");
    const double h = (in.x_m.back() - in.x_m.front()) / static_cast<double>(n - 1);
    if (!(h > 0.0)) throw std::invalid_argument(who + ": the grid does not increase");
    for (std::size_t i = 1; i < n; ++i)
        if (std::abs(in.x_m[i] - in.x_m[i - 1] - h) > 1e-6 * h)
            throw std::invalid_argument(who + ": the grid is not uniform at point " + std::to_string(i + 1));
}

}  // namespace

std::vector<double> autocorrelation(const std::vector<double>& r, std::size_t max_lag) {
    const std::size_t n = r.size();
    if (n == 0) return {};
    max_lag = std::min(max_lag, n - 1);
    const double m = mean_of(r);
    double c0 = 0.0;
    for (const double x : r) c0 += (x - m) * (x - m);
    std::vector<double> rho(max_lag + 1, 0.0);
    if (!(c0 > 0.0)) return rho;
    rho[0] = 1.0;
    for (std::size_t k = 1; k <= max_lag; ++k) {
        double c = 0.0;
        for (std::size_t i = 0; i + k < n; ++i) c += (r[i] - m) * (r[i + k] - m);
        rho[k] = c / c0;
    }
    return rho;
}

double effective_sample_size(const std::vector<double>& r) {
    const std::size_t n = r.size();
    if (n < 2) return 1.0;
    // Lag by lag, stopping at the first rho_k <= 0 (the rest is never read).
    const double m = mean_of(r);
    double c0 = 0.0;
    for (const double x : r) c0 += (x - m) * (x - m);
    if (!(c0 > 0.0)) return static_cast<double>(n);
    double tau = 1.0;
    for (std::size_t k = 1; k <= n / 2; ++k) {
        double c = 0.0;
        for (std::size_t i = 0; i + k < n; ++i) c += (r[i] - m) * (r[i + k] - m);
        if (!(c > 0.0)) break;
        tau += 2.0 * c / c0;
    }
    return std::clamp(static_cast<double>(n) / tau, 1.0, static_cast<double>(n));
}

namespace {
struct Runs {
    std::size_t runs = 0, pos = 0, neg = 0;
    double mu = 0.0, var = 0.0;
};
Runs count_runs(const std::vector<double>& r) {
    Runs s;
    int last = 0;
    for (const double x : r) {
        const int sgn = x > 0.0 ? 1 : (x < 0.0 ? -1 : 0);
        if (sgn == 0) continue;
        (sgn > 0 ? s.pos : s.neg) += 1;
        if (sgn != last) ++s.runs;
        last = sgn;
    }
    const double np = static_cast<double>(s.pos), nm = static_cast<double>(s.neg), nn = np + nm;
    if (s.pos > 0 && s.neg > 0 && nn > 1.0) {
        s.mu = 2.0 * np * nm / nn + 1.0;
        s.var = (s.mu - 1.0) * (s.mu - 2.0) / (nn - 1.0);
    }
    return s;
}
}  // namespace

double runs_test_z(const std::vector<double>& r) {
    const Runs s = count_runs(r);
    return s.var > 0.0 ? (static_cast<double>(s.runs) - s.mu) / std::sqrt(s.var) : 0.0;
}

SpectrumSummary residual_spectrum(const std::vector<double>& r, double dx) {
    SpectrumSummary s;
    const std::size_t n = r.size();
    if (n < 4) return s;
    const std::size_t nc = n / 2 + 1;
    std::unique_ptr<double[], FftwFree> in(fftw_alloc_real(n));
    std::unique_ptr<fftw_complex[], FftwFree> out(fftw_alloc_complex(nc));
    if (!in || !out) throw std::runtime_error("residual_spectrum: FFTW could not allocate");
    fftw_plan plan = nullptr;
    {
        const std::lock_guard<std::mutex> lock(fftw_planner_mutex());
        plan = fftw_plan_dft_r2c_1d(static_cast<int>(n), in.get(), out.get(), FFTW_ESTIMATE);
    }
    if (plan == nullptr) throw std::runtime_error("residual_spectrum: FFTW could not create a plan");
    const double m = mean_of(r);
    for (std::size_t i = 0; i < n; ++i) in[i] = r[i] - m;
    fftw_execute(plan);
    {
        const std::lock_guard<std::mutex> lock(fftw_planner_mutex());
        fftw_destroy_plan(plan);
    }
    const double n2 = static_cast<double>(n) * static_cast<double>(n);
    double total = 0.0;
    std::size_t best = 1;
    for (std::size_t k = 1; k < nc; ++k) {
        const double w = (n % 2 == 0 && k == n / 2) ? 1.0 : 2.0;
        const double p = w * (out[k][0] * out[k][0] + out[k][1] * out[k][1]) / n2;
        s.wavelength_m.push_back(static_cast<double>(n) * dx / static_cast<double>(k));
        s.power.push_back(p);
        total += p;
        if (p > s.power[best - 1]) best = k;
    }
    s.dominant_wavelength_m = s.wavelength_m[best - 1];
    double band = 0.0;
    for (std::size_t k = best - 1; k <= best + 1; ++k)
        if (k >= 1 && k < nc) band += s.power[k - 1];
    s.dominant_share = total > 0.0 ? band / total : 0.0;
    return s;
}

double pearson(const std::vector<double>& a, const std::vector<double>& b) {
    const double ma = mean_of(a), mb = mean_of(b);
    double saa = 0.0, sbb = 0.0, sab = 0.0;
    for (std::size_t i = 0; i < a.size() && i < b.size(); ++i) {
        saa += (a[i] - ma) * (a[i] - ma);
        sbb += (b[i] - mb) * (b[i] - mb);
        sab += (a[i] - ma) * (b[i] - mb);
    }
    return (saa > 0.0 && sbb > 0.0) ? sab / std::sqrt(saa * sbb) : 0.0;
}

ResidualStats analyse_residual(const ResidualInput& in, const ResidualOptions& opt) {
    check_input(in);
    const std::size_t n = in.x_m.size();
    const double h = (in.x_m.back() - in.x_m.front()) / static_cast<double>(n - 1);
    ResidualStats s;
    s.name = in.name;
    s.normal_load_N = in.normal_load_N;
    s.n = n;
    const auto [fmin, fmax] = std::minmax_element(in.measured_N.begin(), in.measured_N.end());
    s.force_range_N = *fmax - *fmin;
    s.residual_N.resize(n);
    double ss = 0.0;
    for (std::size_t i = 0; i < n; ++i) {
        s.residual_N[i] = in.measured_N[i] - in.model_N[i];
        ss += s.residual_N[i] * s.residual_N[i];
    }
    const std::vector<double>& r = s.residual_N;
    s.mean_N = mean_of(r);
    s.rms_N = std::sqrt(ss / static_cast<double>(n));
    s.sd_N = std::sqrt(std::max(0.0, ss / static_cast<double>(n) - s.mean_N * s.mean_N));
    const std::vector<double> rho = autocorrelation(r, 1);
    s.lag1 = rho.size() > 1 ? rho[1] : 0.0;
    s.n_eff = effective_sample_size(r);
    const Runs runs = count_runs(r);
    s.runs = runs.runs;
    s.positive = runs.pos;
    s.negative = runs.neg;
    s.runs_z = runs_test_z(r);
    s.spectrum = residual_spectrum(r, h);

    // The model's shape: low-passed for its slope and its peak.
    const std::vector<double> smooth = spectral_lowpass(in.model_N, h, opt.slope_cutoff_m);
    std::vector<double> slope(n);
    for (std::size_t i = 0; i < n; ++i) {
        const std::size_t a = i == 0 ? 0 : i - 1, b = i + 1 < n ? i + 1 : n - 1;
        slope[i] = (smooth[b] - smooth[a]) / (in.x_m[b] - in.x_m[a]);
    }
    s.corr_force = pearson(r, in.model_N);
    s.corr_displacement = pearson(r, in.x_m);
    s.corr_slope = pearson(r, slope);
    const std::size_t ip =
        static_cast<std::size_t>(std::max_element(smooth.begin(), smooth.end()) - smooth.begin());
    s.peak_x_m = in.x_m[ip];
    const double level = opt.peak_fraction * smooth[ip];
    std::size_t lo = ip, hi = ip;
    while (lo > 0 && smooth[lo - 1] >= level) --lo;
    while (hi + 1 < n && smooth[hi + 1] >= level) ++hi;
    double pre = 0.0, at = 0.0, post = 0.0;
    for (std::size_t i = 0; i < n; ++i) {
        if (i < lo) {
            pre += r[i];
            ++s.n_pre_peak;
        } else if (i <= hi) {
            at += r[i];
            ++s.n_peak;
        } else {
            post += r[i];
            ++s.n_post_peak;
        }
    }
    s.mean_pre_peak_N = mean_or_nan(pre, s.n_pre_peak);
    s.mean_peak_N = mean_or_nan(at, s.n_peak);
    s.mean_post_peak_N = mean_or_nan(post, s.n_post_peak);

    if (!in.measured_v_m.empty() && !in.model_v_m.empty()) {
        s.has_dilation = true;
        double sm = 0.0, sq = 0.0;
        for (std::size_t i = 0; i < n; ++i) {
            const double e = in.measured_v_m[i] - in.model_v_m[i];
            sm += e;
            sq += e * e;
        }
        s.dilation_mean_m = sm / static_cast<double>(n);
        s.dilation_rms_m = std::sqrt(sq / static_cast<double>(n));
    }
    if (!in.model_sd_N.empty()) {
        double sv = 0.0;
        for (const double x : in.model_sd_N) sv += x * x;
        s.seed_band_rms_N = std::sqrt(sv / static_cast<double>(n));
        s.variance_ratio = sv > 0.0 ? ss / sv : std::numeric_limits<double>::infinity();
    }
    double dd = 0.0;
    for (std::size_t i = 1; i < n; ++i) dd += (r[i] - r[i - 1]) * (r[i] - r[i - 1]);
    s.noise_var_vn_N2 = dd / (2.0 * static_cast<double>(n - 1));
    s.events = find_events(in, r, s.force_range_N, opt, s.step_sd_N);
    return s;
}

PooledResidualStats analyse_residuals(const std::vector<ResidualInput>& in, const ResidualOptions& opt) {
    if (in.empty()) throw std::invalid_argument("residual analysis: no test");
    PooledResidualStats p;
    double s_rel = 0.0, ss_rel = 0.0, lag = 0.0, ss = 0.0, sv = 0.0, svn = 0.0;
    double runs = 0.0, mu = 0.0, var = 0.0;
    bool all_band = true;
    for (const ResidualInput& t : in) {
        p.tests.push_back(analyse_residual(t, opt));
        const ResidualStats& s = p.tests.back();
        p.n += s.n;
        p.n_eff += s.n_eff;
        const double range = s.force_range_N > 0.0 ? s.force_range_N : 1.0;
        for (const double x : s.residual_N) {
            s_rel += x / range;
            ss_rel += (x / range) * (x / range);
        }
        lag += s.lag1 * static_cast<double>(s.n);
        const Runs c = count_runs(s.residual_N);
        runs += static_cast<double>(c.runs);
        mu += c.mu;
        var += c.var;
        ss += s.rms_N * s.rms_N * static_cast<double>(s.n);
        svn += s.noise_var_vn_N2 * static_cast<double>(s.n);
        if (std::isnan(s.variance_ratio)) all_band = false;
        else sv += s.seed_band_rms_N * s.seed_band_rms_N * static_cast<double>(s.n);
    }
    const double nn = static_cast<double>(p.n);
    p.mean_rel = s_rel / nn;
    p.rms_rel = std::sqrt(ss_rel / nn);
    p.lag1 = lag / nn;
    p.runs_z = var > 0.0 ? (runs - mu) / std::sqrt(var) : 0.0;
    if (all_band) p.variance_ratio = sv > 0.0 ? ss / sv : std::numeric_limits<double>::infinity();
    p.noise_ratio_vn = svn > 0.0 ? ss / svn : std::numeric_limits<double>::infinity();

    std::vector<double> load, mean, rms;
    for (const ResidualStats& s : p.tests)
        if (std::isfinite(s.normal_load_N)) {
            load.push_back(s.normal_load_N);
            mean.push_back(s.mean_N);
            rms.push_back(s.rms_N);
        }
    const auto [lmin, lmax] = std::minmax_element(load.begin(), load.end());
    if (load.size() >= 2 && *lmax > *lmin) {
        const Line lm = fit_line(load, mean), lr = fit_line(load, rms);
        LoadScaling& ls = p.load_scaling;
        ls.mean_intercept_N = lm.a;
        ls.mean_slope = lm.b;
        ls.mean_r2 = lm.r2;
        ls.rms_intercept_N = lr.a;
        ls.rms_slope = lr.b;
        ls.rms_r2 = lr.r2;
        const double level = std::abs(mean_of(mean));
        const double change = std::abs(lm.b) * (*lmax - *lmin);
        const double at_mean_load = std::abs(lm.a + lm.b * mean_of(load));
        if (change < 0.5 * level) ls.kind = "offset";
        else if (std::abs(lm.a) < 0.25 * at_mean_load) ls.kind = "grows_with_load";
        else ls.kind = "mixed";
    }
    return p;
}

namespace {
nlohmann::json num(double v) { return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json(nullptr); }
}  // namespace

nlohmann::json to_json(const ResidualStats& s, bool with_spectrum) {
    nlohmann::json j;
    j["name"] = s.name;
    j["normal_load_N"] = num(s.normal_load_N);
    j["points"] = s.n;
    j["mean_N"] = s.mean_N;
    j["rms_N"] = s.rms_N;
    j["sd_N"] = s.sd_N;
    j["lag1_autocorrelation"] = s.lag1;
    j["n_eff"] = s.n_eff;
    j["runs"] = {{"runs", s.runs}, {"positive", s.positive}, {"negative", s.negative}, {"z", s.runs_z}};
    j["spectrum"] = {{"dominant_wavelength_mm", s.spectrum.dominant_wavelength_m * 1e3},
                     {"dominant_share", s.spectrum.dominant_share}};
    if (with_spectrum) {
        nlohmann::json wl = nlohmann::json::array(), pw = nlohmann::json::array();
        for (std::size_t k = 0; k < s.spectrum.power.size(); ++k) {
            wl.push_back(s.spectrum.wavelength_m[k] * 1e3);
            pw.push_back(s.spectrum.power[k]);
        }
        j["spectrum"]["wavelength_mm"] = wl;
        j["spectrum"]["power_N2"] = pw;
    }
    j["correlation"] = {{"force", s.corr_force}, {"displacement", s.corr_displacement}, {"slope", s.corr_slope}};
    j["peak_displacement_mm"] = s.peak_x_m * 1e3;
    j["windows"] = {{"pre_peak_mean_N", num(s.mean_pre_peak_N)},
                    {"peak_mean_N", num(s.mean_peak_N)},
                    {"post_peak_mean_N", num(s.mean_post_peak_N)},
                    {"pre_peak_points", s.n_pre_peak},
                    {"peak_points", s.n_peak},
                    {"post_peak_points", s.n_post_peak}};
    if (s.has_dilation)
        j["dilation"] = {{"mean_mm", s.dilation_mean_m * 1e3}, {"rms_mm", s.dilation_rms_m * 1e3}};
    else
        j["dilation"] = nullptr;
    j["seed_band_rms_N"] = num(s.seed_band_rms_N);
    j["variance_ratio"] = num(s.variance_ratio);
    j["noise_var_von_neumann_N2"] = s.noise_var_vn_N2;
    j["step_sd_N"] = s.step_sd_N;
    nlohmann::json ev = nlohmann::json::array();
    for (const ResidualEvent& e : s.events)
        ev.push_back({{"x_start_mm", e.x_start_m * 1e3},
                      {"x_end_mm", e.x_end_m * 1e3},
                      {"change_N", e.change_N},
                      {"change_sd", num(e.change_sd)},
                      {"vertical_change_mm", e.has_vertical ? nlohmann::json(e.vertical_change_m * 1e3) : nlohmann::json(nullptr)},
                      {"vertical_change_sd", e.has_vertical ? num(e.vertical_change_sd) : nlohmann::json(nullptr)}});
    j["events"] = ev;
    return j;
}

nlohmann::json to_json(const PooledResidualStats& p, bool with_spectrum) {
    nlohmann::json j;
    j["points"] = p.n;
    j["n_eff"] = p.n_eff;
    j["mean_rel"] = p.mean_rel;
    j["rms_rel"] = p.rms_rel;
    j["lag1_autocorrelation"] = p.lag1;
    j["runs_z"] = p.runs_z;
    j["variance_ratio"] = num(p.variance_ratio);
    j["noise_ratio_von_neumann"] = num(p.noise_ratio_vn);
    const LoadScaling& l = p.load_scaling;
    j["load_scaling"] = {{"kind", l.kind},
                         {"mean_intercept_N", l.mean_intercept_N},
                         {"mean_slope", l.mean_slope},
                         {"mean_r2", l.mean_r2},
                         {"rms_intercept_N", l.rms_intercept_N},
                         {"rms_slope", l.rms_slope},
                         {"rms_r2", l.rms_r2}};
    nlohmann::json t = nlohmann::json::array();
    for (const ResidualStats& s : p.tests) t.push_back(to_json(s, with_spectrum));
    j["tests"] = t;
    return j;
}

}  // namespace shearlab
