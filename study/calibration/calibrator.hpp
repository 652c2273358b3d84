// The calibration loop: which parameter values make a noisy, expensive
// simulator reproduce measured curves, with an honest uncertainty.
//
// It is generic over the evaluation: the caller maps a batch of requests
// (parameter values, packing seed) to misfits, so the loop runs the same on
// DEM (through the study runner, --jobs wide) and on an analytic simulator in
// the unit tests.
//
// Misfit. An evaluation returns S >= 0, the pooled mean squared misfit (for
// the default objective S = NRMSE^2 of the shear force, see objective.hpp),
// and optionally its normalised residual vector r (S = mean r^2).
//
// Loop (Bayesian optimisation with a noisy surrogate; Jones et al. 1998,
// Picheny et al. 2013), then a least-squares finish on the residuals:
//   1. a maximin Latin hypercube of n0 points (default max(4 d, d + 3)) in
//      the unit cube of the parameters (parameter_space.hpp);
//   2. rounds: fit the GP with a noise term to y = ln(S + 1e-12) (misfits
//      span decades; the log gives the bowl near the optimum its share of the
//      surrogate's resolution), propose q points (acquisition.hpp), evaluate;
//   3. stop when the budget (less the refinement and replicate points) is
//      spent or when, `stop_patience` rounds in a row, the largest expected
//      improvement of ln S is below `stop_ei` (0.01: a 1 % better misfit is
//      not expected anywhere);
//   4. from the minimum of the GP's posterior mean (not the smallest observed
//      S, which is biased low by the seed noise), `refine_steps` Gauss-Newton
//      steps on the residuals' local model (below), each evaluated: a noisy
//      scalar locates the basin, the residual vectors locate its bottom;
//   5. `replicates` evaluations at the estimate u* with new seeds.
// Every evaluation (design, acquisition, refine, retry, replicate) is a point
// of the budget. A failed evaluation is retried once with the seed +
// retry_seed_offset, then counted as failed: it enters the surrogate at
// ln(penalty_factor x the largest successful S), which steers the search
// away without a cliff, and has no residuals.
//
// Local model. The residual vectors of the evaluations nearest u* (in the
// GP's metric, distances divided by its length scales, so that a parameter
// the misfit ignores does not decide who is near; at least 2 d + 4 points,
// 4 d by default, more until they span every direction) are fitted by least
// squares with r(u) = c + J (u - u*) + sum_k h_k (u_k - u*_k)^2 (the axis
// curvature keeps a bowl's curvature out of J). Each column J_k is shrunk by
// its noise (positive-part James-Stein): its squared norm must exceed n s^2
// [(A^T A)^-1]_kk (the noise norm expected from the fit's residual variance
// s^2) by 3 sd of a chi^2_n, else the column is zero: over n components a
// pure-noise column would add up to a false sensitivity.
//
// Uncertainty. With rbar the replicates' mean residual at u* (c without them),
//   perp = rbar minus its projection on the columns of J (what the
//          parameters cannot explain: measured scatter, model error and the
//          replicates' own scatter, all of which move the estimate),
//   sigma^2 = |perp|^2 / (n - rank J),
//   n_eff = n / tau, tau = 1 + 2 sum_k rho_k the integrated autocorrelation
//   of perp about zero (summed while rho_k > 0; an offset or a slow wave in
//   the residual counts as few independent observations, white noise as n),
// the likelihood of u is the Gaussian one of the linearised residuals in the
// parameters J resolves (the others flat), centred at u* + m, m the least
// squares step from rbar (kept inside the local model's cloud), with the
// covariance
//   C = Cw + (t_{0.95,R-1} / z_{0.95})^2 (Cs - Cw)_+ + Cs / R,
//   Cw = sigma^2 n / n_eff (J^T J)^-1   the white part,
//   Cs = the covariance of the replicates' parameter shifts
//        (J^T J)^-1 J^T (r_i - rbar)    one packing's whole scatter;
// (Cs - Cw)_+, its part beyond the white one, is what a packing moves along
// the parameters (the measured sample being one more packing), t-scaled for
// the R - 1 degrees of freedom it is estimated on; Cs / R is rbar's own. It is
// sampled with a flat prior on the cube by posterior.hpp: 90 % intervals,
// correlation, and "not identified" for a parameter whose interval spans most
// of its bounds. sigma_sim^2, the between-seed variance of the replicates'
// residuals, is reported beside it. Without residual vectors the likelihood
// is -n_eff (Sbar(u) - Sbar(u*)) / (2 sigma^2) on the surrogate's
// Sbar = exp(GP mean), sigma^2 = Sbar(u*), n_eff the evaluations' own.
//
// Check. The local model sees the few evaluations nearest u*, each on its
// own packing; on a small sample a packing's shift of the whole curve can
// pass for a parameter's slope there and give a narrow interval around a
// wrong value. Two other readings of the same evaluations are therefore
// sampled too:
//   - the same local model on a wide cloud: the nearest evaluations that
//     reach at least one of the surrogate's length scales from u* along
//     every parameter (at most half the cube). When the search has gathered
//     its last points within a few hundredths of the cube, the narrow
//     cloud's slopes are read over a distance where the packings' own
//     differences are as large as the parameter's effect (on the
//     Enschede-size sample the narrow cloud gave the friction 3.6 times the
//     sensitivity the runs show, docs/calibration.md). Where a parameter's
//     90 % intervals of the two do not overlap, the reported posterior is
//     their equal mixture;
//   - the surrogate's likelihood above (every evaluation, scalar misfits;
//     n_eff the local model's when there is one). Where the (possibly
//     mixed) local posterior resolves a parameter (identified) and the
//     surrogate's does not, the surrogate's joins the equal mixture.
// The data's readings disagree there, and the wider one is not ruled out
// (posterior.hpp). Otherwise the local posterior is reported as it is. Tried and not kept (docs/calibration.md):
// a wild cluster bootstrap of the local model, one intercept per pool
// packing, and the equal mixture always.
// Assumption: the misfit is (mostly) a mean of squared residuals; weights on
// peak or dilation errors shape the search but not the likelihood.
#pragma once

