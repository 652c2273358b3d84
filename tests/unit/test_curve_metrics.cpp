// Curve metrics: the spectral low-pass filter keeps slow signals, removes fast
// ones and leaves the ends of a ramp alone; the metrics of synthetic shear
// curves with a known peak (plus deterministic noise) come out where the
// analytic curve puts them.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <random>
#include <stdexcept>
#include <thread>
#include <string>
#include <vector>

#include "core/vec.hpp"
#include "study/analysis/curve_metrics.hpp"

namespace shearlab {
namespace {

std::vector<double> grid(double length, double dx) {
    const auto n = static_cast<std::size_t>(std::llround(length / dx)) + 1;
    std::vector<double> x(n);
    for (std::size_t i = 0; i < n; ++i) x[i] = static_cast<double>(i) * dx;
    return x;
}

template <class F>
std::vector<double> sample(const std::vector<double>& x, F f) {
    std::vector<double> y(x.size());
    for (std::size_t i = 0; i < x.size(); ++i) y[i] = f(x[i]);
    return y;
}

// Deterministic noise with standard deviation sigma: the sum of three
// uniforms on [-sigma, sigma] (variance 3 * sigma^2 / 3), drawn from the raw
// std::mt19937 output, which the standard fixes (std::normal_distribution
// is implementation-defined).
std::vector<double> noise(std::size_t n, double sigma, std::uint32_t seed) {
    std::mt19937 g(seed);
    std::vector<double> e(n);
    for (double& v : e) {
        double s = 0.0;
        for (int k = 0; k < 3; ++k) s += 2.0 * (static_cast<double>(g()) / 4294967296.0) - 1.0;
        v = sigma * s;
    }
    return e;
}

double max_abs_diff(const std::vector<double>& a, const std::vector<double>& b, std::size_t from, std::size_t to) {
    double m = 0.0;
    for (std::size_t i = from; i < to; ++i) m = std::max(m, std::abs(a[i] - b[i]));
    return m;
}

// --- the filter ---------------------------------------------------------------

constexpr double k_dx = 1e-5;      // 0.01 mm
constexpr double k_cutoff = 1e-3;  // 1 mm

TEST(SpectralLowpass, KeepsASlowSignal) {
    // Wavelength 10x the cutoff, a phase so that the record ends are not at
    // zero and the record is not a whole number of periods (20 mm / 10 mm + phase).
    const auto x = grid(0.023, k_dx);
    const auto y = sample(x, [](double d) { return std::sin(2.0 * k_pi * d / (10.0 * k_cutoff) + 0.7); });
    const auto s = spectral_lowpass(y, k_dx, k_cutoff);
    ASSERT_EQ(s.size(), y.size());
    // 1 % of the amplitude everywhere, ends included (the requirement).
    EXPECT_LT(max_abs_diff(s, y, 0, y.size()), 0.01);
}

TEST(SpectralLowpass, RemovesAFastSignal) {
    // Wavelength cutoff/4 (amplitude 1), on top of a slow one that must survive.
    const double wl = 0.25 * k_cutoff;
    const auto x = grid(0.023, k_dx);
    const auto slow = sample(x, [](double d) { return 3.0 * std::sin(2.0 * k_pi * d / 0.012 + 0.2); });
    auto y = slow;
    for (std::size_t i = 0; i < x.size(); ++i) y[i] += std::sin(2.0 * k_pi * x[i] / wl + 0.3);
    const auto s = spectral_lowpass(y, k_dx, k_cutoff);
    // The amplitude left at the fast wavelength (least-squares projection of
    // s - slow on its sine and cosine over the whole record): below 1 %.
    double ps = 0.0, pc = 0.0;
    for (std::size_t i = 0; i < x.size(); ++i) {
        ps += (s[i] - slow[i]) * std::sin(2.0 * k_pi * x[i] / wl + 0.3);
        pc += (s[i] - slow[i]) * std::cos(2.0 * k_pi * x[i] / wl + 0.3);
    }
    const double amplitude = 2.0 * std::hypot(ps, pc) / static_cast<double>(x.size());
    EXPECT_LT(amplitude, 0.01);
    // Pointwise, the residue is below 1 % of the fast amplitude beyond two
    // cutoff wavelengths (200 samples) from the ends. Nearer, the smoothed
    // curve is pinned to the raw end sample (documented): the odd reflection
    // keeps the slope but flips the curvature of the fast wave there, and
    // that transient decays over ~2 cutoff wavelengths.
    const std::size_t edge = 200;
    EXPECT_LT(max_abs_diff(s, slow, edge, y.size() - edge), 0.01);
    EXPECT_DOUBLE_EQ(s.front(), y.front());
    EXPECT_DOUBLE_EQ(s.back(), y.back());
}

TEST(SpectralLowpass, RaisedCosineTaper) {
    // Pure tones with a whole number m of periods in the 40 mm record are
    // single bins of the odd extension (no leakage), so each comes out scaled
    // by the taper gain at f / f_c = m / 40 exactly (1e-9: rounding only):
    // 1 up to f_c / 2, 0.5 (1 + cos(pi (f/f_c - 1/2) / (1/2))) up to f_c, 0 beyond.
    const double length = 0.04;
    const auto x = grid(length, k_dx);
    for (const int m : {8, 20, 24, 30, 36, 40, 44}) {
        const double r = m / 40.0;
        const double gain = r <= 0.5 ? 1.0 : r >= 1.0 ? 0.0 : 0.5 * (1.0 + std::cos(k_pi * (r - 0.5) / 0.5));
        const auto y = sample(x, [&](double d) { return std::sin(2.0 * k_pi * m * d / length); });
        const auto s = spectral_lowpass(y, k_dx, k_cutoff);
        double dev = 0.0;
        for (std::size_t i = 0; i < x.size(); ++i) dev = std::max(dev, std::abs(s[i] - gain * y[i]));
        EXPECT_LT(dev, 1e-9) << "f/f_c = " << r << ", gain " << gain;
    }
}

TEST(SpectralLowpass, RampEndsAreNotDistorted) {
    // A ramp from 3 N to 33 N: a periodic FFT would pull both ends toward 18 N.
    const auto x = grid(0.015, 5e-5);
    const auto y = sample(x, [](double d) { return 3.0 + 2e3 * d; });
    const auto s = spectral_lowpass(y, 5e-5, k_cutoff);
    // Exact up to rounding (the ramp is the removed trend line itself).
    EXPECT_LT(max_abs_diff(s, y, 0, y.size()), 1e-12);
    // With noise (1 rms, |e| <= 3) the smoothed ramp still follows the ramp to
    // the ends; a periodic FFT would pull both ends toward the mean, 18.
    const auto e = noise(x.size(), 1.0, 9u);
    auto yn = y;
    for (std::size_t i = 0; i < y.size(); ++i) yn[i] += e[i];
    const auto sn = spectral_lowpass(yn, 5e-5, k_cutoff);
    EXPECT_LT(max_abs_diff(sn, y, 0, y.size()), 3.0);
    EXPECT_LT(max_abs_diff(sn, y, 20, y.size() - 20), 1.0);  // smoothed noise ~0.3 rms
}

TEST(SpectralLowpass, ShortInputsAndNoFilterBandReturnTheInput) {
    const std::vector<double> three = {1.0, 5.0, 2.0};
    EXPECT_EQ(spectral_lowpass(three, 1e-5, 1e-3), three);
    const std::vector<double> y = {1.0, 5.0, 2.0, 7.0, 3.0, 4.0};
    EXPECT_EQ(spectral_lowpass(y, 1e-3, 2e-3), y);  // cutoff = 2 dx: nothing above Nyquist
    EXPECT_NE(spectral_lowpass(y, 1e-3, 2.5e-3), y);
    EXPECT_THROW((void)spectral_lowpass(y, 0.0, 1e-3), std::invalid_argument);
    EXPECT_THROW((void)spectral_lowpass(y, 1e-3, -1.0), std::invalid_argument);
    EXPECT_THROW((void)spectral_lowpass({1.0, NAN, 2.0, 3.0}, 1e-3, 1e-2), std::invalid_argument);
}

// The edges of the filter's domain. 4 samples is the shortest record it
// filters (fewer come back unchanged); a cutoff longer than twice the record
// keeps no sine term (the lowest, wavelength 2 (n-1) dx, has gain 0 once the
// cutoff exceeds it), so what comes back is the line through the end samples;
// a constant comes back exactly, whatever the cutoff; a ramp too.
TEST(SpectralLowpass, EdgesOfTheDomain) {
    for (const std::size_t n : {4u, 5u}) {
        std::vector<double> y(n);
        for (std::size_t j = 0; j < n; ++j) y[j] = (j % 2 ? 3.0 : -1.0) + 0.5 * static_cast<double>(j);
        const double dx = 1e-3;
        const double record = static_cast<double>(n - 1) * dx;
        const auto s = spectral_lowpass(y, dx, 2.5 * record);
        ASSERT_EQ(s.size(), n);
        const double slope = (y.back() - y.front()) / static_cast<double>(n - 1);
        for (std::size_t j = 0; j < n; ++j)
            EXPECT_NEAR(s[j], y.front() + slope * static_cast<double>(j), 1e-12) << "n " << n << ", sample " << j;
        EXPECT_EQ(s.front(), y.front());
        EXPECT_EQ(s.back(), y.back());
        // a constant and a ramp of this length come back as they were
        const std::vector<double> flat(n, 7.25);
        EXPECT_EQ(spectral_lowpass(flat, dx, 2.5 * record), flat);
        EXPECT_EQ(spectral_lowpass(flat, dx, 3.0 * dx), flat);
        std::vector<double> ramp(n);
        for (std::size_t j = 0; j < n; ++j) ramp[j] = 2.0 - 0.75 * static_cast<double>(j);
        const auto r = spectral_lowpass(ramp, dx, 3.0 * dx);
        for (std::size_t j = 0; j < n; ++j) EXPECT_NEAR(r[j], ramp[j], 1e-13) << "n " << n << ", sample " << j;
    }
    // a long constant record with a cutoff far beyond it: unchanged, exactly
    const std::vector<double> flat(301, -12.5);
    EXPECT_EQ(spectral_lowpass(flat, 5e-5, 1.0), flat);
}

TEST(SpectralLowpass, ConcurrentCallsGiveTheSerialResult) {
    // FFTW planning is serialised by a mutex: 4 threads filtering at once
    // (different lengths, so different plans) must match the serial results bit for bit.
    std::vector<std::vector<double>> inputs, serial;
    for (int t = 0; t < 4; ++t) {
        inputs.push_back(noise(1000 + 37 * static_cast<std::size_t>(t), 1.0, 7u + static_cast<std::uint32_t>(t)));
        serial.push_back(spectral_lowpass(inputs.back(), 1e-5, 1e-3));
    }
    std::vector<std::vector<double>> parallel(4);
    std::vector<std::thread> threads;
    for (std::size_t t = 0; t < 4; ++t)
        threads.emplace_back([&, t] {
            for (int rep = 0; rep < 20; ++rep) parallel[t] = spectral_lowpass(inputs[t], 1e-5, 1e-3);
        });
    for (auto& th : threads) th.join();
    for (std::size_t t = 0; t < 4; ++t) EXPECT_EQ(parallel[t], serial[t]) << "thread " << t;
}

// --- the metrics --------------------------------------------------------------

// A peaked curve: F = 200 N (d / 4 mm) exp(1 - d / 4 mm), peak 200 N at 4 mm,
// initial slope 200 e / 4 mm = 135.9 N/mm, 47.9 N at 15 mm.
double peaked(double d) { return 200.0 * (d / 4e-3) * std::exp(1.0 - d / 4e-3); }

struct Curve {
    std::vector<double> d, f, lid, bonds;
};

// 15 mm at 0.05 mm, as the calibrated case records it.
Curve peaked_curve(double sigma) {
    Curve c;
    c.d = grid(0.015, 5e-5);
    c.f = sample(c.d, peaked);
    const auto e = noise(c.d.size(), sigma, 42u);
    for (std::size_t i = 0; i < c.f.size(); ++i) c.f[i] += e[i];
    // Contraction then dilation with a maximum of 0.3 mm at 10 mm.
    c.lid = sample(c.d, [](double d) { return 0.3e-3 * std::sin(k_pi * d / 0.02); });
    c.bonds = sample(c.d, [](double d) { return std::floor(1e5 * d); });  // 1500 at the end
    return c;
}

TEST(CurveMetrics, NoiseFreePeakedCurve) {
    const Curve c = peaked_curve(0.0);
    const CurveMetrics m = curve_metrics(c.d, c.f, c.lid, c.bonds, MetricOptions{});
    // The peak is broad (F'' = -12.5 N/mm^2) against the 1 mm cutoff, so the
    // smoothing bias and the parabolic refinement error are well below 0.1 %.
    EXPECT_NEAR(m.peak_force_N, 200.0, 0.2);
    EXPECT_NEAR(m.displacement_at_peak_m, 4e-3, 2e-5);  // below half a sample (25 um)
    EXPECT_NEAR(m.raw_peak_force_N, 200.0, 1e-9);        // 4 mm is a sample
    // Secant 0..0.5 mm of the exact curve: F(0.5 mm) / 0.5 mm = 119.9 N/mm; 0.5 %
    EXPECT_NEAR(m.initial_gradient_N_per_m, peaked(5e-4) / 5e-4, 0.005 * peaked(5e-4) / 5e-4);
    ASSERT_EQ(m.force_at.size(), 2u);
    EXPECT_DOUBLE_EQ(m.force_at[0].first, 0.005);
    EXPECT_NEAR(m.force_at[0].second, peaked(0.005), 0.5);  // smoothing + interpolation, < 0.3 %
    EXPECT_NEAR(m.force_at[1].second, peaked(0.010), 0.5);
    // Residual: mean of the curve over the samples in [14, 15] mm.
    double mean = 0.0;
    int count = 0;
    for (std::size_t i = 0; i < c.d.size(); ++i)
        if (c.d[i] >= 0.014 - 1e-12) {
            mean += peaked(c.d[i]);
            ++count;
        }
    mean /= count;
    EXPECT_NEAR(m.residual_force_N, mean, 0.2);
    EXPECT_EQ(m.curve_type, "peaked");
    EXPECT_NEAR(m.max_dilation_m, 0.3e-3, 1e-7);  // a 40 mm wavelength passes untouched
    EXPECT_NEAR(m.final_dilation_m, 0.3e-3 * std::sin(0.75 * k_pi), 1e-7);
    EXPECT_EQ(m.bonds_broken, 1500);
    // Nothing to remove but the smoothing bias, largest (0.2 N) within 1.5 mm
    // of the start, where the curve bends hardest (F'' = -68 N/mm^2 at d = 0).
    EXPECT_LT(m.noise_rms_N, 0.2);
}

TEST(CurveMetrics, NoisyPeakedCurve) {
    // Noise of 5 N rms (2.5 % of the peak). After the 1 mm low-pass (which
    // keeps ~7.5 % of the white-noise band at 0.05 mm sampling) about 1.4 N rms
    // remains, correlated over ~1 mm.
    const Curve c = peaked_curve(5.0);
    const CurveMetrics m = curve_metrics(c.d, c.f, c.lid, c.bonds, MetricOptions{});
    EXPECT_NEAR(m.peak_force_N, 200.0, 3.0);  // ~2 sigma of the smoothed noise
    // The top is flat (F = 200 - 6.25 N/mm^2 (d - 4 mm)^2): a smoothed-noise
    // slope of a few N/mm moves the maximum by a few tenths of a mm (within
    // 0.5 mm for 8 noise seeds tried; 0.16 mm for this one).
    EXPECT_NEAR(m.displacement_at_peak_m, 4e-3, 0.5e-3);
    EXPECT_GT(m.raw_peak_force_N, m.peak_force_N + 5.0);  // raw noise peaks sit well above
    EXPECT_EQ(m.curve_type, "peaked");
    // rms(raw - smoothed) recovers the noise level (minus the ~7.5 % of its
    // variance that passes the filter): 10 %.
    EXPECT_NEAR(m.noise_rms_N, 5.0, 0.5);
    // The gradient uses the raw first sample (the filter keeps end samples):
    // one sample of 5 N rms over 0.5 mm is 10 N/mm rms; 25 N/mm is 2.5 sigma.
    EXPECT_NEAR(m.initial_gradient_N_per_m * 1e-3, peaked(5e-4) / 0.5, 25.0);
    EXPECT_NEAR(m.force_at[0].second, peaked(0.005), 4.0);  // ~3 sigma of the smoothed noise
    EXPECT_NEAR(m.residual_force_N, peaked(0.0145), 4.0);  // window mean; end sample weight included
}

TEST(CurveMetrics, RisingCurveIsAsymptotic) {
    Curve c = peaked_curve(5.0);
    c.f = sample(c.d, [](double d) { return 150.0 * (1.0 - std::exp(-d / 2e-3)); });
    const auto e = noise(c.d.size(), 5.0, 3u);
    for (std::size_t i = 0; i < c.f.size(); ++i) c.f[i] += e[i];
    const CurveMetrics m = curve_metrics(c.d, c.f, c.lid, {}, MetricOptions{});
    EXPECT_EQ(m.curve_type, "asymptotic");
    EXPECT_NEAR(m.residual_force_N, 150.0, 4.0);  // 150 (1 - e^-7) = 149.9, plus smoothed noise
    EXPECT_EQ(m.bonds_broken, 0);                 // not given
}

TEST(CurveMetrics, CurveTypeRules) {
    const auto d = grid(0.015, 5e-5);
    const std::vector<double> lid(d.size(), 0.0);
    // A 4 % drop after the peak is below peaked_drop = 5 %: asymptotic; with
    // peaked_drop = 3 % the same curve is peaked.
    const auto f = sample(d, [](double x) { return x < 6e-3 ? 100.0 * std::sin(k_pi * x / 12e-3) : 100.0 - 4.0 * (x - 6e-3) / 9e-3; });
    EXPECT_EQ(curve_metrics(d, f, lid, {}, MetricOptions{}).curve_type, "asymptotic");
    MetricOptions o;
    o.peaked_drop = 0.03;
    EXPECT_EQ(curve_metrics(d, f, lid, {}, o).curve_type, "peaked");
    // A peak inside the residual window (at 14.4 mm): the residual is far below
    // the peak, but the curve has not been seen to soften after it.
    const auto g = sample(d, [](double x) { return 100.0 * std::exp(-std::pow((x - 14.4e-3) / 0.5e-3, 2)); });
    const CurveMetrics mg = curve_metrics(d, g, lid, {}, MetricOptions{});
    EXPECT_NEAR(mg.displacement_at_peak_m, 14.4e-3, 0.1e-3);  // the filter trims and shifts a 0.5 mm bump a little
    EXPECT_LT(mg.residual_force_N, 0.95 * mg.peak_force_N);
    EXPECT_EQ(mg.curve_type, "asymptotic");
}

TEST(CurveMetrics, ForceBeyondTheCurveIsNaNAndNullInJson) {
    const Curve c = peaked_curve(0.0);
    MetricOptions o;
    o.force_at_m = {0.0025, 0.02};
    const CurveMetrics m = curve_metrics(c.d, c.f, c.lid, c.bonds, o);
    ASSERT_EQ(m.force_at.size(), 2u);
    EXPECT_NEAR(m.force_at[0].second, peaked(0.0025), 0.5);
    EXPECT_TRUE(std::isnan(m.force_at[1].second));
    const nlohmann::json j = to_json(m);
    EXPECT_TRUE(j.at("force_at_2.5mm_N").is_number());
    EXPECT_TRUE(j.at("force_at_20mm_N").is_null());
    EXPECT_NEAR(j.at("peak_shear_force_N").get<double>(), m.peak_force_N, 1e-12);
    EXPECT_NEAR(j.at("displacement_at_peak_mm").get<double>(), 4.0, 0.02);
    EXPECT_NEAR(j.at("initial_gradient_N_per_mm").get<double>(), m.initial_gradient_N_per_m * 1e-3, 1e-9);
    EXPECT_NEAR(j.at("max_dilation_mm").get<double>(), 0.3, 1e-4);
    EXPECT_NEAR(j.at("final_dilation_mm").get<double>(), m.final_dilation_m * 1e3, 1e-12);
    EXPECT_EQ(j.at("bonds_broken").get<long>(), 1500);
    EXPECT_EQ(j.at("curve_type").get<std::string>(), "peaked");
    for (const char* key : {"residual_force_N", "raw_peak_shear_force_N", "noise_rms_N"})
        EXPECT_TRUE(j.at(key).is_number()) << key;
    EXPECT_EQ(j.size(), 12u);  // 10 scalars + 2 force_at
}

TEST(CurveMetrics, GradientRangeLongerThanTheCurveUsesTheLastSample) {
    const std::vector<double> d = {0.0, 1e-4, 2e-4, 3e-4};
    const std::vector<double> f = {0.0, 10.0, 20.0, 30.0};
    const CurveMetrics m = curve_metrics(d, f, {0, 0, 0, 0}, {}, MetricOptions{});
    EXPECT_NEAR(m.initial_gradient_N_per_m, 1e5, 1e-6);
    EXPECT_DOUBLE_EQ(m.residual_force_N, 15.0);  // the window covers the whole curve
    EXPECT_TRUE(std::isfinite(m.peak_force_N));
}

TEST(CurveMetrics, BadInputsAndOptionsThrow) {
    const std::vector<double> d = {0.0, 1e-4, 2e-4, 3e-4};
    const std::vector<double> f = {0.0, 1.0, 2.0, 3.0};
    const MetricOptions ok;
    EXPECT_THROW((void)curve_metrics({}, {}, {}, {}, ok), std::invalid_argument);
    EXPECT_THROW((void)curve_metrics(d, {0.0, 1.0}, f, {}, ok), std::invalid_argument);
    EXPECT_THROW((void)curve_metrics(d, f, f, {1.0}, ok), std::invalid_argument);
    EXPECT_THROW((void)curve_metrics({0.0, 2e-4, 1e-4, 3e-4}, f, f, {}, ok), std::invalid_argument);
    EXPECT_THROW((void)curve_metrics(d, {0.0, NAN, 2.0, 3.0}, f, {}, ok), std::invalid_argument);
    auto bad = [](auto mutate) {
        MetricOptions o;
        mutate(o);
        return o;
    };
    EXPECT_THROW(bad([](MetricOptions& o) { o.cutoff_wavelength_m = -1e-3; }).validate(), std::invalid_argument);
    EXPECT_THROW(bad([](MetricOptions& o) { o.gradient_range_m = 0.0; }).validate(), std::invalid_argument);
    EXPECT_THROW(bad([](MetricOptions& o) { o.residual_window_m = NAN; }).validate(), std::invalid_argument);
    EXPECT_THROW(bad([](MetricOptions& o) { o.force_at_m = {0.005, -0.001}; }).validate(), std::invalid_argument);
    EXPECT_THROW(bad([](MetricOptions& o) { o.peaked_drop = 1.0; }).validate(), std::invalid_argument);
    EXPECT_NO_THROW(ok.validate());
    try {
        bad([](MetricOptions& o) { o.gradient_range_m = -5e-4; }).validate();
        FAIL() << "no exception";
    } catch (const std::invalid_argument& e) {
        EXPECT_NE(std::string(e.what()).find("gradient_range_m"), std::string::npos) << e.what();
    }
}

}  // namespace
}  // namespace shearlab

// The study's metric columns (listed on the input floor, where the study
// definition validates its fits) are exactly the numeric keys of to_json.
TEST(CurveMetrics, MetricNamesAreTheNumericJsonKeys) {
    shearlab::MetricOptions opt;
    opt.force_at_m = {0.005, 0.0125, 0.010};
    shearlab::CurveMetrics c{};
    for (double d : opt.force_at_m) c.force_at.emplace_back(d, 1.0);
    c.curve_type = "peaked";
    const nlohmann::json j = shearlab::to_json(c);
    std::vector<std::string> keys;
    for (const auto& [k, v] : j.items())
        if (!v.is_string()) keys.push_back(k);
    std::vector<std::string> names = shearlab::study_metric_names(opt);
    ASSERT_EQ(names.size(), keys.size());
    EXPECT_EQ(names[0], "peak_shear_force_N");
    EXPECT_EQ(names[3], "residual_force_N");
    std::sort(names.begin(), names.end());
    std::sort(keys.begin(), keys.end());
    EXPECT_EQ(names, keys);
}
