// The residual of a calibrated model against measured shear curves, and the
// structure in it: what the closing of the loop (issue 15) reads to decide
// whether an effect is missing from the model and which one.
//
// Per test, on a uniform displacement grid x_i = x_0 + i h (the caller
// resamples): r_i = F_meas(x_i) - F_model(x_i) (N; positive: the model is
// low), with s_i the model's own noise beside it (the seed band: the sd of the
// residual expected from seed scatter alone, i.e. of one realisation about the
// mean, not of the mean). Statistics, each with its value:
//   lag1           rho_1 of r about its mean (biased estimator,
//                  rho_k = sum (r_i - m)(r_{i+k} - m) / sum (r_i - m)^2)
//   n_eff          n / (1 + 2 sum_k rho_k), summed from k = 1 while rho_k > 0
//                  (Geyer's initial positive sequence, first-order form), in
//                  [1, n]; an AR(1) with coefficient phi gives
//                  n (1 - phi) / (1 + phi), white noise n
//   runs_z         Wald-Wolfowitz runs test on the signs of r about zero
//                  (zeros dropped): R runs of n+ positive and n- negative,
//                  mu = 2 n+ n- / n + 1, var = (mu - 1)(mu - 2) / (n - 1),
//                  z = (R - mu) / sqrt(var); z << 0: long runs (structure)
//   spectrum       periodogram of r - mean(r) through FFTW (r2c), P_k =
//                  |X_k|^2 w_k / n^2 (w_k = 2 except DC and Nyquist = 1, so
//                  that sum P_k is the variance); dominant wavelength
//                  n h / k at the largest P_k (k >= 1), and its share of the
//                  variance counting the bins k-1..k+1 (a wave between bins
//                  leaks into its neighbours)
//   correlations   Pearson r of the residual with the model force, the
//                  displacement and the model's slope dF/dx (central
//                  differences of the model low-passed at slope_cutoff_m)
//   windows        mean residual before, at and after the peak of the
//                  low-passed model: the peak window is the contiguous run of
//                  points around the peak where the low-passed model is at
//                  least peak_fraction of its peak (NaN for an empty window)
//   dilation       mean and rms of v_meas - v_model (m) when both are given
//   variance_ratio mean(r^2) / mean(s^2) (about zero: an offset is not
//                  noise); ~1 when the residual is the model's noise; NaN
//                  without a seed band
//   events         abrupt drops of the measured record that the model does
//                  not make: d_i = r_{i+1} - r_i with its robust sd sigma =
//                  1.4826 MAD(d); a point i is flagged when the measured force
//                  falls (F_{i+1} < F_i), |d_i| > event_sd sigma and |d_i| >
//                  event_fraction of the measured force range; flagged points
//                  less than event_merge_m apart are one event, from x_i to
//                  x_{j+1} (widened by the neighbouring steps that fall by
//                  more than 3 sigma too), its
//                  change r_{j+1} - r_i, and the measured vertical displacement's
//                  change over the same points beside it (with its own sd of one
//                  step, when measured). A seating step, a grain jammed and
//                  released, material lost through the gap: a local event that
//                  no smooth effect makes, reported, never fitted
//   noise_var_vn   von Neumann's estimate of the white-noise variance,
//                  sum (r_{i+1} - r_i)^2 / (2 (n - 1)): blind to structure
//                  that is smooth on the grid spacing, so it stands in for the
//                  seed band when there is none
// Pooled over tests: n and n_eff summed, the runs test from the summed R, mu
// and var, the variance ratio sum r^2 / sum s^2, the mean and rms of r / R_t
// (R_t the measured force range of test t), and the scaling with the normal
// load: the per-test mean residual and rms regressed on the load by least
// squares (intercept N, slope N/N, R^2) and named: "offset" when the fitted
// change across the loads is less than half the mean level, "grows_with_load"
// when the intercept is less than a quarter of the level at the mean load,
// else "mixed" ("n/a" with fewer than two distinct loads).
//
// FFTW: plans are made under a lock of this file (the planner is not
// thread-safe); do not run residual analyses and study/analysis/curve_metrics
// filters on different threads at the same time.
#pragma once

#include <cstddef>
#include <limits>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