#include <cstddef>
#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "core/eigen_dense.hpp"

#include "study/calibration/acquisition.hpp"
#include "study/calibration/parameter_space.hpp"
#include "study/calibration/posterior.hpp"

namespace shearlab {

// k_calibrator_revision: the revision of the search. Bump it in the same
// commit as any change that proposes other points from the same evaluations
// (the design, the surrogate, the acquisition, the refinement, the stop
// rule): a calibration folder made by another revision is refused at once,
// by calibrate (resume) and by explain --from (a replay), instead of at the
// first batch that differs (dem_calibration.cpp, definition.json).
inline constexpr int k_calibrator_revision = 1;

struct EvaluationRequest {
    std::size_t index = 0;       // position in the history (deterministic: resume replays it)
    std::vector<double> values;  // physical parameter values
    std::uint64_t seed = 0;      // packing seed
    int attempt = 1;             // 2 for the retry
};

struct EvaluationResult {
    bool ok = false;
    double misfit = 0.0;          // S
    std::vector<double> residual;  // normalised residuals (optional)
    double n_eff = 0.0;           // effective observations (used when no residual)
    std::string error;
};

using BatchEvaluator = std::function<std::vector<EvaluationResult>(const std::vector<EvaluationRequest>&)>;

// An evaluation made before this calibration, at a point of its parameter
// space (unit coordinates), with the same objective: another calibration's
// run whose extra parameters sat at known values (the loop's refit of a
// re-simulated effect starts from the calibration's runs, the effect at the
// base case's value). It joins the surrogate as if run here, costs none of
// the budget and is never run again; with its residual vector it also joins
// the local model of the refinement and of the uncertainty.
struct PriorEvaluation {
    std::vector<double> unit;
    double misfit = 0.0;
    std::uint64_t seed = 0;  // its packing seed, for the history
    int attempts = 1;
    std::vector<double> residual;  // its normalised residuals (empty: none; the local model then skips it)
};

struct CalibrationOptions {
    std::size_t budget = 60;
    std::vector<PriorEvaluation> prior;  // history rows of kind "prior", first
    std::size_t initial_points = 0;  // 0: max(4 d, d + 3), less the prior evaluations, at least d + 1
    std::size_t batch_size = 1;
    std::size_t replicates = 3;
    std::size_t refine_steps = 3;  // Gauss-Newton steps on the residuals, each one evaluation
    AcquisitionOptions acquisition;
    double stop_ei = 0.01;
    std::size_t stop_patience = 2;
    std::uint64_t design_seed = 1;
    std::uint64_t first_seed = 1;  // seed of evaluation k: first_seed + k
    // With a pool of n packings (n > 0): evaluation k takes first_seed + (k
    // mod n), or, when that packing was already run at the same point (a
    // search that returns to a point, replicates at the last refinement
    // point), the next pool packing not run there; with every pool packing
    // run there, first_seed + n + k, a packing of its own. A point is never
    // run twice on one packing: that would be the same run again.
    std::uint64_t seed_pool = 0;
    std::uint64_t retry_seed_offset = 1000003;
    double penalty_factor = 2.0;
    // Sample the surrogate's posterior as a check on the local model's
    // (header comment); false reports the local model's alone.
    bool surrogate_check = true;
    // Refit the local model on a cloud spanning a surrogate length scale
    // along every parameter and mix its posterior in where the two intervals
    // do not overlap (header comment, "Check").
    bool wide_cloud_check = true;
    PosteriorOptions posterior;
};

struct Evaluation {
    std::size_t index = 0;
    std::string kind;  // design | acquisition | refine | replicate
    std::size_t round = 0;
    std::vector<double> unit, values;
    std::uint64_t seed = 0;
    int attempts = 0;
    bool ok = false;
    double misfit = 0.0;
    std::string error;
};

struct ParameterEstimate {
    std::string name;
    double value = 0.0;   // at u*, the last evaluated estimate
    double median = 0.0;  // posterior
    double lower = 0.0, upper = 0.0;  // central interval at the posterior level
    ParameterInterval unit;           // the same in unit coordinates, with the flags
};

// "lower" or "upper" when an estimate sits on that bound of its search
// (within 1e-9 of the range), nullptr inside. The interval flags of
// ParameterInterval say whether the 90 % interval reaches a bound, not this.
[[nodiscard]] inline const char* estimate_at_bound(double value, double lower, double upper) {
    const double tol = 1e-9 * (upper - lower);
    if (value <= lower + tol) return "lower";
    if (value >= upper - tol) return "upper";
    return nullptr;
}

struct CalibrationResult {
    std::vector<Evaluation> history;
    std::vector<std::vector<double>> residuals;  // per history entry (empty for a failure or when none was given)
    std::vector<ParameterEstimate> parameters;
    Eigen::MatrixXd correlation;
    std::vector<double> best_unit, best_values;
    double predicted_misfit = 0.0;  // Sbar(u*)
    std::vector<double> replicate_misfits;
    double seed_noise_sd_log = 0.0;  // sd of ln S over the replicates (0 with fewer than 2)
    // sigma^2 and n_eff of the likelihood; sigma2_sim the replicates' between-seed variance
    double gp_noise_sd_log = 0.0;    // the surrogate's fitted noise
    double sigma2 = 0.0, sigma2_sim = 0.0, n_eff = 0.0;
    // per parameter: the sd of its estimate that packing-to-packing scatter
    // alone gives, in unit coordinates (from the replicates; 0 without them
    // or when the local model does not resolve the parameter)
    std::vector<double> seed_parameter_sd;
    // per parameter: the surrogate's posterior resolves it (the check above)
    std::vector<bool> surrogate_identified;
    bool mixed_with_surrogate = false;  // the reported posterior is the mixture
    bool mixed_with_wide_cloud = false;  // ... with the wide cloud's local model
    double posterior_ess = 0.0;
    std::vector<Eigen::VectorXd> posterior_draws;  // physical values, equally weighted
    std::size_t points_used = 0, failed = 0, rounds = 0;
    std::string stop_reason;
    std::string uncertainty_method;
};

// std::invalid_argument for no parameter, an invalid parameter, a budget
// smaller than the initial design plus the refinement steps and the
// replicates, or batch_size 0; std::runtime_error when every evaluation of the
// initial design fails (there is nothing to model), naming the first error.
[[nodiscard]] CalibrationResult calibrate(const std::vector<CalibrationParameter>& params,
                                          const BatchEvaluator& evaluate, const CalibrationOptions& opt);

// n / tau of a residual vector (see the header comment); 1 for an empty one.
[[nodiscard]] double effective_observations(const std::vector<double>& r);

}  // namespace shearlab
