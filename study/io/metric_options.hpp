// Options of the curve metrics (study/analysis/curve_metrics.hpp): what a
// study definition or a calibration file sets under "metrics". A plain struct
// here, on the input floor, so that the readers need not include the analysis.
#pragma once

#include <string>
#include <vector>

namespace shearlab {

struct MetricOptions {
    double cutoff_wavelength_m = 1e-3;  // low-pass cutoff, m
    double gradient_range_m = 5e-4;     // initial gradient: secant from d0 to d0 + this, m
    std::vector<double> force_at_m = {0.005, 0.010};  // displacements to read the force at, m
    double residual_window_m = 1e-3;    // residual force: mean over the last window, m
    double peaked_drop = 0.05;          // "peaked": residual below (1 - peaked_drop) * peak

    // Throws std::invalid_argument naming the option for a value that is not
    // finite, a length <= 0 (a force_at displacement < 0), or a peaked_drop
    // outside [0, 1).
    void validate() const;
};

// The numeric metric columns a case reports for these options, headline
// numbers first (peak_shear_force_N, displacement_at_peak_mm,
// initial_gradient_N_per_mm, residual_force_N), the rest in name order: the
// numeric keys of to_json(CurveMetrics) (study/analysis/curve_metrics.hpp;
// a unit test holds the two lists equal).
[[nodiscard]] std::vector<std::string> study_metric_names(const MetricOptions& m);

}  // namespace shearlab
