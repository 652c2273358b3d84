// Honest uncertainty, counted: 20 calibrations of the analytic simulator
// (tests/unit/synthetic_curves.hpp), each against its own measured curve
// (its own noise seed) and with its own design and evaluation seeds. The
// 90 % intervals must hold the nominal truth in 80-95 % of calibrations in
// the long run; with 20 of them, a true 90 % coverage gives 15 or more with
// probability 0.99 (binomial), so fewer than 15 of 20 fails. The inert
// parameter must be reported as not identified in at least 19 of 20: its
// likelihood comes from a local linear model fitted to noisy evaluations,
// which can lend a direction the data do not constrain a spurious slope now
// and then (a fresh build of this test gave 19/20, an earlier one 20/20).
// Every estimate within the 2 % of the issue. About 0.5 s per calibration.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>

#include "../unit/synthetic_curves.hpp"

namespace shearlab {
namespace {

using namespace analytic_sim;

TEST(CalibrationCoverage, TwentySyntheticCalibrations) {
    constexpr int n = 20;
    int in_a = 0, in_b = 0, inert_flagged = 0;
    double worst_a = 0.0, worst_b = 0.0;
    for (int s = 0; s < n; ++s) {
        const MeasuredTest meas = measured_from(synthetic(k_a, k_b, 3.0, 1000 + 7 * static_cast<std::uint64_t>(s)));
        CalibrationOptions o = options();
        o.design_seed = 1 + static_cast<std::uint64_t>(s);
        o.first_seed = 100000 * (static_cast<std::uint64_t>(s) + 1);
        const CalibrationResult r = calibrate(parameters(), evaluator(meas, 3.0), o);
        const ParameterEstimate& a = r.parameters[0];
        const ParameterEstimate& b = r.parameters[1];
        in_a += a.lower <= k_a && k_a <= a.upper;
        in_b += b.lower <= k_b && k_b <= b.upper;
        inert_flagged += !r.parameters[2].unit.identified;
        worst_a = std::max(worst_a, std::abs(a.value / k_a - 1.0));
        worst_b = std::max(worst_b, std::abs(b.value / k_b - 1.0));
        EXPECT_LE(r.points_used, 40u);
    }
    std::printf("coverage of the 90 %% intervals: a %d/%d, b %d/%d; inert flagged %d/%d; worst error a %.2f %%, b %.2f %%\n",
                in_a, n, in_b, n, inert_flagged, n, 100.0 * worst_a, 100.0 * worst_b);
    EXPECT_GE(in_a, 15);
    EXPECT_GE(in_b, 15);
    EXPECT_GE(inert_flagged, n - 1);
    EXPECT_LT(worst_a, 0.02);
    EXPECT_LT(worst_b, 0.02);
}

// A packing moves a DEM curve as a whole. Here each seed scales its curve by
// 1 + 0.05 z on top of the 3 N per point, and so does the measured curve's
// own seed: its level is off the model's mean by about 5 % of a (20 N),
// which the per-point noise (an interval on a of about +-1 N) cannot cover.
// The replicates show that scatter, and the likelihood carries it as the
// parameter covariance of a packing (calibrator.hpp); the intervals must then
// hold the truth of a and of b in at least 15 of 20 calibrations, as above.
// Without that covariance a was covered 14 of 20 times: where the local model
// resolved a, its interval was +-4 N around a level 5 % off. An interval of a
// that is resolved (not flagged) must stay narrower than 0.4 of the bounds
// (160 N; +-67 N is the t-scaled 90 % interval of a 23 N sd), so that
// bounds-wide intervals cannot pass this. About 0.5 s per calibration.
TEST(CalibrationCoverage, PackingLikeLevelScatterIsInTheIntervals) {
    constexpr int n = 20;
    constexpr double level_sd = 0.05;
    int in_a = 0, in_b = 0, resolved_a = 0, in_resolved_a = 0;
    double widest_resolved_a = 0.0;
    for (int s = 0; s < n; ++s) {
        const MeasuredTest meas =
            measured_from(synthetic(k_a, k_b, 3.0, 2000 + 7 * static_cast<std::uint64_t>(s), level_sd));
        CalibrationOptions o = options();
        o.design_seed = 1 + static_cast<std::uint64_t>(s);
        o.first_seed = 100000 * (static_cast<std::uint64_t>(s) + 1);
        const CalibrationResult r = calibrate(parameters(), evaluator(meas, 3.0, level_sd), o);
        const ParameterEstimate& a = r.parameters[0];
        const ParameterEstimate& b = r.parameters[1];
        const bool ca = a.lower <= k_a && k_a <= a.upper;
        in_a += ca;
        in_b += b.lower <= k_b && k_b <= b.upper;
        if (a.unit.fraction <= 0.4) {
            ++resolved_a;
            in_resolved_a += ca;
            widest_resolved_a = std::max(widest_resolved_a, a.upper - a.lower);
        }
    }
    std::printf("level scatter 5 %%: coverage a %d/%d, b %d/%d; a resolved (interval <= 0.4 of the bounds) %d, "
                "covered %d of those, widest %.1f N\n",
                in_a, n, in_b, n, resolved_a, in_resolved_a, widest_resolved_a);
    EXPECT_GE(in_a, 15);
    EXPECT_GE(in_b, 15);
    EXPECT_GE(resolved_a, 5);
    EXPECT_GE(in_resolved_a, resolved_a - 1);
}

// A packing scatter of 30 % of the level (a tiny DEM sample's), 20 points:
// the local model's few nearest evaluations can read one packing's level as
// a slope and give a narrow interval around a wrong value. The surrogate's
// posterior is the check (calibrator.hpp). Over 20 calibrations (40
// intervals), with the check the intervals must hold the truth in at least
// 34 of 40 (85 %; a true 90 % gives 32 or more with probability 0.9) and at
// most 2 of the intervals called identified may miss the truth; without the
// check there must be more such misses than with it (it was 5 against 2,
// with 11 and 3 identified), so a check that does nothing fails here.
// About 0.2 s per calibration.
TEST(CalibrationCoverage, SurrogateCheckCatchesPackingScatterReadAsResolution) {
    constexpr int n = 20;
    constexpr double level_sd = 0.3;
    int covered[2] = {0, 0}, identified[2] = {0, 0}, wrong[2] = {0, 0};
    for (int check = 0; check < 2; ++check)
        for (int s = 0; s < n; ++s) {
            const MeasuredTest meas =
                measured_from(synthetic(k_a, k_b, 3.0, 3000 + 7 * static_cast<std::uint64_t>(s), level_sd));
            CalibrationOptions o = options();
            o.budget = 20;
            o.surrogate_check = check == 1;
            o.design_seed = 1 + static_cast<std::uint64_t>(s);
            o.first_seed = 100000 * (static_cast<std::uint64_t>(s) + 1);
            const CalibrationResult r = calibrate(parameters(), evaluator(meas, 3.0, level_sd), o);
            for (int k = 0; k < 2; ++k) {
                const ParameterEstimate& p = r.parameters[static_cast<std::size_t>(k)];
                const double truth = k == 0 ? k_a : k_b;
                const bool in = p.lower <= truth && truth <= p.upper;
                covered[check] += in;
                identified[check] += p.unit.identified;
                wrong[check] += p.unit.identified && !in;
            }
            EXPECT_EQ(r.surrogate_identified.size(), check == 1 ? 3u : 0u);
        }
    std::printf("level scatter 30 %%, 20 points: without the check covered %d/40, identified %d, of those missing "
                "the truth %d; with it %d/40, %d, %d\n",
                covered[0], identified[0], wrong[0], covered[1], identified[1], wrong[1]);
    EXPECT_GE(covered[1], 34);
    EXPECT_LE(wrong[1], 2);
    EXPECT_LT(wrong[1], wrong[0]);
}

}  // namespace
}  // namespace shearlab
