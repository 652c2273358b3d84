#include "study/calibration/objective.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

#include "study/analysis/curve_metrics.hpp"

namespace shearlab {
namespace {

void check_curve(const std::vector<double>& x, const std::vector<double>& f, const std::vector<double>& v,
                 const std::string& what) {
    if (x.size() < 2 || f.size() != x.size() || (!v.empty() && v.size() != x.size()))
        throw std::runtime_error(what + ": at least 2 points, force (and vertical) as long as the displacement");
    for (std::size_t i = 0; i < x.size(); ++i)
        if (!std::isfinite(x[i]) || !std::isfinite(f[i]) || (!v.empty() && !std::isfinite(v[i])))
            throw std::runtime_error(what + ": a value that is not finite at point " + std::to_string(i + 1));
    for (std::size_t i = 1; i < x.size(); ++i)
        if (!(x[i] > x[i - 1])) throw std::runtime_error(what + ": the displacement does not increase");
}

}  // namespace

TestMisfit curve_misfit(const MeasuredTest& m, const SimulatedCurve& s, const ObjectiveWeights& w,
                        const MetricOptions& metrics) {
    check_curve(m.displacement_m, m.shear_force_N, m.vertical_displacement_m, m.source);
    check_curve(s.displacement_m, s.shear_force_N, s.vertical_displacement_m, "simulated curve for " + m.source);
    TestMisfit t;
    t.range_lo_m = std::max(m.displacement_m.front(), s.displacement_m.front());
    t.range_hi_m = std::min(m.displacement_m.back(), s.displacement_m.back());
    const double span = m.displacement_m.back() - m.displacement_m.front();
    if (!(t.range_hi_m - t.range_lo_m >= w.min_coverage * span))
        throw std::runtime_error("simulated curve for " + m.source + " covers " +
                                 std::to_string(std::max(0.0, t.range_hi_m - t.range_lo_m) * 1e3) + " mm of the " +
                                 std::to_string(span * 1e3) + " mm measured");
    const auto [fmin, fmax] = std::minmax_element(m.shear_force_N.begin(), m.shear_force_N.end());
    const double range = *fmax - *fmin;
    if (!(range > 0.0)) throw std::runtime_error(m.source + ": the measured force does not vary");
    const bool dil = m.has_vertical() && !s.vertical_displacement_m.empty();
    double vmin = 0.0, vmax = 0.0, sv = 0.0;
    if (dil) {
        const auto [a, b] = std::minmax_element(m.vertical_displacement_m.begin(), m.vertical_displacement_m.end());
        vmin = *a;
        vmax = *b;
    }
    double ss = 0.0;
    for (std::size_t i = 0; i < m.size(); ++i) {
        const double x = m.displacement_m[i];
        if (x < t.range_lo_m || x > t.range_hi_m) continue;
        const double r = (interpolate_linear(s.displacement_m, s.shear_force_N, x) - m.shear_force_N[i]) / range;
        t.residual.push_back(r);
        ss += r * r;
        if (dil) {
            const double e = interpolate_linear(s.displacement_m, s.vertical_displacement_m, x) - m.vertical_displacement_m[i];
            sv += e * e;
        }
    }
    t.points = t.residual.size();
    if (t.points < 2) throw std::runtime_error(m.source + ": fewer than 2 measured points in the common range");
    t.nrmse = std::sqrt(ss / static_cast<double>(t.points));
    t.misfit = t.nrmse * t.nrmse;

    // Peaks only: curve_metrics wants a lid record, zeros stand in for it.
    const CurveMetrics cm =
        curve_metrics(m.displacement_m, m.shear_force_N, std::vector<double>(m.size(), 0.0), {}, metrics);
    const CurveMetrics cs = curve_metrics(s.displacement_m, s.shear_force_N,
                                          std::vector<double>(s.displacement_m.size(), 0.0), {}, metrics);
    t.peak_force_error = cs.peak_force_N / cm.peak_force_N - 1.0;
    t.displacement_at_peak_error = cm.displacement_at_peak_m != 0.0
                                       ? cs.displacement_at_peak_m / cm.displacement_at_peak_m - 1.0
                                       : 0.0;
    t.misfit += w.peak_force * t.peak_force_error * t.peak_force_error +
                w.displacement_at_peak * t.displacement_at_peak_error * t.displacement_at_peak_error;
    if (dil && vmax > vmin) {
        t.dilation_error = std::sqrt(sv / static_cast<double>(t.points)) / (vmax - vmin);
        t.misfit += w.dilation * *t.dilation_error * *t.dilation_error;
    }
    return t;
}

PooledMisfit pooled_misfit(const std::vector<MeasuredTest>& measured, const std::vector<SimulatedCurve>& simulated,
                           const ObjectiveWeights& w, const MetricOptions& metrics) {
    if (measured.empty() || measured.size() != simulated.size())
        throw std::invalid_argument("pooled_misfit: one simulated curve per measured test, at least one");
    PooledMisfit p;
    for (std::size_t i = 0; i < measured.size(); ++i) {
        p.tests.push_back(curve_misfit(measured[i], simulated[i], w, metrics));
        p.misfit += p.tests.back().misfit / static_cast<double>(measured.size());
        p.residual.insert(p.residual.end(), p.tests.back().residual.begin(), p.tests.back().residual.end());
    }
    return p;
}

}  // namespace shearlab
