// The residual statistics against cases with known answers: white noise, an
// AR(1) process, a sine, hand-counted runs, and residuals built from the
// model's own shape or from the normal load.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <numbers>
#include <random>
#include <string>
#include <thread>
#include <utility>
#include <vector>

#include "study/analysis/curve_metrics.hpp"
#include "study/analysis/residual_analysis.hpp"

namespace shearlab {
namespace {

// Box-Muller on mt19937_64 (portable: std::normal_distribution is not).
class Gauss {
public:
    explicit Gauss(std::uint64_t seed) : g_(seed) {}
    double operator()() {
        const double a = (static_cast<double>(g_() >> 11) + 0.5) * 0x1.0p-53;
        const double b = (static_cast<double>(g_() >> 11) + 0.5) * 0x1.0p-53;
        return std::sqrt(-2.0 * std::log(a)) * std::cos(2.0 * std::numbers::pi * b);
    }

private:
    std::mt19937_64 g_;
};

std::vector<double> white(std::size_t n, std::uint64_t seed, double sd = 1.0) {
    Gauss g(seed);
    std::vector<double> r(n);
    for (double& x : r) x = sd * g();
    return r;
}

// A peaked "model" curve on 0..4 mm every 0.01 mm: 300 N at 1.2 mm.
ResidualInput peaked_case(const std::vector<double>& residual, std::string name = std::string(1, 't')) {
    ResidualInput in;
    in.name = std::move(name);  // moved in: assigning a literal trips GCC 12's false -Wrestrict
    const std::size_t n = residual.size();
    for (std::size_t i = 0; i < n; ++i) {
        const double x = 1e-5 * static_cast<double>(i), t = x / 1.2e-3;
        in.x_m.push_back(x);
        in.model_N.push_back(300.0 * t * std::exp(1.0 - t));
        in.measured_N.push_back(in.model_N.back() + residual[i]);
    }
    return in;
}

TEST(ResidualAnalysis, WhiteNoiseHasAllItsPoints) {
    // n = 4000: each rho_k of white noise has sd 1/sqrt(n) = 0.016; the sum
    // stops at the first non-positive lag, so tau - 1 is a few times 0.016:
    // n_eff > 0.85 n leaves room for ~4 such lags.
    const std::vector<double> r = white(4000, 11);
    const double ne = effective_sample_size(r);
    EXPECT_GT(ne, 0.85 * 4000.0);
    EXPECT_LE(ne, 4000.0);
    EXPECT_LT(std::abs(autocorrelation(r, 1)[1]), 3.0 / std::sqrt(4000.0));
    EXPECT_LT(std::abs(runs_test_z(r)), 3.0);  // a 3-sigma two-sided bound
}

TEST(ResidualAnalysis, Ar1EffectiveSampleSize) {
    // AR(1), phi = 0.6: rho_k = phi^k, n_eff = n (1 - phi) / (1 + phi) = n / 4.
    // With n = 20000 the estimate's scatter is a few per cent; 15 % allowed.
    const double phi = 0.6;
    std::vector<double> e = white(20000, 5);
    std::vector<double> r(e.size());
    r[0] = e[0];
    for (std::size_t i = 1; i < r.size(); ++i) r[i] = phi * r[i - 1] + e[i];
    EXPECT_NEAR(autocorrelation(r, 1)[1], phi, 0.03);  // sd of rho_1 ~ (1 - phi^2)/sqrt(n) = 0.005
    EXPECT_NEAR(effective_sample_size(r) / 20000.0, 0.25, 0.15 * 0.25);
    EXPECT_LT(runs_test_z(r), -10.0);  // long runs: strongly negative
}

TEST(ResidualAnalysis, SineSpectrumPeaksAtItsWavelength) {
    // 8 whole cycles of 0.5 mm on 400 points 0.01 mm apart: all the variance
    // in one bin, which the bin's wavelength n h / k = 4 mm / 8 names exactly.
    std::vector<double> r(400);
    for (std::size_t i = 0; i < r.size(); ++i)
        r[i] = 3.0 + 2.0 * std::sin(2.0 * std::numbers::pi * static_cast<double>(i) * 1e-5 / 0.5e-3);
    const SpectrumSummary s = residual_spectrum(r, 1e-5);
    EXPECT_NEAR(s.dominant_wavelength_m, 0.5e-3, 1e-12);
    EXPECT_GT(s.dominant_share, 0.999);
    double total = 0.0;
    for (const double p : s.power) total += p;
    EXPECT_NEAR(total, 2.0, 1e-9);  // the variance of 2 sin: 2^2 / 2 (the offset 3 removed)
}

TEST(ResidualAnalysis, RunsOfAStepByHand) {
    // 50 positive then 50 negative: R = 2, mu = 2*50*50/100 + 1 = 51,
    // var = 50 * 49 / 99, z = -49 / sqrt(24.7475) = -9.8499.
    std::vector<double> r(100, 1.0);
    for (std::size_t i = 50; i < 100; ++i) r[i] = -1.0;
    EXPECT_NEAR(runs_test_z(r), -49.0 / std::sqrt(50.0 * 49.0 / 99.0), 1e-12);
    // Alternating signs: R = 100, z = +49 / sqrt(24.7475).
    for (std::size_t i = 0; i < 100; ++i) r[i] = i % 2 == 0 ? 1.0 : -1.0;
    EXPECT_NEAR(runs_test_z(r), 49.0 / std::sqrt(50.0 * 49.0 / 99.0), 1e-12);
}

TEST(ResidualAnalysis, ShapeCorrelationsAndWindows) {
    // The residual is 0.05 times the model force: correlation with force 1,
    // positive in every window, largest at the peak.
    ResidualInput in = peaked_case(std::vector<double>(401, 0.0));
    for (std::size_t i = 0; i < in.x_m.size(); ++i) in.measured_N[i] = 1.05 * in.model_N[i];
    const ResidualStats s = analyse_residual(in);
    EXPECT_NEAR(s.corr_force, 1.0, 1e-12);
    EXPECT_NEAR(s.peak_x_m, 1.2e-3, 1e-5);  // on the grid, the low-passed peak
    EXPECT_GT(s.n_pre_peak, 0u);
    EXPECT_GT(s.n_post_peak, 0u);
    // In the peak window the model is >= 0.9 * 300 N, so r >= 13.5 N there.
    EXPECT_GT(s.mean_peak_N, 13.5);
    EXPECT_GT(s.mean_peak_N, s.mean_pre_peak_N);
    EXPECT_GT(s.mean_peak_N, s.mean_post_peak_N);
    EXPECT_TRUE(std::isnan(s.variance_ratio));  // no seed band given

    // A residual proportional to the slope (what a lag leaves): corr_slope ~ 1
    // (the slope is taken on the low-passed model, so not exactly).
    ResidualInput lag = peaked_case(std::vector<double>(401, 0.0));
    for (std::size_t i = 0; i < lag.x_m.size(); ++i) {
        const double x = lag.x_m[i], t = x / 1.2e-3;
        lag.measured_N[i] = lag.model_N[i] + 1e-5 * 300.0 / 1.2e-3 * std::exp(1.0 - t) * (1.0 - t);
    }
    EXPECT_GT(analyse_residual(lag).corr_slope, 0.99);
}

TEST(ResidualAnalysis, VarianceRatioOfNoiseIsOne) {
    // measured = model + N(0, 2 N), seed band 2 N: ratio ~ 1 with sd
    // sqrt(2 / 401) = 0.07; 0.25 is 3.5 sd.
    ResidualInput in = peaked_case(white(401, 3, 2.0));
    in.model_sd_N.assign(in.x_m.size(), 2.0);
    const ResidualStats s = analyse_residual(in);
    EXPECT_NEAR(s.variance_ratio, 1.0, 0.25);
    EXPECT_NEAR(s.noise_var_vn_N2, 4.0, 1.0);  // von Neumann: sd of the estimate ~ 4 * sqrt(3/401) = 0.35
    // An offset of 6 N on top: ratio (36 + 4) / 4 = 10 about zero.
    for (double& m : in.measured_N) m += 6.0;
    EXPECT_NEAR(analyse_residual(in).variance_ratio, 10.0, 1.0);
}

TEST(ResidualAnalysis, LoadScalingNamesOffsetAndGrowth) {
    std::vector<ResidualInput> offset, grow;
    for (const double load : {200.0, 450.0, 800.0}) {
        ResidualInput a = peaked_case(std::vector<double>(401, 5.0));
        a.normal_load_N = load;
        offset.push_back(a);
        ResidualInput b = peaked_case(std::vector<double>(401, 0.02 * load));
        b.normal_load_N = load;
        grow.push_back(b);
    }
    const PooledResidualStats po = analyse_residuals(offset);
    EXPECT_EQ(po.load_scaling.kind, "offset");
    EXPECT_NEAR(po.load_scaling.mean_intercept_N, 5.0, 1e-9);
    EXPECT_NEAR(po.load_scaling.mean_slope, 0.0, 1e-12);
    const PooledResidualStats pg = analyse_residuals(grow);
    EXPECT_EQ(pg.load_scaling.kind, "grows_with_load");
    EXPECT_NEAR(pg.load_scaling.mean_slope, 0.02, 1e-12);
    EXPECT_EQ(pg.n, 3u * 401u);
}

// The residual spectrum and the metrics' low-pass filter plan FFTs under one
// planner lock: run side by side on two threads (as two loops or a loop and a
// study do), over lengths that make new plans each time, each gives the
// numbers it gives alone. A smoke test: a planner race rarely shows as wrong
// numbers, so this fails on a crash or a corrupted plan, not on every race.
TEST(ResidualAnalysis, SpectrumAndLowPassSideBySideOnTwoThreads) {
    std::vector<std::vector<double>> ys;
    for (std::size_t n = 64; n < 64 + 120; ++n) {
        std::vector<double> y(n);
        for (std::size_t i = 0; i < n; ++i) y[i] = std::sin(0.3 * static_cast<double>(i)) + 0.01 * static_cast<double>(i % 7);
        ys.push_back(std::move(y));
    }
    std::vector<SpectrumSummary> spec_alone;
    std::vector<std::vector<double>> low_alone;
    for (const auto& y : ys) {
        spec_alone.push_back(residual_spectrum(y, 1e-5));
        low_alone.push_back(spectral_lowpass(y, 1e-5, 2e-4));
    }
    std::vector<SpectrumSummary> spec(ys.size());
    std::vector<std::vector<double>> low(ys.size());
    std::thread a([&] {
        for (std::size_t k = 0; k < ys.size(); ++k) spec[k] = residual_spectrum(ys[k], 1e-5);
    });
    std::thread b([&] {
        for (std::size_t k = 0; k < ys.size(); ++k) low[k] = spectral_lowpass(ys[k], 1e-5, 2e-4);
    });
    a.join();
    b.join();
    for (std::size_t k = 0; k < ys.size(); ++k) {
        EXPECT_EQ(spec[k].power, spec_alone[k].power) << "length " << ys[k].size();
        EXPECT_EQ(low[k], low_alone[k]) << "length " << ys[k].size();
    }
}

TEST(ResidualAnalysis, RefusesBadInput) {
    ResidualInput in = peaked_case(std::vector<double>(401, 0.0));
    in.x_m[100] += 3e-6;
    EXPECT_THROW((void)analyse_residual(in), std::invalid_argument);
    ResidualInput s = peaked_case(std::vector<double>(5, 0.0));
    EXPECT_THROW((void)analyse_residual(s), std::invalid_argument);
}

TEST(ResidualAnalysis, AnAbruptDropIsALocalEvent) {
    // 2 N of white noise on the model (the measured record's own scatter),
    // then a drop of 40 N over two steps at 2.5 mm, the vertical
    // displacement falling 0.3 mm with it; the steep rise of the model at
    // the start (up to 7 N per step) is no event, nor are the noise's steps.
    std::vector<double> r = white(401, 21, 2.0);
    ResidualInput clean = peaked_case(r);
    for (std::size_t i = 0; i < 401; ++i) clean.measured_v_m.push_back(1e-4 * static_cast<double>(i) / 400.0);
    const ResidualStats none = analyse_residual(clean);
    EXPECT_TRUE(none.events.empty());
    EXPECT_NEAR(none.step_sd_N, 2.0 * std::sqrt(2.0), 0.5);  // the sd of a difference of two
    ResidualInput step = clean;
    for (std::size_t i = 251; i < 401; ++i) {
        const double d = i == 251 ? 20.0 : 40.0;  // 2.50 -> 2.52 mm
        step.measured_N[i] -= d;
        step.measured_v_m[i] -= i == 251 ? 1.5e-4 : 3e-4;
    }
    const ResidualStats s = analyse_residual(step);
    ASSERT_EQ(s.events.size(), 1u);
    const ResidualEvent& e = s.events[0];
    EXPECT_NEAR(e.x_start_m, 2.50e-3, 1.5e-5);
    EXPECT_NEAR(e.x_end_m, 2.52e-3, 1.5e-5);
    EXPECT_NEAR(e.change_N, -40.0, 4.0 * 2.0);  // the noise of its two end points
    EXPECT_GT(e.change_sd, 8.0);
    ASSERT_TRUE(e.has_vertical);
    EXPECT_NEAR(e.vertical_change_m, -3e-4, 1e-6);
    // a rise of the same size is not a drop of the record: not an event
    ResidualInput up = clean;
    for (std::size_t i = 251; i < 401; ++i) up.measured_N[i] += 40.0;
    EXPECT_TRUE(analyse_residual(up).events.empty());
    // a drop under 5 % of the force range (300 N: 15 N) is not one either
    ResidualInput small = clean;
    for (std::size_t i = 251; i < 401; ++i) small.measured_N[i] -= 12.0;
    EXPECT_TRUE(analyse_residual(small).events.empty());
    // two drops 0.05 mm apart are one event; 0.3 mm apart, two
    ResidualInput two = clean;
    for (std::size_t i = 251; i < 401; ++i) two.measured_N[i] -= i >= 256 ? 60.0 : 30.0;
    ASSERT_EQ(analyse_residual(two).events.size(), 1u);
    EXPECT_NEAR(analyse_residual(two).events[0].change_N, -60.0, 8.0);
    for (std::size_t i = 281; i < 401; ++i) two.measured_N[i] -= 30.0;
    EXPECT_EQ(analyse_residual(two).events.size(), 2u);
    const nlohmann::json j = to_json(s);
    ASSERT_EQ(j["events"].size(), 1u);
    EXPECT_NEAR(j["events"][0]["x_start_mm"].get<double>(), 2.50, 0.015);
}

}  // namespace
}  // namespace shearlab
