// Cohesion c and friction angle phi from the peaks of tests at several normal
// stresses, measured against simulated: tau_peak = c + sigma_n tan(phi).
//
// The line is the least-squares fit of fit_mohr_coulomb (study/analysis/
// fits.hpp). Intervals at 90 %:
//   from one set of points: the estimate +- t_{0.95, n-2} times its standard
//     error (phi's by the delta method), the Student t quantile from the
//     standard table for n - 2 <= 10 degrees of freedom and the
//     Cornish-Fisher expansion beyond (Abramowitz & Stegun 26.7.5, error
//     below 1e-4 there); none for n = 2 (the line passes through both);
//   from many sets (simulated peaks at parameter draws of the posterior, or
//     at seed replicates): the 5 % and 95 % quantiles of the fitted c and phi
//     over the sets, which carries the parameters' uncertainty and their
//     correlation into c and phi.
#pragma once

#include <cstddef>
#include <vector>

#include "study/analysis/fits.hpp"

namespace shearlab {

struct StrengthEnvelope {
    MohrCoulombFit fit;
    double cohesion_lower_Pa = 0.0, cohesion_upper_Pa = 0.0;  // 90 %; equal to the estimate when n = 2
    double friction_angle_lower_deg = 0.0, friction_angle_upper_deg = 0.0;
};

// Two-sided 90 % interval factor t_{0.95, dof}; std::invalid_argument for dof < 1.
[[nodiscard]] double student_t_95(std::size_t dof);

[[nodiscard]] StrengthEnvelope strength_envelope(const std::vector<double>& normal_stress_Pa,
                                                 const std::vector<double>& peak_shear_stress_Pa);

// sets[j][i]: the peak shear stress of set j at normal_stress_Pa[i]. The
// point estimate is the fit of the per-stress means; the interval the 5-95 %
// quantiles of the per-set fits. std::invalid_argument for fewer than 2 sets.
[[nodiscard]] StrengthEnvelope strength_envelope_from_sets(const std::vector<double>& normal_stress_Pa,
                                                           const std::vector<std::vector<double>>& sets);

struct EnvelopeComparison {
    StrengthEnvelope measured, simulated;
    double cohesion_error_Pa = 0.0;          // simulated - measured
    double cohesion_relative_error = 0.0;    // / |measured c|, NaN when c_measured = 0
    double friction_angle_error_deg = 0.0;   // simulated - measured
};

[[nodiscard]] EnvelopeComparison compare_envelopes(const StrengthEnvelope& measured, const StrengthEnvelope& simulated);

}  // namespace shearlab
