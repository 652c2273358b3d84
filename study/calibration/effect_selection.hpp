// Which effect of the catalogue (effects.hpp) the calibrated model lacks, if
// any: the decision of the closing loop (issue 15), taken from the evidence in
// the residual, never from knowing what was put in.
//
// Input: per test the measured record, the calibrated model's simulated mean
// curve and its seed band (the sd of one realisation about the mean, on the
// model's points; optional), and the box. The common grid of a test is
// uniform over [max(x_meas,0, x_model,0), min(x_meas,last, x_model,last)] with
// the measured points' mean spacing (or SelectionOptions::grid_step_m), the
// measured curve interpolated linearly onto it; it stays fixed while effects
// move the model in x (the model is extrapolated linearly at its ends then).
//
// Misfit: e_ti = (F_meas - F_eff) / R_t (R_t the measured force range on the
// grid), S = mean over tests of mean_i e_ti^2 (NRMSE^2 pooled, every test
// weighing alike: the calibration's objective).
//
// Candidates. Each candidate alone, then pairs of apparatus candidates: among
// the `pair_candidates` best singles (by the criterion, only those better than
// the model as it is), and the best single with every other apparatus single
// (forward selection: the second effect may explain little on its own). An apparatus candidate is refitted on the fixed simulated
// curves, no DEM run: its parameters, plus an overall force scale s in
// [scale_lower, scale_upper] standing in for the calibrated parameters the
// effect interacts with (friction and stiffness set the force level; s is not
// added to a row that is itself a force factor), F_eff = effect(s F_model).
// The fit is bounded least squares of S in the unit cube of the parameters by
// NLopt's BOBYQA from `starts` points (the neutral point, then a Halton
// sequence), the best kept. Standard errors: J the finite-difference Jacobian
// of e (steps 1e-3 of each range, one-sided at a bound), W the test weights
// 1 / n_t (normalised to mean 1), the sandwich
//   Cov = sigma^2 (J'WJ)^-1 J'W^2J (J'WJ)^-1,  sigma^2 = sum e^2 / (n - k),
// inflated by n / n_eff of the residual after the fit (an autocorrelated
// residual carries fewer independent observations). A dem candidate goes
// through the DemRefit callback (it re-simulates and refits the effect's case
// keys with the calibrated parameters; its values and standard errors are the
// callback's); without a callback it is listed as not fitted.
//
// Criterion: BIC on the effective sample size,
//   BIC = n_e ln S + k ln n_e,
// k the parameters added to the calibrated model (0 for the model as it is),
// n_e one number for every candidate: the summed per-test n_eff
// (residual_analysis.hpp) of the residual after the candidate with the
// smallest S, pairs included (the most complete description, so its residual
// is the closest to the noise; taking the least fitted residual would count
// structure as correlation and the most fitted candidate's own makes the
// criterion no kinder to it). The singles are ranked for the pairs with a
// first n_e from the singles alone. Delta BIC = BIC(model as is) - BIC(candidate).
// A candidate is supported when all of
//   Delta BIC >= bic_threshold (10: "very strong" on Kass & Raftery's scale),
//   structure removed (S_before - S_after) / (S_before - S_noise) >= min_structure_removed (0.75),
//   relative error reduction 1 - NRMSE_after / NRMSE_before >= min_error_reduction (0.3),
//     or, when the noise dominates the error, the residual after passes the
//     noise check below (S_after <= noise_variance_ratio S_noise and
//     runs z >= -noise_runs_z): it removed all there was to remove,
// with S_noise the noise's share of S: the seed band's mean square over R_t^2
// when every test has one, else von Neumann's estimate (difference-based,
// blind to smooth structure). A pair replaces its better member only when it
// is supported against that member too (the same three tests with the member
// as "before"), and a candidate that carries the force scale only when its
// Delta BIC against the force scale alone (fitted as a reference) reaches the
// threshold too (else its evidence is a
// recalibrated force level, which every such candidate shares, not the
// effect's).
// Cross-validation across the tests (the normal loads), with 3 tests or
// more: each apparatus candidate is refitted with one test left out and
// predicts it; the mean of the left-out tests' NRMSE^2 must be below the
// model's as it is, below the force scale's alone when the candidate carries
// the scale, and below its better member's for a pair. An effect of the
// apparatus acts alike on every test, so its parameters fitted on some tests
// carry over to the others; a fit that only bends one record does not.
// Decision:
//   effect       the supported candidate with the largest Delta BIC, unless
//                another candidate (not a pair holding it, nor a member of
//                it, nor one that does not beat the force scale alone, nor a
//                pair not supported against its member) comes within ambiguity_margin (6, "strong" on Kass &
//                Raftery's scale) of its Delta BIC: then `unexplained`,
//                "ambiguous", naming both;
//   none         no candidate supported and the residual as it is is the
//                model's noise: runs z >= -noise_runs_z (3; one-sided: a
//                missing effect leaves long runs, too many runs is noise
//                with negative correlation, or chance) and the variance
//                ratio (seed band, else von Neumann) <= noise_variance_ratio (2);
//                With seed replicates (two or more per test, LoopTest::
//                model_replicates_N) the seed noise is taken as correlated
//                along x, as DEM packing scatter is (one packing is stronger
//                or weaker over millimetres): the residual is whitened with
//                the covariance (1 + 1/R) s_i s_j phi^|i-j| + sigma_m^2
//                delta_ij (phi the replicates' lag-1 autocorrelation, R their
//                number, sigma_m the white measurement noise) and the check
//                reads the whitened mean square Q against F(n, nu)'s upper
//                quantile at z = noise_runs_z (nu = sum (R - 1) n (1 - phi) /
//                (1 + phi): the band is estimated from R replicates; never
//                below noise_variance_ratio) and
//                its runs z >= -noise_runs_z, as the model is or with its
//                calibrated force level refitted (the scale alone: the
//                calibrated parameters set the level only within their
//                uncertainty). A candidate is then supported only if its
//                fit also takes more out of the whitened residual than
//                fitting k parameters takes out of such noise: Delta SS =
//                |L^-1 r_before|^2 - |L^-1 r_after|^2 >= k F_upper(k, nu)
//                at z = noise_runs_z (else it is fitted to one packing);
//   unexplained  otherwise: structure remains that no candidate removes; the
//                report describes it (runs, dominant wavelength and share,
//                correlations, peak windows, load scaling) and names the best
//                candidate with how much it removed.
#pragma once

