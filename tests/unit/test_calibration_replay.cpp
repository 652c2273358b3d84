// A DEM calibration replayed: the 22 evaluations (misfit and normalised
// residual vector over three tests) of one synthetic calibration on the
// Enschede-size sample (about 1,125 spheres grown to a solid fraction of 0.62,
// loads 300, 600 and 1000 N, true friction 0.4 and shear modulus 1.5e8 Pa,
// the "measured" specimens on packings the fit never uses; written by
// scripts/calibration_identifiability.py, data/replays/README.md). The
// evaluator answers each request with the stored evaluation nearest to it
// (the search asks for the same points on the build that wrote them, so the
// replay is then exact; a build that rounds differently may be sent
// elsewhere, and is then answered from the nearest stored runs).
//
// The search ends with its last points within 0.04 of the cube in friction,
// where one packing moves the curves about as much as the friction does.
// The narrow local model read 3.6 times the sensitivity to friction that the
// runs show and gave an interval 0.58-0.61, which misses the truth, 0.4.
// The wide cloud's check (calibrator.hpp) must mix in its posterior there,
// and the reported intervals must then hold the true friction, the true
// modulus and the estimate.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <fstream>
#include <limits>
#include <sstream>
#include <string>
#include <vector>

#include "study/calibration/calibrator.hpp"

namespace shearlab {
namespace {

struct StoredEvaluation {
    std::size_t index = 0;
    std::vector<double> values;
    double misfit = 0.0;
    std::vector<double> residual;
};

std::vector<StoredEvaluation> read_replay(const std::string& path, std::size_t d) {
    std::ifstream in(path);
    std::vector<StoredEvaluation> out;
    std::string line;
    while (std::getline(in, line)) {
        std::stringstream ss(line);
        std::string cell;
        std::vector<std::string> cells;
        while (std::getline(ss, cell, ',')) cells.push_back(cell);
        if (cells.size() < 5 + d) continue;
        StoredEvaluation e;
        e.index = std::stoul(cells[0]);
        for (std::size_t k = 0; k < d; ++k) e.values.push_back(std::stod(cells[4 + k]));
        e.misfit = std::stod(cells[4 + d]);
        for (std::size_t k = 5 + d; k < cells.size(); ++k) e.residual.push_back(std::stod(cells[k]));
        out.push_back(std::move(e));
    }
    return out;
}

CalibrationResult replay(const std::vector<CalibrationParameter>& params, const std::vector<StoredEvaluation>& runs,
                         bool wide_check, std::size_t& inexact) {
    CalibrationOptions o;  // as the DEM calibration ran: calibrator_options of its definition
    o.budget = 22;
    o.batch_size = 2;
    o.replicates = 3;
    o.stop_ei = 0.01;
    o.stop_patience = 2;
    o.first_seed = 1;
    o.wide_cloud_check = wide_check;
    const BatchEvaluator ev = [&](const std::vector<EvaluationRequest>& reqs) {
        std::vector<EvaluationResult> out;
        for (const EvaluationRequest& r : reqs) {
            const std::vector<double> u = to_unit(params, r.values);
            const StoredEvaluation* best = nullptr;
            double bd = std::numeric_limits<double>::infinity();
            for (const StoredEvaluation& s : runs) {
                const std::vector<double> v = to_unit(params, s.values);
                double dist = 0.0;
                for (std::size_t k = 0; k < u.size(); ++k) dist += (u[k] - v[k]) * (u[k] - v[k]);
                dist += s.index == r.index ? 0.0 : 1e-12;  // the request's own row among equals
                if (dist < bd) {
                    bd = dist;
                    best = &s;
                }
            }
            inexact += !(best->index == r.index && bd < 1e-18);
            EvaluationResult e;
            e.ok = true;
            e.misfit = best->misfit;
            e.residual = best->residual;
            out.push_back(std::move(e));
        }
        return out;
    };
    return calibrate(params, ev, o);
}

TEST(CalibrationReplay, WideCloudCheckHoldsTheTruthOfADemCalibration) {
    const std::vector<CalibrationParameter> params = {
        {"friction", 0.2, 1.0, ParameterScale::linear, "-"},
        {"shear_modulus", 5e7, 6e8, ParameterScale::log, "Pa"}};
    const std::vector<StoredEvaluation> runs =
        read_replay(std::string(SHEARLAB_DATA_DIR) + "/replays/enschede_identifiability_trial0.csv", 2);
    ASSERT_EQ(runs.size(), 22u);
    for (const StoredEvaluation& s : runs) ASSERT_EQ(s.residual.size(), 303u);
    constexpr double mu_true = 0.4, g_true = 1.5e8;

    std::size_t inexact_narrow = 0, inexact_wide = 0;
    const CalibrationResult narrow = replay(params, runs, false, inexact_narrow);
    const CalibrationResult wide = replay(params, runs, true, inexact_wide);
    std::printf("replay (%zu and %zu requests answered by a neighbour): narrow friction %.3f [%.3f, %.3f]; with the "
                "wide check [%.3f, %.3f], modulus [%.3g, %.3g] Pa, mixed %d\n",
                inexact_narrow, inexact_wide, narrow.parameters[0].value, narrow.parameters[0].lower,
                narrow.parameters[0].upper, wide.parameters[0].lower, wide.parameters[0].upper,
                wide.parameters[1].lower, wide.parameters[1].upper, wide.mixed_with_wide_cloud ? 1 : 0);
    // The failure the check is for: a narrow interval beside the truth. It is
    // asserted when the search asked for the stored points exactly (this
    // machine's build wrote them); a build whose rounding sends the search
    // elsewhere answers from the nearest stored runs, and the narrow
    // interval may then fall anywhere.
    if (inexact_narrow == 0 && inexact_wide == 0) {
        EXPECT_FALSE(narrow.parameters[0].lower <= mu_true && mu_true <= narrow.parameters[0].upper);
        EXPECT_FALSE(narrow.mixed_with_wide_cloud);
        EXPECT_TRUE(wide.mixed_with_wide_cloud);
    }
    // With the check: the truth and the estimate inside, for both parameters.
    for (int k = 0; k < 2; ++k) {
        const ParameterEstimate& p = wide.parameters[static_cast<std::size_t>(k)];
        const double truth = k == 0 ? mu_true : g_true;
        EXPECT_LE(p.lower, truth) << p.name;
        EXPECT_GE(p.upper, truth) << p.name;
        EXPECT_LE(p.lower, p.value) << p.name;
        EXPECT_GE(p.upper, p.value) << p.name;
    }
}

}  // namespace
}  // namespace shearlab
