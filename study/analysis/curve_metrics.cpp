#include "study/analysis/curve_metrics.hpp"

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <limits>
#include <memory>
#include <mutex>
#include <stdexcept>

#include <fftw3.h>

#include "core/vec.hpp"
#include "study/analysis/fftw_util.hpp"
#include "study/io/json_reader.hpp"

namespace shearlab {

std::mutex& fftw_planner_mutex() {
    static std::mutex m;
    return m;
}

namespace {

using RealBuffer = std::unique_ptr<double[], FftwFree>;
using ComplexBuffer = std::unique_ptr<fftw_complex[], FftwFree>;

// A plan that is destroyed under the planner lock.
class Plan {
public:
    explicit Plan(fftw_plan p) : p_(p) {
        if (p_ == nullptr) throw std::runtime_error("spectral_lowpass: FFTW could not create a plan");
    }
    Plan(const Plan&) = delete;
    Plan& operator=(const Plan&) = delete;
    ~Plan() {
        const std::lock_guard<std::mutex> lock(fftw_planner_mutex());
        fftw_destroy_plan(p_);
    }
    void execute() const { fftw_execute(p_); }

private:
    fftw_plan p_;
};

// Raised-cosine gain at wavenumber f for the cutoff wavenumber fc.
double lowpass_gain(double f, double fc) {
    const double f_pass = 0.5 * fc;
    if (f <= f_pass) return 1.0;
    if (f >= fc) return 0.0;
    return 0.5 * (1.0 + std::cos(k_pi * (f - f_pass) / (fc - f_pass)));
}

void require_finite(const std::vector<double>& v, const char* name) {
    for (std::size_t i = 0; i < v.size(); ++i)
        if (!std::isfinite(v[i]))
            throw std::invalid_argument(std::string("curve_metrics: ") + name + "[" + std::to_string(i) +
                                        "] is not finite");
}

// y at x by linear interpolation of the samples (xs increasing, x inside).
double interpolate(const std::vector<double>& xs, const std::vector<double>& ys, double x) {
    const auto it = std::upper_bound(xs.begin(), xs.end(), x);
    if (it == xs.begin()) return ys.front();
    if (it == xs.end()) return ys.back();
    const auto i = static_cast<std::size_t>(it - xs.begin());
    const double t = (x - xs[i - 1]) / (xs[i] - xs[i - 1]);
    return ys[i - 1] + t * (ys[i] - ys[i - 1]);
}

nlohmann::json number_or_null(double x) { return std::isfinite(x) ? nlohmann::json(x) : nlohmann::json(nullptr); }

}  // namespace

std::vector<double> spectral_lowpass(const std::vector<double>& y, double dx, double cutoff_wavelength) {
    if (!(std::isfinite(dx) && dx > 0.0))
        throw std::invalid_argument("spectral_lowpass: the sample spacing must be finite and > 0, got " +
                                    format_number(dx));
    if (!(std::isfinite(cutoff_wavelength) && cutoff_wavelength > 0.0))
        throw std::invalid_argument("spectral_lowpass: the cutoff wavelength must be finite and > 0, got " +
                                    format_number(cutoff_wavelength));
    for (std::size_t i = 0; i < y.size(); ++i)
        if (!std::isfinite(y[i]))
            throw std::invalid_argument("spectral_lowpass: sample " + std::to_string(i) + " is not finite");
    const std::size_t n = y.size();
    if (n < 4 || cutoff_wavelength <= 2.0 * dx) return y;

    // Remove the line through the end samples; the rest r is zero at both ends.
    const double nm1 = static_cast<double>(n - 1);
    const double y0 = y.front();
    const double slope = (y.back() - y.front()) / nm1;  // per sample
    // Odd extension to period m = 2(n-1): e[j] = r[j] for j < n, e[m-j] = -r[j].
    const std::size_t m = 2 * (n - 1);
    const std::size_t nc = m / 2 + 1;
    RealBuffer e(fftw_alloc_real(m));
    ComplexBuffer spec(fftw_alloc_complex(nc));
    if (!e || !spec) throw std::bad_alloc();
    for (std::size_t j = 0; j < n; ++j) e[j] = y[j] - (y0 + slope * static_cast<double>(j));
    e[0] = 0.0;  // exactly, whatever the rounding of the line
    e[n - 1] = 0.0;
    for (std::size_t j = 1; j + 1 < n; ++j) e[m - j] = -e[j];

    std::unique_ptr<Plan> forward, backward;
    {
        const std::lock_guard<std::mutex> lock(fftw_planner_mutex());
        // FFTW_ESTIMATE does not touch the arrays while planning.
        forward = std::make_unique<Plan>(fftw_plan_dft_r2c_1d(static_cast<int>(m), e.get(), spec.get(), FFTW_ESTIMATE));
        backward = std::make_unique<Plan>(fftw_plan_dft_c2r_1d(static_cast<int>(m), spec.get(), e.get(), FFTW_ESTIMATE));
    }
    forward->execute();
    // Bin k has wavenumber k / (m dx); the 1/m restores the scale of the
    // unnormalised inverse transform.
    const double fc = 1.0 / cutoff_wavelength;
    const double md = static_cast<double>(m);
    for (std::size_t k = 0; k < nc; ++k) {
        const double g = lowpass_gain(static_cast<double>(k) / (md * dx), fc) / md;
        spec[k][0] *= g;
        spec[k][1] *= g;
    }
    backward->execute();

    std::vector<double> out(n);
    for (std::size_t j = 0; j < n; ++j) out[j] = y0 + slope * static_cast<double>(j) + e[j];
    return out;
}

CurveMetrics curve_metrics(const std::vector<double>& disp, const std::vector<double>& force,
                           const std::vector<double>& lid, const std::vector<double>& bonds_broken,
                           const MetricOptions& opt) {
    opt.validate();
    const std::size_t n = disp.size();
    if (n < 2) throw std::invalid_argument("curve_metrics: a curve needs at least 2 samples, got " + std::to_string(n));
    if (force.size() != n || lid.size() != n || (!bonds_broken.empty() && bonds_broken.size() != n))
        throw std::invalid_argument("curve_metrics: the arrays differ in length (displacement " + std::to_string(n) +
                                    ", force " + std::to_string(force.size()) + ", lid " +
                                    std::to_string(lid.size()) + ", bonds_broken " +
                                    std::to_string(bonds_broken.size()) + "; bonds_broken may be empty)");
    require_finite(disp, "displacement");
    require_finite(force, "shear_force");
    require_finite(lid, "lid_displacement");
    require_finite(bonds_broken, "bonds_broken");
    for (std::size_t i = 1; i < n; ++i)
        if (!(disp[i] > disp[i - 1]))
            throw std::invalid_argument("curve_metrics: the displacement must increase, but sample " +
                                        std::to_string(i) + " (" + format_number(disp[i]) + " m) follows " +
                                        format_number(disp[i - 1]) + " m");

    const double d0 = disp.front();
    const double d_last = disp.back();
    const double dx = (d_last - d0) / static_cast<double>(n - 1);
    const std::vector<double> fs = spectral_lowpass(force, dx, opt.cutoff_wavelength_m);
    const std::vector<double> ls = spectral_lowpass(lid, dx, opt.cutoff_wavelength_m);

    CurveMetrics m;
    // Peak on the smoothed curve, refined by the parabola through 3 samples.
    const auto ip = static_cast<std::size_t>(std::max_element(fs.begin(), fs.end()) - fs.begin());
    m.peak_force_N = fs[ip];
    m.displacement_at_peak_m = disp[ip];
    if (ip > 0 && ip + 1 < n) {
        const double xa = disp[ip - 1], xb = disp[ip], xc = disp[ip + 1];
        const double ya = fs[ip - 1], yb = fs[ip], yc = fs[ip + 1];
        // Newton form p(x) = ya + d1 (x - xa) + d2 (x - xa)(x - xb); p' = 0 at the vertex.
        const double d1 = (yb - ya) / (xb - xa);
        const double d2 = ((yc - yb) / (xc - xb) - d1) / (xc - xa);
        if (d2 < 0.0) {  // a maximum (d2 == 0: flat top, keep the sample)
            const double xv = std::clamp(0.5 * (xa + xb) - d1 / (2.0 * d2), xa, xc);
            m.displacement_at_peak_m = xv;
            m.peak_force_N = std::max(yb, ya + d1 * (xv - xa) + d2 * (xv - xa) * (xv - xb));
        }
    }
    m.raw_peak_force_N = *std::max_element(force.begin(), force.end());

    const double d_grad = std::min(d0 + opt.gradient_range_m, d_last);
    m.initial_gradient_N_per_m = (interpolate(disp, fs, d_grad) - fs.front()) / (d_grad - d0);

    m.force_at.reserve(opt.force_at_m.size());
    for (const double d : opt.force_at_m) {
        const double f = (d >= d0 && d <= d_last) ? interpolate(disp, fs, d) : std::numeric_limits<double>::quiet_NaN();
        m.force_at.emplace_back(d, f);
    }

    // Residual: mean over the samples in the last window (never empty: the
    // last sample is always in it). A sample exactly one window from the end
    // belongs to it, whatever the rounding of the displacements (1e-6 of a step).
    const double window_start = d_last - opt.residual_window_m - 1e-6 * dx;
    double sum = 0.0;
    std::size_t count = 0;
    for (std::size_t i = 0; i < n; ++i)
        if (disp[i] >= window_start) {
            sum += fs[i];
            ++count;
        }
    m.residual_force_N = sum / static_cast<double>(count);
    const bool dropped = m.residual_force_N < (1.0 - opt.peaked_drop) * m.peak_force_N;
    m.curve_type = (dropped && m.displacement_at_peak_m < window_start) ? "peaked" : "asymptotic";

    m.max_dilation_m = *std::max_element(ls.begin(), ls.end());
    m.final_dilation_m = ls.back();
    m.bonds_broken = bonds_broken.empty() ? 0L : std::lround(bonds_broken.back());

    double ss = 0.0;
    for (std::size_t i = 0; i < n; ++i) ss += (force[i] - fs[i]) * (force[i] - fs[i]);
    m.noise_rms_N = std::sqrt(ss / static_cast<double>(n));
    return m;
}

nlohmann::json to_json(const CurveMetrics& m) {
    nlohmann::json j;
    j["peak_shear_force_N"] = number_or_null(m.peak_force_N);
    j["displacement_at_peak_mm"] = number_or_null(m.displacement_at_peak_m * 1e3);
    j["initial_gradient_N_per_mm"] = number_or_null(m.initial_gradient_N_per_m * 1e-3);
    j["residual_force_N"] = number_or_null(m.residual_force_N);
    for (const auto& [d, f] : m.force_at) j["force_at_" + format_number(d * 1e3, 6) + "mm_N"] = number_or_null(f);
    j["curve_type"] = m.curve_type;
    j["max_dilation_mm"] = number_or_null(m.max_dilation_m * 1e3);
    j["final_dilation_mm"] = number_or_null(m.final_dilation_m * 1e3);
    j["bonds_broken"] = m.bonds_broken;
    j["raw_peak_shear_force_N"] = number_or_null(m.raw_peak_force_N);
    j["noise_rms_N"] = number_or_null(m.noise_rms_N);
    return j;
}

}  // namespace shearlab