#include <cstddef>
#include <functional>
#include <limits>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "study/analysis/residual_analysis.hpp"
#include "study/calibration/effects.hpp"

namespace shearlab {

struct LoopTest {
    std::string name;
    SignalCurve measured;
    SignalCurve model;               // the calibrated simulated mean curve
    std::vector<double> model_sd_N;  // on model.x_m, or empty
    // the seed replicates whose mean is `model` (each on model.x_m), or
    // empty: with two or more, the noise check takes the seed noise as
    // correlated along x (see the header comment)
    std::vector<std::vector<double>> model_replicates_N;
    ApparatusContext context;
};

struct SelectionOptions {
    double grid_step_m = 0.0;  // 0: the measured points' mean spacing
    bool force_scale = true;
    double scale_lower = 0.8, scale_upper = 1.25;
    std::size_t starts = 3;
    int max_evaluations = 300;  // per start
    std::size_t pair_candidates = 3;
    double bic_threshold = 10.0;
    double min_error_reduction = 0.3;
    double min_structure_removed = 0.75;
    double noise_runs_z = 3.0;
    double noise_variance_ratio = 2.0;
    double ambiguity_margin = 6.0;
    double peak_cutoff_m = 0.2e-3;  // low-pass before reading peaks
    // Leave one test out (3 tests or more): an apparatus candidate must
    // predict each left-out test, its parameters fitted on the others, better
    // than the model as it is (and than the force scale alone, or its better
    // member, where those apply).
    bool cross_validation = true;
    // With 2 tests or more (and force_scale on): a candidate must explain
    // the residual at least as well, in BIC, as an own force level for every
    // test (the measured specimens' independent packings), else its evidence
    // is the specimens' level scatter.
    bool level_per_test = true;
    // ... or, nested, the effect with a level of its own for every test must
    // beat those levels alone by bic_threshold (an apparatus candidate that
    // carries the force scale): evidence for the effect beyond the
    // specimens' levels
    bool level_per_test_nested = true;
    // `shearlab explain`: an effect is not named while an estimate of the
    // calibration sits on a bound of its search (withhold_effect)
    bool withhold_at_calibration_bound = true;
    // An effect is supported only when the residual after it passes the
    // noise check of `none` (white, or through the whitener): what it leaves
    // must be noise, else the decision is `unexplained`.
    bool require_noise_after = true;
    ResidualOptions residual;
};

// What the DEM side returns for a dem candidate: the effect's fitted values
// (with the calibrated parameters refitted alongside) and the model curves
// re-simulated at them, one per test in order.
struct DemRefitResult {
    bool ok = false;
    std::string error;
    std::vector<double> values, stderrs;  // one per effect parameter
    std::vector<SignalCurve> model;
    std::vector<std::vector<double>> model_sd_N;  // per test, or empty
    std::size_t runs = 0;
};
using DemRefit = std::function<DemRefitResult(const EffectDefinition& effect)>;

struct ErrorSummary {
    double nrmse = 0.0;           // pooled: sqrt(mean_t NRMSE_t^2)
    double peak_error_rel = 0.0;  // pooled: rms over tests
    std::vector<std::string> names;
    std::vector<double> test_nrmse, test_peak_error_rel;  // signed: F_peak,model / F_peak,meas - 1
};

struct FittedParameter {
    std::string name;  // effect.parameter, or force_scale
    std::string unit;
    double value = 0.0;
    double stderr_value = 0.0;  // inf when the data do not determine it
    bool at_bound = false;
    // the catalogue's bounds of an effect's parameter (NaN for the force scale)
    double lower = std::numeric_limits<double>::quiet_NaN();
    double upper = std::numeric_limits<double>::quiet_NaN();
    // value -+ 2 standard errors inside [lower, upper]: the sizes of the
    // effect the data cannot tell from its fit (the whole bounds when the
    // error is not finite); NaN without bounds
    [[nodiscard]] double range_low() const;
    [[nodiscard]] double range_high() const;
};

struct CandidateResult {
    std::string name;  // the effect, or "a+b"
    std::vector<std::string> effects;
    std::string site;  // apparatus | dem
    bool fitted = false;
    std::string note;
    std::vector<FittedParameter> parameters;
    std::size_t k = 0;  // parameters added to the model
    double misfit = 0.0;
    double bic = 0.0, delta_bic = 0.0;
    double delta_bic_vs_scale = std::numeric_limits<double>::quiet_NaN();  // NaN: no force scale in it
    double error_reduction = 0.0, structure_removed = 0.0;
    bool supported = false;
    // with correlated seed noise: what the fit takes out of the whitened
    // residual, and the bound k F(k, nu) it must pass (NaN otherwise)
    double whitened_delta_ss = std::numeric_limits<double>::quiet_NaN();
    double whitened_threshold = std::numeric_limits<double>::quiet_NaN();
    bool noise_consistent_after = false;
    bool adequate = true;  // the residual after it passes the noise check (require_noise_after)
    bool fails_only_adequacy = false;  // supported but for that check
    std::string noise_check_after;     // that check's statistics when it fails
    bool beats_scale = true;  // no force scale in it, or Delta BIC vs the scale alone >= the threshold
    // with 2 tests or more: BIC(level per test) - BIC(this), and whether it
    // is >= 0 (the candidate explains the residual at least as well as an
    // own level for every test, what independent specimens give)
    double delta_bic_vs_levels = std::numeric_limits<double>::quiet_NaN();
    // when that is < 0: BIC(level per test) - BIC(this effect with a level of
    // its own for every test), the nested test (NaN when not made: a force
    // factor, a dem candidate, or the first test passed)
    double delta_bic_beyond_levels = std::numeric_limits<double>::quiet_NaN();
    bool beats_levels = true;
    // leave-one-test-out: the mean over the tests of the left-out test's
    // NRMSE^2 with the parameters fitted on the others (NaN below 3 tests,
    // for a dem candidate, or with cross_validation off); cv_passes: below
    // the references above
    double cv_misfit = std::numeric_limits<double>::quiet_NaN();
    bool cv_passes = true;
    ErrorSummary error_after;
    double n_eff_after = 0.0, runs_z_after = 0.0;
    std::size_t evaluations = 0, dem_runs = 0;
    double wall_time_s = 0.0;
};

// One test on its common grid: the measured force, the model as calibrated
// and the model with the decided effect (the same as before unless the
// decision is `effect`), N.
struct LoopCurves {
    std::string name;
    std::vector<double> x_m, measured_N, before_N, after_N;
    // the vertical displacement on the same grid, m: all three, or none when
    // the record or the model has no vertical channel
    std::vector<double> measured_v_m, before_v_m, after_v_m;
};

// The noise check of the residual before any effect, when the seed noise is
// taken as correlated (replicates given); model "white" otherwise.
struct NoiseCheck {
    std::string model = "white";  // white | correlated
    double phi = 0.0;             // n-weighted mean of the tests' lag-1 coefficients
    double q = std::numeric_limits<double>::quiet_NaN();       // whitened mean square (1 under no effect)
    double q_bound = std::numeric_limits<double>::quiet_NaN();  // F(n, band_dof) upper quantile, >= the white ratio
    double band_dof = 0.0;  // sum over tests of (R - 1) n (1 - phi) / (1 + phi)
    double runs_z = std::numeric_limits<double>::quiet_NaN();  // runs test of the whitened residual
    bool consistent = false;
    // the same after the force scale alone (the calibrated level refitted),
    // when the residual as it is fails; after_scale: that one passed
    double q_scaled = std::numeric_limits<double>::quiet_NaN(), runs_z_scaled = std::numeric_limits<double>::quiet_NaN();
    bool after_scale = false;
    std::vector<double> per_test_phi, per_test_measurement_sd_N;
};

struct SelectionReport {
    std::string decision;  // effect | none | unexplained
    std::optional<std::string> effect;
    std::vector<FittedParameter> effect_parameters;
    ErrorSummary error_before, error_after;
    std::vector<CandidateResult> candidates;
    std::optional<CandidateResult> force_scale_reference;  // the force scale alone (with force_scale on)
    // a force scale of its own for every test (2 tests or more, force_scale on)
    std::optional<CandidateResult> level_per_test_reference;
    PooledResidualStats residual_before, residual_after;
    double n_eff_criterion = 0.0;
    double misfit_before = 0.0, misfit_noise = 0.0;
    // the model as it is predicts every test as it is: its leave-one-test-out
    // misfit is misfit_before (NaN when cross-validation does not apply)
    double cv_misfit_before = std::numeric_limits<double>::quiet_NaN();
    bool noise_consistent_before = false;
    NoiseCheck noise_check;
    std::vector<std::string> structure;  // what remains, in words
    std::vector<LoopCurves> curves;      // per test
    std::string reason;
    // an effect the evidence supported but that was not named
    // (withhold_effect): its name and why
    std::optional<std::string> withheld_effect;
    std::string withheld_reason;
    SelectionOptions options;
};

// The upper z-quantile of F(n1, n2) (z = 3: 0.99865), from the F
// distribution function (the regularized incomplete beta); +inf for n2 <= 0.
[[nodiscard]] double f_quantile_upper(double n1, double n2, double z);

// std::invalid_argument for no test or no candidate, a curve that is not
// finite and increasing in x, a seed band of the wrong length, a common range
// of fewer than 8 grid points, or a measured force that does not vary.
[[nodiscard]] SelectionReport select_effect(const std::vector<LoopTest>& tests,
                                            const std::vector<const EffectDefinition*>& candidates,
                                            const SelectionOptions& opt = {}, const DemRefit& dem = {});

// Turns a decision `effect` into `unexplained` without naming it: the effect
// goes to withheld_effect with `why`, and the error, residual and curves
// after are those before. Nothing happens to another decision.
void withhold_effect(SelectionReport& r, const std::string& why);

// report.json: decision, effect (name or null), effect_parameters {name:
// {value, stderr, unit}}, error_before / error_after {nrmse, peak_error_rel,
// tests: [{name, nrmse, peak_error_rel}]}, candidates (each with its
// criterion and error after), residual_structure {before, after,
// description}, criterion (its definition, n_e and thresholds), reason.
[[nodiscard]] nlohmann::json to_json(const SelectionReport& r);
// Writes to_json(r) to path (via a temporary file renamed into place).
void write_selection_report(const SelectionReport& r, const std::string& path);

}  // namespace shearlab