namespace shearlab {

struct ResidualInput {
    std::string name;
    double normal_load_N = std::numeric_limits<double>::quiet_NaN();
    std::vector<double> x_m;           // uniform grid, increasing
    std::vector<double> measured_N;    // on x_m
    std::vector<double> model_N;       // on x_m
    std::vector<double> model_sd_N;    // on x_m, or empty (no seed band)
    std::vector<double> measured_v_m;  // on x_m, or empty
    std::vector<double> model_v_m;     // on x_m, or empty
};

struct ResidualOptions {
    double slope_cutoff_m = 0.25e-3;  // low-pass of the model before its slope and peak
    double peak_fraction = 0.9;       // peak window: model >= this fraction of its peak
    double event_sd = 8.0;            // events: |d| beyond this many robust sd of one step
    double event_fraction = 0.05;     // ... and beyond this fraction of the measured force range
    double event_merge_m = 0.1e-3;    // flagged steps closer than this are one event
};

struct ResidualEvent {
    double x_start_m = 0.0, x_end_m = 0.0;
    double change_N = 0.0;   // of the residual over the event (a drop: < 0)
    double change_sd = 0.0;  // |change| over the robust sd of one step
    bool has_vertical = false;
    double vertical_change_m = 0.0;  // of the measured vertical displacement over the same points
    double vertical_change_sd = 0.0;
};

struct SpectrumSummary {
    std::vector<double> wavelength_m;  // bins k = 1 .. n/2
    std::vector<double> power;         // N^2, sums (with DC) to the variance
    double dominant_wavelength_m = 0.0;
    double dominant_share = 0.0;  // of the variance about the mean, bins k-1..k+1
};

struct ResidualStats {
    std::string name;
    double normal_load_N = std::numeric_limits<double>::quiet_NaN();
    std::size_t n = 0;
    double force_range_N = 0.0;  // of the measured curve
    std::vector<double> residual_N;
    double mean_N = 0.0, rms_N = 0.0, sd_N = 0.0;
    double lag1 = 0.0;
    double n_eff = 0.0;
    std::size_t runs = 0, positive = 0, negative = 0;
    double runs_z = 0.0;
    SpectrumSummary spectrum;
    double corr_force = 0.0, corr_displacement = 0.0, corr_slope = 0.0;
    double peak_x_m = 0.0;
    double mean_pre_peak_N = 0.0, mean_peak_N = 0.0, mean_post_peak_N = 0.0;  // NaN when empty
    std::size_t n_pre_peak = 0, n_peak = 0, n_post_peak = 0;
    bool has_dilation = false;
    double dilation_mean_m = 0.0, dilation_rms_m = 0.0;
    double variance_ratio = std::numeric_limits<double>::quiet_NaN();  // NaN without a seed band
    double seed_band_rms_N = std::numeric_limits<double>::quiet_NaN();
    double noise_var_vn_N2 = 0.0;
    double step_sd_N = 0.0;  // robust sd of one step of the residual (events)
    std::vector<ResidualEvent> events;
};

struct LoadScaling {
    std::string kind = "n/a";  // offset | grows_with_load | mixed | n/a
    double mean_intercept_N = 0.0, mean_slope = 0.0, mean_r2 = 0.0;
    double rms_intercept_N = 0.0, rms_slope = 0.0, rms_r2 = 0.0;
};

struct PooledResidualStats {
    std::vector<ResidualStats> tests;
    std::size_t n = 0;
    double n_eff = 0.0;
    double mean_rel = 0.0, rms_rel = 0.0;  // of r / R_t
    double lag1 = 0.0;                     // n-weighted mean of the tests'
    double runs_z = 0.0;
    double variance_ratio = std::numeric_limits<double>::quiet_NaN();
    double noise_ratio_vn = 0.0;  // sum r^2 / sum (n_t noise_var_vn_t): > 1 smooth structure
    LoadScaling load_scaling;
};

// Autocorrelation rho_0 .. rho_max_lag of r about its mean (rho_0 = 1; all 0
// for a constant r). max_lag is capped at n - 1.
[[nodiscard]] std::vector<double> autocorrelation(const std::vector<double>& r, std::size_t max_lag);
// n_eff as defined in the header comment (1 for fewer than 2 points, n for a
// constant r: no variation to correlate).
[[nodiscard]] double effective_sample_size(const std::vector<double>& r);
// Runs test z of the signs of r about zero (0 when one sign is missing).
[[nodiscard]] double runs_test_z(const std::vector<double>& r);
// Periodogram of r - mean(r) on spacing dx (FFTW r2c); empty for n < 4.
[[nodiscard]] SpectrumSummary residual_spectrum(const std::vector<double>& r, double dx);
// Pearson correlation; 0 when either vector is constant.
[[nodiscard]] double pearson(const std::vector<double>& a, const std::vector<double>& b);

// std::invalid_argument naming the test for fewer than 8 points, arrays of
// different lengths, a non-finite value, or a grid that is not uniform within
// 1e-6 of its step.
[[nodiscard]] ResidualStats analyse_residual(const ResidualInput& in, const ResidualOptions& opt = {});
[[nodiscard]] PooledResidualStats analyse_residuals(const std::vector<ResidualInput>& in,
                                                    const ResidualOptions& opt = {});

// Per-test keys and the pooled ones; spectra are left out unless with_spectrum.
[[nodiscard]] nlohmann::json to_json(const ResidualStats& s, bool with_spectrum = false);
[[nodiscard]] nlohmann::json to_json(const PooledResidualStats& p, bool with_spectrum = false);

}  // namespace shearlab
