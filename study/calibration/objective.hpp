// The misfit between measured and simulated shear curves: what a calibration
// minimises.
//
// Per test, over the common displacement range [max(x_m0, x_s0),
// min(x_m_last, x_s_last)], at the measured points inside it (the measured
// record is what is fitted, unsmoothed; the simulated curve is linearly
// interpolated onto it):
//   r_k = (F_sim(x_k) - F_meas(x_k)) / R,   R = max F_meas - min F_meas
//   NRMSE = sqrt(mean r_k^2)
// (normalised by the measured force range so that tests at different normal
// loads weigh alike). Optional terms, each a relative error squared times its
// weight: peak force (F_peak,sim / F_peak,meas - 1), displacement at peak
// (the same ratio), and, when both curves have a vertical displacement,
// dilation: the RMSE of v over the common range divided by the measured v
// range. Peaks read the low-pass smoothed curves (curve_metrics with the
// given MetricOptions); smoothing never touches the residuals.
//   misfit_t = NRMSE_t^2 + w_peak e_peak^2 + w_xpeak e_xpeak^2 + w_dil e_dil^2
// Several tests pool as the mean of misfit_t, with all residual vectors
// concatenated (the calibrator's noise estimate reads them).
// A simulated curve that covers less than `min_coverage` of the measured
// displacement range is refused (std::runtime_error): a run that stopped early
// is a failed evaluation, not a good fit of its first millimetre.
#pragma once

#include <optional>
#include <vector>

#include "study/io/measured_curve.hpp"
#include "study/io/metric_options.hpp"

namespace shearlab {

struct SimulatedCurve {
    std::vector<double> displacement_m;
    std::vector<double> shear_force_N;
    std::vector<double> vertical_displacement_m;  // may be empty
};

struct ObjectiveWeights {
    double peak_force = 0.0;
    double displacement_at_peak = 0.0;
    double dilation = 0.0;
    double min_coverage = 0.5;
};

struct TestMisfit {
    double nrmse = 0.0;
    double peak_force_error = 0.0;            // relative, signed
    double displacement_at_peak_error = 0.0;  // relative, signed
    std::optional<double> dilation_error;     // relative RMSE, when both have v
    double misfit = 0.0;
    std::size_t points = 0;
    double range_lo_m = 0.0, range_hi_m = 0.0;
    std::vector<double> residual;  // r_k
};

struct PooledMisfit {
    double misfit = 0.0;
    std::vector<TestMisfit> tests;
    std::vector<double> residual;
};

[[nodiscard]] TestMisfit curve_misfit(const MeasuredTest& measured, const SimulatedCurve& simulated,
                                      const ObjectiveWeights& w, const MetricOptions& metrics);
// One simulated curve per measured test, in order.
[[nodiscard]] PooledMisfit pooled_misfit(const std::vector<MeasuredTest>& measured,
                                         const std::vector<SimulatedCurve>& simulated, const ObjectiveWeights& w,
                                         const MetricOptions& metrics);

}  // namespace shearlab
