#include "study/calibration/nlopt_minimize.hpp"

#include <algorithm>
#include <cmath>
#include <exception>
#include <limits>
#include <memory>
#include <stdexcept>
#include <string>

namespace shearlab {
namespace {

struct Context {
    const std::function<double(const std::vector<double>&)>* f;
    std::vector<double> x;
    std::vector<double> best_x;
    double best = std::numeric_limits<double>::infinity();
    int evaluations = 0;
    std::exception_ptr error;
    nlopt_opt opt;
};

double trampoline(unsigned n, const double* x, double* grad, void* data) {
    auto* c = static_cast<Context*>(data);
    (void)grad;  // derivative-free algorithms only
    try {
        c->x.assign(x, x + n);
        const double v = (*c->f)(c->x);
        ++c->evaluations;
        // A NaN would stall BOBYQA's models: it is the worst value instead.
        const double y = std::isnan(v) ? std::numeric_limits<double>::max() : v;
        if (y < c->best) {
            c->best = y;
            c->best_x = c->x;
        }
        return y;
    } catch (...) {
        c->error = std::current_exception();
        nlopt_force_stop(c->opt);
        return std::numeric_limits<double>::max();
    }
}

}  // namespace

NloptResult nlopt_minimize(const std::function<double(const std::vector<double>&)>& f, std::vector<double> x0,
                           const std::vector<double>& lower, const std::vector<double>& upper,
                           nlopt_algorithm algorithm, int max_evaluations, double xtol_rel, double ftol_abs) {
    const std::size_t n = x0.size();
    if (n == 0 || lower.size() != n || upper.size() != n || max_evaluations <= 0)
        throw std::invalid_argument("nlopt_minimize: x0, lower and upper must have one size > 0, max_evaluations > 0");
    for (std::size_t i = 0; i < n; ++i) x0[i] = std::clamp(x0[i], lower[i], upper[i]);
    std::unique_ptr<nlopt_opt_s, decltype(&nlopt_destroy)> opt(nlopt_create(algorithm, static_cast<unsigned>(n)),
                                                               &nlopt_destroy);
    if (!opt) throw std::runtime_error("nlopt_minimize: nlopt_create failed");
    Context c{&f, {}, x0, std::numeric_limits<double>::infinity(), 0, nullptr, opt.get()};
    nlopt_set_lower_bounds(opt.get(), lower.data());
    nlopt_set_upper_bounds(opt.get(), upper.data());
    nlopt_set_min_objective(opt.get(), &trampoline, &c);
    nlopt_set_maxeval(opt.get(), max_evaluations);
    if (xtol_rel > 0.0) nlopt_set_xtol_rel(opt.get(), xtol_rel);
    if (ftol_abs > 0.0) nlopt_set_ftol_abs(opt.get(), ftol_abs);
    double value = 0.0;
    std::vector<double> x = x0;
    const nlopt_result status = nlopt_optimize(opt.get(), x.data(), &value);
    if (c.error) std::rethrow_exception(c.error);
    NloptResult r;
    // The best point seen, which is what NLopt returns on success and what a
    // caller wants after a roundoff or evaluation-limit stop as well.
    r.x = c.best_x;
    r.value = c.best;
    r.evaluations = c.evaluations;
    r.status = static_cast<int>(status);
    if (c.evaluations == 0) {
        r.x = x0;
        r.value = f(x0);
        r.evaluations = 1;
    }
    return r;
}

}  // namespace shearlab
