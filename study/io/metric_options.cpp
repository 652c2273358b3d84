#include "study/io/metric_options.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

#include "study/io/json_reader.hpp"

namespace shearlab {

void MetricOptions::validate() const {
    auto positive = [](double v, const char* name) {
        if (!(std::isfinite(v) && v > 0.0))
            throw std::invalid_argument(std::string("metric options: ") + name + " must be finite and > 0 (m), got " +
                                        format_number(v));
    };
    positive(cutoff_wavelength_m, "cutoff_wavelength_m");
    positive(gradient_range_m, "gradient_range_m");
    positive(residual_window_m, "residual_window_m");
    for (std::size_t i = 0; i < force_at_m.size(); ++i)
        if (!(std::isfinite(force_at_m[i]) && force_at_m[i] >= 0.0))
            throw std::invalid_argument("metric options: force_at_m[" + std::to_string(i) +
                                        "] must be finite and >= 0 (m), got " + format_number(force_at_m[i]));
    if (!(std::isfinite(peaked_drop) && peaked_drop >= 0.0 && peaked_drop < 1.0))
        throw std::invalid_argument("metric options: peaked_drop must be in [0, 1) (-), got " +
                                    format_number(peaked_drop));
}

std::vector<std::string> study_metric_names(const MetricOptions& m) {
    std::vector<std::string> rest = {"bonds_broken", "final_dilation_mm", "max_dilation_mm", "noise_rms_N",
                                     "raw_peak_shear_force_N"};
    for (double d : m.force_at_m) rest.push_back("force_at_" + format_number(d * 1e3, 6) + "mm_N");
    std::sort(rest.begin(), rest.end());
    rest.erase(std::unique(rest.begin(), rest.end()), rest.end());
    std::vector<std::string> out = {"peak_shear_force_N", "displacement_at_peak_mm", "initial_gradient_N_per_mm",
                                    "residual_force_N"};
    out.insert(out.end(), rest.begin(), rest.end());
    return out;
}

}  // namespace shearlab
