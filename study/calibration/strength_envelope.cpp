#include "study/calibration/strength_envelope.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

#include "study/analysis/sensitivity.hpp"

namespace shearlab {
namespace {

double quantile(std::vector<double> v, double q) {
    std::sort(v.begin(), v.end());
    // Linear interpolation between order statistics (Hyndman & Fan type 7).
    const double h = q * static_cast<double>(v.size() - 1);
    const std::size_t i = static_cast<std::size_t>(std::floor(h));
    if (i + 1 >= v.size()) return v.back();
    return v[i] + (h - static_cast<double>(i)) * (v[i + 1] - v[i]);
}

}  // namespace

double student_t_95(std::size_t dof) {
    if (dof == 0) throw std::invalid_argument("student_t_95: at least 1 degree of freedom");
    return student_t_quantile(0.95, static_cast<double>(dof));
}

StrengthEnvelope strength_envelope(const std::vector<double>& sigma, const std::vector<double>& tau) {
    StrengthEnvelope e;
    e.fit = fit_mohr_coulomb(sigma, tau);
    const std::size_t n = sigma.size();
    const double t = n > 2 ? student_t_95(n - 2) : 0.0;
    const double sc = n > 2 ? e.fit.cohesion_se_Pa : 0.0, sp = n > 2 ? e.fit.friction_angle_se_deg : 0.0;
    e.cohesion_lower_Pa = e.fit.cohesion_Pa - t * sc;
    e.cohesion_upper_Pa = e.fit.cohesion_Pa + t * sc;
    e.friction_angle_lower_deg = e.fit.friction_angle_deg - t * sp;
    e.friction_angle_upper_deg = e.fit.friction_angle_deg + t * sp;
    return e;
}

StrengthEnvelope strength_envelope_from_sets(const std::vector<double>& sigma,
                                             const std::vector<std::vector<double>>& sets) {
    if (sets.size() < 2) throw std::invalid_argument("strength_envelope_from_sets: at least 2 sets of peaks");
    std::vector<double> mean(sigma.size(), 0.0), c, phi;
    for (const std::vector<double>& s : sets) {
        if (s.size() != sigma.size())
            throw std::invalid_argument("strength_envelope_from_sets: one peak per normal stress in every set");
        for (std::size_t i = 0; i < s.size(); ++i) mean[i] += s[i] / static_cast<double>(sets.size());
        const MohrCoulombFit f = fit_mohr_coulomb(sigma, s);
        c.push_back(f.cohesion_Pa);
        phi.push_back(f.friction_angle_deg);
    }
    StrengthEnvelope e;
    e.fit = fit_mohr_coulomb(sigma, mean);
    e.cohesion_lower_Pa = quantile(c, 0.05);
    e.cohesion_upper_Pa = quantile(c, 0.95);
    e.friction_angle_lower_deg = quantile(phi, 0.05);
    e.friction_angle_upper_deg = quantile(phi, 0.95);
    return e;
}

EnvelopeComparison compare_envelopes(const StrengthEnvelope& measured, const StrengthEnvelope& simulated) {
    EnvelopeComparison c{measured, simulated, 0.0, 0.0, 0.0};
    c.cohesion_error_Pa = simulated.fit.cohesion_Pa - measured.fit.cohesion_Pa;
    c.cohesion_relative_error = measured.fit.cohesion_Pa != 0.0
                                    ? c.cohesion_error_Pa / std::abs(measured.fit.cohesion_Pa)
                                    : std::numeric_limits<double>::quiet_NaN();
    c.friction_angle_error_deg = simulated.fit.friction_angle_deg - measured.fit.friction_angle_deg;
    return c;
}

}  // namespace shearlab
