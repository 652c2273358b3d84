// A bounded minimisation through NLopt's C API (Johnson, "The NLopt
// nonlinear-optimization package"), for the calibration's inner problems: the
// surrogate's hyperparameters, the acquisition and the surrogate's minimum.
// Only derivative-free algorithms are used (the functions are cheap and
// smooth, and low-dimensional: at most a few parameters plus two), e.g.
// NLOPT_LN_BOBYQA (Powell's bound-constrained quadratic models) for local
// refinement and NLOPT_GN_DIRECT_L (Gablonsky & Kelley's locally biased
// DIRECT) for a deterministic global search of the unit cube.
//
// An exception thrown by the function stops NLopt (nlopt_force_stop) and is
// rethrown to the caller, never carried through NLopt's C frames.
#pragma once

#include <functional>
#include <vector>

#include <nlopt.h>

namespace shearlab {

struct NloptResult {
    std::vector<double> x;
    double value = 0.0;
    int evaluations = 0;
    int status = 0;  // nlopt_result
};

// Minimises f over the box [lower, upper] from x0 (clamped into the box).
// max_evaluations > 0; xtol_rel / ftol_abs <= 0 leave that stop off.
[[nodiscard]] NloptResult nlopt_minimize(const std::function<double(const std::vector<double>&)>& f,
                                         std::vector<double> x0, const std::vector<double>& lower,
                                         const std::vector<double>& upper, nlopt_algorithm algorithm,
                                         int max_evaluations, double xtol_rel = 1e-6, double ftol_abs = 0.0);

}  // namespace shearlab
