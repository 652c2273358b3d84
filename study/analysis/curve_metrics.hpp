// Metrics of one direct-shear curve (issue 5, the sensitivity study): peak and
// residual shear force, initial gradient, force at set displacements, curve
// type, dilation and broken bonds, all taken on a low-pass smoothed curve.
//
// A shear curve is sampled at (roughly) uniform steps of the shear
// displacement d (m): shear force F (N), lid displacement (m, > 0 dilation)
// and the running count of broken bonds. The DEM force is noisy (contacts
// forming and breaking), so the metrics that read a single point (the peak,
// the force at a displacement, the initial gradient) read the *smoothed*
// curve; the raw peak and the rms of (raw - smoothed) are reported beside it
// so the smoothing can be judged.
//
// The filter (spectral_lowpass):
//   * Ends. A plain FFT treats the record as periodic, so a curve that ends
//     higher than it starts would be pulled together at its ends. The line
//     joining the two end values is removed first (and added back after), and
//     the remainder, now zero at both ends, is extended by odd reflection about
//     each end to length 2(N-1) (a sine series). The extended signal is
//     continuous with a continuous slope at the ends, so the slope at the ends
//     is kept: a linear ramp is returned exactly, and the initial gradient of a
//     shear curve is not flattened (an even, mirror extension would force a
//     zero slope there). The price: the smoothed value at each end is the raw
//     end sample, and the reflection flips the curvature there, so noise and
//     fast components are only partly removed within about two cutoff
//     wavelengths of the ends (a strongly bending start, such as F'' = -68
//     N/mm^2 of a curve peaking at 4 mm, is biased by ~0.2 N within 1.5 mm).
//     A one-sided estimate of the end value (a local fit) would trade that
//     noise for a curvature bias of the initial gradient; the raw end sample
//     is kept.
//   * Response. A raised-cosine taper in wavenumber f = 1/wavelength: gain 1
//     for wavelengths >= 2 * cutoff, gain 0 for wavelengths <= cutoff, and
//     0.5 * (1 + cos(pi * (f - f_c/2) / (f_c/2))) in between (f_c = 1/cutoff).
//     The smooth taper keeps the ringing next to a step small (a sharp cut
//     rings by ~9 % of the step, the Gibbs overshoot).
//   * The sample spacing dx is taken as uniform: callers pass the mean step.
//
// Metric definitions (curve_metrics), with d0 the first displacement (0 for
// shearlab curves, whose first record is the loaded state):
//   peak_force_N, displacement_at_peak_m  maximum of the smoothed force, refined
//       by the parabola through the largest sample and its two neighbours
//       (not refined when the maximum is the first or last sample);
//   raw_peak_force_N  largest raw sample;
//   initial_gradient_N_per_m  secant of the smoothed force from d0 to
//       d0 + gradient_range_m (to the last sample when the curve is shorter);
//   force_at  smoothed force linearly interpolated at each requested
//       displacement; NaN for a displacement outside [d0, d_last] -- the only
//       NaN a CurveMetrics can hold (to_json writes it as null);
//   residual_force_N  mean of the smoothed force over the samples within
//       residual_window_m of the end, bounds included (the whole curve if it
//       is shorter);
//   curve_type  "peaked" when residual < (1 - peaked_drop) * peak and the peak
//       lies before the residual window, otherwise "asymptotic";
//   max_dilation_m, final_dilation_m  maximum and last value of the smoothed
//       lid displacement;
//   bonds_broken  last value of the broken-bond count (0 when not given);
//   noise_rms_N  rms of (raw - smoothed) force over the whole curve.
#pragma once

#include <string>
#include <utility>
#include <vector>

#include <nlohmann/json.hpp>

#include "study/io/metric_options.hpp"

namespace shearlab {

// Low-pass filter of a uniformly sampled signal (spacing dx): removes the
// components of wavelength shorter than cutoff_wavelength (same unit as dx),
// see the header comment for the end treatment and the taper. Returns the
// input unchanged when it has fewer than 4 samples or when
// cutoff_wavelength <= 2 dx (nothing above the Nyquist wavenumber to remove).
// Throws std::invalid_argument for dx or cutoff_wavelength not finite and
// positive or a non-finite sample. Thread-safe (FFTW planning is serialised).
[[nodiscard]] std::vector<double> spectral_lowpass(const std::vector<double>& y, double dx,
                                                   double cutoff_wavelength);

struct CurveMetrics {
    double peak_force_N = 0.0;
    double displacement_at_peak_m = 0.0;
    double initial_gradient_N_per_m = 0.0;
    double residual_force_N = 0.0;
    std::vector<std::pair<double, double>> force_at;  // (displacement m, force N or NaN beyond the curve)
    std::string curve_type;                           // "peaked" | "asymptotic"
    double max_dilation_m = 0.0;
    double final_dilation_m = 0.0;
    long bonds_broken = 0;
    double raw_peak_force_N = 0.0;
    double noise_rms_N = 0.0;
};

// The metrics of one curve (definitions in the header comment). disp must be
// strictly increasing; bonds_broken may be empty. Throws std::invalid_argument
// for fewer than 2 samples, arrays of different lengths, a non-finite value,
// a displacement that does not increase, or invalid options.
[[nodiscard]] CurveMetrics curve_metrics(const std::vector<double>& disp, const std::vector<double>& force,
                                         const std::vector<double>& lid,
                                         const std::vector<double>& bonds_broken, const MetricOptions& opt);

// Keys with units in mm and N: peak_shear_force_N, displacement_at_peak_mm,
// initial_gradient_N_per_mm, residual_force_N, force_at_<d>mm_N (one per
// requested displacement, e.g. force_at_5mm_N; null beyond the curve),
// curve_type, max_dilation_mm, final_dilation_mm, bonds_broken,
// raw_peak_shear_force_N, noise_rms_N.
[[nodiscard]] nlohmann::json to_json(const CurveMetrics& m);

}  // namespace shearlab
