// The calibration loop on an analytic noisy "simulator" (no DEM): a family of
// peaked curves F(x; a, b) = a (x / b) exp(1 - x / b) (peak a at x = b) with
// Gaussian noise per evaluation seed, fitted to a "measured" curve made at
// known (a, b) with a seed the fit never uses. Also the misfit, the effective
// number of observations, retries, the stop rule, and c and phi from peaks.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <numbers>
#include <random>
#include <vector>

#include "study/calibration/calibrator.hpp"
#include "study/calibration/objective.hpp"
#include "study/analysis/sensitivity.hpp"
#include "study/calibration/strength_envelope.hpp"
#include "synthetic_curves.hpp"

namespace shearlab {
namespace {

using namespace analytic_sim;

// Both fitted parameters (a, b) identified, their 90 % intervals holding the
// least-squares fit to the measured curve.
void expect_intervals_hold_the_best_fit(const CalibrationResult& r, const MeasuredTest& meas) {
    const Eigen::Vector2d best = least_squares_fit(meas);
    for (int i = 0; i < 2; ++i) {
        const ParameterEstimate& p = r.parameters[static_cast<std::size_t>(i)];
        EXPECT_TRUE(p.unit.identified) << p.name;
        EXPECT_LE(p.lower, best(i)) << p.name << " [" << p.lower << ", " << p.upper << "]";
        EXPECT_GE(p.upper, best(i)) << p.name << " [" << p.lower << ", " << p.upper << "]";
    }
}

TEST(CalibrationLoop, RecoversSyntheticParametersAndFlagsTheInertOne) {
    // 3 N of noise per point on the measured curve and on every evaluation.
    const MeasuredTest meas = measured_from(synthetic(k_a, k_b, 3.0, 987654321));
    const CalibrationResult r = calibrate(parameters(), evaluator(meas, 3.0), options());
    EXPECT_LE(r.points_used, 40u);
    EXPECT_EQ(r.failed, 0u);
    ASSERT_EQ(r.parameters.size(), 3u);
    // The 2 % of the issue; least squares on 161 points with 3 N of scatter
    // pins a to 0.1 % and b to 0.1 % (1 sd), and 20 calibrations (the slow
    // test CalibrationCoverage) stayed within 0.25 % and 0.4 %.
    EXPECT_NEAR(r.parameters[0].value / k_a, 1.0, 0.02) << r.parameters[0].value;
    EXPECT_NEAR(r.parameters[1].value / k_b, 1.0, 0.02) << r.parameters[1].value;
    // The interval estimates the (a, b) that fit this measured curve best: it
    // must hold them. Whether it holds the nominal truth is a 90 % event for
    // one curve (this one's best fit lies 1.6 sd from it); the slow test
    // CalibrationCoverage counts it over 20 curves.
    expect_intervals_hold_the_best_fit(r, meas);
    for (int i = 0; i < 2; ++i) {
        const ParameterEstimate& p = r.parameters[static_cast<std::size_t>(i)];
        // Not wider than 3 % of the value: 90 % of the least-squares spread is +-0.2 %.
        EXPECT_LT(p.upper - p.lower, 0.03 * p.value) << p.name;
    }
    // The inert parameter: a flat posterior spans 0.9 of its bounds.
    EXPECT_FALSE(r.parameters[2].unit.identified) << r.parameters[2].unit.fraction;
    EXPECT_GT(r.parameters[2].unit.fraction, 0.8);
    EXPECT_EQ(r.replicate_misfits.size(), 3u);
    // White noise: nearly every residual is an independent observation.
    EXPECT_GT(r.n_eff, 0.5 * static_cast<double>(k_n));
    // sigma^2: the measured curve's own scatter (3 N / range ~400 N)^2 = 5.6e-5
    // plus a third of the replicates' (the mean of 3), 7.5e-5 in all, within
    // a factor 1.5 from 161 points.
    EXPECT_GT(r.sigma2, 7.5e-5 / 1.5);
    EXPECT_LT(r.sigma2, 7.5e-5 * 1.5);
    // The replicates' between-seed variance: (3 N / 400 N)^2 = 5.6e-5.
    EXPECT_NEAR(r.sigma2_sim, 5.6e-5, 0.2 * 5.6e-5);
    // a and b trade off (a later peak with a lower force fits alike): negative.
    EXPECT_LT(r.correlation(0, 1), 0.0);
}

TEST(CalibrationLoop, PriorEvaluationsJoinTheSurrogateAndAreNeverRunAgain) {
    // A first calibration's finished evaluations given to a second one (the
    // loop's refit starts so): they lead the history as "prior" rows, cost
    // none of its budget, are never sent to the evaluator, and the second
    // calibration, with only 15 runs of its own, recovers (a, b) as the
    // first did with 40 (2 %, as above). Without the priors the same 15 runs
    // (a design of 4) end 30 % and 16 % off.
    const MeasuredTest meas = measured_from(synthetic(k_a, k_b, 3.0, 987654321));
    const CalibrationResult first = calibrate(parameters(), evaluator(meas, 3.0), options());
    CalibrationOptions o = options();
    o.budget = 15;
    o.design_seed = 5;  // another design than the first's
    o.first_seed = 500;
    ASSERT_EQ(first.residuals.size(), first.history.size());
    for (std::size_t k = 0; k < first.history.size(); ++k) {
        const Evaluation& e = first.history[k];
        if (e.ok) o.prior.push_back({e.unit, e.misfit, e.seed, e.attempts, first.residuals[k]});
    }
    const std::size_t P = o.prior.size();
    ASSERT_GT(P, 30u);
    std::size_t requested = 0;
    const BatchEvaluator inner = evaluator(meas, 3.0);
    const BatchEvaluator counting = [&](const std::vector<EvaluationRequest>& reqs) {
        for (const EvaluationRequest& q : reqs) EXPECT_GE(q.index, P) << "a prior evaluation was run again";
        requested += reqs.size();
        return inner(reqs);
    };
    const CalibrationResult r = calibrate(parameters(), counting, o);
    ASSERT_GE(r.history.size(), P);
    for (std::size_t i = 0; i < P; ++i) {
        EXPECT_EQ(r.history[i].kind, "prior");
        EXPECT_TRUE(r.history[i].ok);
        EXPECT_EQ(r.history[i].misfit, o.prior[i].misfit);
    }
    EXPECT_EQ(r.points_used, requested);
    EXPECT_LE(r.points_used, 15u);
    EXPECT_EQ(r.history.size(), P + requested);
    EXPECT_NEAR(r.parameters[0].value / k_a, 1.0, 0.02) << r.parameters[0].value;
    EXPECT_NEAR(r.parameters[1].value / k_b, 1.0, 0.02) << r.parameters[1].value;
    // with the priors' residual vectors the local model sees them too: both
    // parameters identified, their intervals holding the least-squares fit
    // (as the first calibration's do, above), the inert one not identified
    expect_intervals_hold_the_best_fit(r, meas);
    EXPECT_FALSE(r.parameters[2].unit.identified);
    // a prior point outside the bounds, or with a misfit that is not a number: refused
    CalibrationOptions bad = options();
    bad.prior = {{{0.5, 1.5, 0.5}, 0.1, 1, 1, {}}};
    EXPECT_THROW((void)calibrate(parameters(), inner, bad), std::invalid_argument);
    bad.prior = {{{0.5, 0.5, 0.5}, std::nan(""), 1, 1, {}}};
    EXPECT_THROW((void)calibrate(parameters(), inner, bad), std::invalid_argument);
    bad.prior = {{{0.5, 0.5}, 0.1, 1, 1, {}}};
    EXPECT_THROW((void)calibrate(parameters(), inner, bad), std::invalid_argument);
}

TEST(CalibrationLoop, SameOptionsSameHistory) {
    const MeasuredTest meas = measured_from(synthetic(k_a, k_b, 3.0, 987654321));
    CalibrationOptions o = options();
    o.budget = 20;
    const CalibrationResult a = calibrate(parameters(), evaluator(meas, 3.0), o);
    const CalibrationResult b = calibrate(parameters(), evaluator(meas, 3.0), o);
    ASSERT_EQ(a.history.size(), b.history.size());
    for (std::size_t i = 0; i < a.history.size(); ++i) {
        EXPECT_EQ(a.history[i].unit, b.history[i].unit);
        EXPECT_EQ(a.history[i].seed, b.history[i].seed);
    }
}

TEST(CalibrationLoop, FailedRunIsRetriedOnceThenPenalised) {
    const MeasuredTest meas = measured_from(synthetic(k_a, k_b, 3.0, 987654321));
    const BatchEvaluator good = evaluator(meas, 3.0);
    std::vector<EvaluationRequest> seen;
    const BatchEvaluator flaky = [&](const std::vector<EvaluationRequest>& reqs) {
        std::vector<EvaluationResult> out = good(reqs);
        for (std::size_t i = 0; i < reqs.size(); ++i) {
            seen.push_back(reqs[i]);
            // Evaluation 3 always diverges; evaluation 5 only with its first seed.
            if (reqs[i].index == 3 || (reqs[i].index == 5 && reqs[i].attempt == 1)) out[i] = {false, 0.0, {}, 0.0, "diverged"};
        }
        return out;
    };
    CalibrationOptions o = options();
    o.budget = 24;
    const CalibrationResult r = calibrate(parameters(), flaky, o);
    EXPECT_EQ(r.failed, 1u);
    EXPECT_FALSE(r.history[3].ok);
    EXPECT_EQ(r.history[3].attempts, 2);
    EXPECT_EQ(r.history[3].error, "diverged");
    EXPECT_TRUE(r.history[5].ok);
    EXPECT_EQ(r.history[5].attempts, 2);
    EXPECT_EQ(r.history[5].seed, o.first_seed + 5 + o.retry_seed_offset);
    EXPECT_EQ(r.points_used, seen.size());  // the two retries are points of the budget
    EXPECT_LE(r.points_used, o.budget);
    EXPECT_EQ(r.parameters.size(), 3u);  // it went on to the end
}

// With a pool of packings a point is never run twice on one packing: the
// replicates at the estimate (which is the last refinement point) and a
// search that returns to a point take the pool's other packings, then
// packings of their own. Taking packing k mod n whatever the point repeats
// runs to the last digit (2 of 10 with a pool of 2).
TEST(CalibrationLoop, APointIsNeverRunTwiceOnOnePacking) {
    const MeasuredTest meas = measured_from(synthetic(k_a, k_b, 3.0, 987654321));
    const BatchEvaluator good = evaluator(meas, 3.0);
    for (const std::uint64_t pool : {2u, 3u}) {
        CalibrationOptions o = options();
        o.seed_pool = pool;
        o.replicates = 3;
        const CalibrationResult r = calibrate(parameters(), good, o);
        std::size_t at_estimate = 0;
        for (std::size_t i = 0; i < r.history.size(); ++i) {
            const Evaluation& a = r.history[i];
            EXPECT_TRUE(a.seed < o.first_seed + pool || a.seed >= o.first_seed + pool + i) << i;
            if (a.unit == r.best_unit) ++at_estimate;
            for (std::size_t j = 0; j < i; ++j)
                EXPECT_FALSE(r.history[j].unit == a.unit && r.history[j].seed == a.seed)
                    << "evaluations " << j << " and " << i << " are one run (seed " << a.seed << ")";
        }
        EXPECT_GE(at_estimate, o.replicates);
        // and the first evaluations follow the pool as before
        for (std::size_t i = 0; i < pool; ++i) EXPECT_EQ(r.history[i].seed, o.first_seed + i);
    }
}

TEST(CalibrationLoop, EveryRunFailingIsAnError) {
    const BatchEvaluator broken = [](const std::vector<EvaluationRequest>& reqs) {
        return std::vector<EvaluationResult>(reqs.size(), EvaluationResult{false, 0.0, {}, 0.0, "no particles"});
    };
    try {
        (void)calibrate(parameters(), broken, options());
        FAIL() << "a calibration with no successful run returned";
    } catch (const std::runtime_error& e) {
        EXPECT_NE(std::string(e.what()).find("all 12 evaluations failed (the first: no particles)"), std::string::npos)
            << e.what();
    }
}

// A deterministic bowl in one parameter, its bottom at x = 0.37 (misfit
// 0.01 there), with no residual vectors.
BatchEvaluator bowl_at_037() {
    return [](const std::vector<EvaluationRequest>& reqs) {
        std::vector<EvaluationResult> out;
        for (const EvaluationRequest& r : reqs) out.push_back({true, 0.01 + std::pow(r.values[0] - 0.37, 2), {}, 10.0, ""});
        return out;
    };
}

TEST(CalibrationLoop, StopsWhenNothingIsLeftToGain) {
    // A deterministic bowl in one parameter: the surrogate pins it down long
    // before 60 points and the expected improvement falls below the threshold.
    const std::vector<CalibrationParameter> ps = {{"x", 0.0, 1.0, ParameterScale::linear, "-"}};
    const BatchEvaluator bowl = bowl_at_037();
    CalibrationOptions o;
    o.budget = 60;
    o.replicates = 0;
    const CalibrationResult r = calibrate(ps, bowl, o);
    EXPECT_LT(r.points_used, 60u);
    EXPECT_NE(r.stop_reason.find("expected improvement"), std::string::npos) << r.stop_reason;
    EXPECT_NEAR(r.best_values[0], 0.37, 0.01);
}

// The stop reason says what ended the search and what was left: a budget of
// 11 with 4 design points, a batch of 2, 3 refinement steps and 3 replicates
// has no room for an acquisition round; the bowl's evaluations carry no
// residual vectors, so there is no local model to refine on.
TEST(CalibrationLoop, TheStopReasonSaysWhatWasLeft) {
    const std::vector<CalibrationParameter> ps = {{"x", 0.0, 1.0, ParameterScale::linear, "-"}};
    const BatchEvaluator bowl = bowl_at_037();
    CalibrationOptions o;
    o.budget = 11;
    o.batch_size = 2;
    o.replicates = 3;
    ASSERT_EQ(o.refine_steps, 3u);
    const CalibrationResult r = calibrate(ps, bowl, o);
    EXPECT_EQ(r.rounds, 0u);
    EXPECT_EQ(r.points_used, 7u);
    EXPECT_NE(r.stop_reason.find("budget spent: another round of 2 acquisition(s) would leave no room in the 11 "
                                 "points for 3 refinement step(s) and 3 replicate(s)"),
              std::string::npos) << r.stop_reason;
    EXPECT_NE(r.stop_reason.find("the refinement stopped after 0 of 3 step(s)"), std::string::npos) << r.stop_reason;
    EXPECT_NE(r.stop_reason.find("; 4 of the 11 points unused"), std::string::npos) << r.stop_reason;
}

TEST(CalibrationLoop, BudgetTooSmallIsRefused) {
    CalibrationOptions o;
    o.budget = 10;  // 4 d = 12 initial points for 3 parameters
    const BatchEvaluator never = [](const std::vector<EvaluationRequest>&) -> std::vector<EvaluationResult> {
        ADD_FAILURE() << "evaluated";
        return {};
    };
    EXPECT_THROW((void)calibrate(parameters(), never, o), std::invalid_argument);
}

TEST(EffectiveObservations, WhiteConstantAndCorrelated) {
    std::mt19937_64 g(3);
    std::vector<double> white(20000), ar(20000), flat(500, 0.2);
    double prev = 0.0;
    for (std::size_t i = 0; i < white.size(); ++i) {
        white[i] = gauss(g);
        prev = 0.9 * prev + std::sqrt(1.0 - 0.81) * gauss(g);
        ar[i] = prev;
    }
    // White: tau ~ 1 (the first negative autocorrelation comes within a few lags).
    EXPECT_GT(effective_observations(white), 0.8 * 20000.0);
    // AR(1), phi = 0.9: tau = (1 + phi) / (1 - phi) = 19; the truncated sum
    // estimates it within 25 % at n = 20000.
    EXPECT_NEAR(effective_observations(ar), 20000.0 / 19.0, 0.25 * 20000.0 / 19.0);
    // An offset is one observation, however many points carry it.
    EXPECT_NEAR(effective_observations(flat), 1.0, 0.5);
}

TEST(Objective, NrmseOverTheCommonRange) {
    const SimulatedCurve c = synthetic(k_a, k_b, 0.0, 1);
    const MeasuredTest m = measured_from(c);
    SimulatedCurve s = c;
    // The simulated curve stops at 3 mm (of 4) and reads 0.1 of the force range high.
    s.displacement_m.resize(121);
    s.shear_force_N.resize(121);
    const double range = k_a;  // F runs from 0 to the peak a
    for (double& f : s.shear_force_N) f += 0.1 * range;
    const TestMisfit t = curve_misfit(m, s, ObjectiveWeights{}, metrics());
    EXPECT_EQ(t.points, 121u);
    EXPECT_NEAR(t.nrmse, 0.1, 1e-6);
    EXPECT_NEAR(t.misfit, 0.01, 1e-7);
    EXPECT_NEAR(t.range_hi_m, 3e-3, 1e-12);
    // Peak 10 % of the range higher: relative peak error 0.1 a / a.
    EXPECT_NEAR(t.peak_force_error, 0.1, 2e-3);
    ObjectiveWeights w;
    w.peak_force = 1.0;
    EXPECT_NEAR(curve_misfit(m, s, w, metrics()).misfit, 0.01 + t.peak_force_error * t.peak_force_error, 1e-9);
    // A run that stopped at 1 mm covers a quarter of the record: refused.
    s.displacement_m.resize(41);
    s.shear_force_N.resize(41);
    EXPECT_THROW((void)curve_misfit(m, s, ObjectiveWeights{}, metrics()), std::runtime_error);
}

// tau = 10 kPa + sigma tan 30 deg + (1, -1, -1, 1) kPa at sigma = 50..200 kPa.
// The perturbation is orthogonal to (1, sigma): c = 10 kPa and phi = 30 deg
// exactly; SSR = 4 kPa^2, s^2 = 2, Sxx = 12500 kPa^2:
//   se(c) = sqrt(2 (1/4 + 125^2 / 12500)) = sqrt(3) kPa
//   se(phi) = sqrt(2 / 12500) cos^2(30 deg) rad = 0.54355 deg
// and t_{0.95, 2} = 2.9200.
TEST(StrengthEnvelope, HandNumbers) {
    const std::vector<double> sigma = {50e3, 100e3, 150e3, 200e3};
    const double t30 = std::tan(30.0 * std::numbers::pi / 180.0);
    const std::vector<double> e = {1e3, -1e3, -1e3, 1e3};
    std::vector<double> tau;
    for (std::size_t i = 0; i < 4; ++i) tau.push_back(10e3 + sigma[i] * t30 + e[i]);
    const StrengthEnvelope s = strength_envelope(sigma, tau);
    EXPECT_NEAR(s.fit.cohesion_Pa, 10e3, 1e-6);
    EXPECT_NEAR(s.fit.friction_angle_deg, 30.0, 1e-9);
    EXPECT_NEAR(s.cohesion_upper_Pa - 10e3, 2.92 * std::sqrt(3.0) * 1e3, 0.1);
    EXPECT_NEAR(s.friction_angle_upper_deg - 30.0, 2.92 * 0.54355, 1e-3);
    EXPECT_NEAR(30.0 - s.friction_angle_lower_deg, 2.92 * 0.54355, 1e-3);
    const StrengthEnvelope simulated = strength_envelope({50e3, 100e3, 150e3, 200e3},
                                                         {12e3 + 50e3 * t30, 12e3 + 100e3 * t30, 12e3 + 150e3 * t30,
                                                          12e3 + 200e3 * t30});
    const EnvelopeComparison c = compare_envelopes(s, simulated);
    EXPECT_NEAR(c.cohesion_error_Pa, 2e3, 1e-6);
    EXPECT_NEAR(c.cohesion_relative_error, 0.2, 1e-9);
    EXPECT_NEAR(c.friction_angle_error_deg, 0.0, 1e-9);
}

TEST(StrengthEnvelope, StudentQuantiles) {
    // closed forms: t_{p,1} = tan(pi (p - 1/2)) (Cauchy), t_{p,2} = (2p - 1) sqrt(2 / (4 p (1 - p)))
    EXPECT_NEAR(student_t_95(1), std::tan(std::numbers::pi * 0.45), 1e-9);
    EXPECT_NEAR(student_t_95(2), 0.9 * std::sqrt(2.0 / (4.0 * 0.95 * 0.05)), 1e-10);
    EXPECT_NEAR(student_t_quantile(0.999, 1.0), std::tan(std::numbers::pi * 0.499), 1e-7);
    EXPECT_NEAR(student_t_quantile(0.05, 2.0), -student_t_95(2), 1e-12);
    // tables (4 decimals): t_{0.95, 10} = 1.8125, 11: 1.7959, 20: 1.7247, 30: 1.6973, 120: 1.6577
    EXPECT_NEAR(student_t_95(10), 1.8125, 5e-5);
    EXPECT_NEAR(student_t_95(11), 1.7959, 5e-5);
    EXPECT_NEAR(student_t_95(20), 1.7247, 5e-5);
    EXPECT_NEAR(student_t_95(30), 1.6973, 5e-5);
    EXPECT_NEAR(student_t_95(120), 1.6577, 5e-5);
    // many degrees of freedom: the normal quantile
    EXPECT_NEAR(student_t_quantile(0.95, 1e8), normal_quantile(0.95), 1e-6);
    EXPECT_THROW((void)student_t_quantile(0.95, 0.0), std::invalid_argument);
    EXPECT_THROW((void)student_t_95(0), std::invalid_argument);
}

TEST(StrengthEnvelope, FromSetsCarriesTheSpread) {
    // 101 sets with c = 5 + 0.1 j kPa (j = 0..100), phi = 32 deg: the 5-95 %
    // quantiles of c are 5.5 and 14.5 kPa (type-7 interpolation), phi has no spread.
    const std::vector<double> sigma = {50e3, 120e3, 200e3};
    const double t = std::tan(32.0 * std::numbers::pi / 180.0);
    std::vector<std::vector<double>> sets;
    for (int j = 0; j <= 100; ++j) {
        const double c = 5e3 + 100.0 * j;
        sets.push_back({c + sigma[0] * t, c + sigma[1] * t, c + sigma[2] * t});
    }
    const StrengthEnvelope s = strength_envelope_from_sets(sigma, sets);
    EXPECT_NEAR(s.fit.cohesion_Pa, 10e3, 1e-6);
    EXPECT_NEAR(s.cohesion_lower_Pa, 5.5e3, 1e-6);
    EXPECT_NEAR(s.cohesion_upper_Pa, 14.5e3, 1e-6);
    EXPECT_NEAR(s.friction_angle_lower_deg, 32.0, 1e-9);
    EXPECT_NEAR(s.friction_angle_upper_deg, 32.0, 1e-9);
}

}  // namespace
}  // namespace shearlab
