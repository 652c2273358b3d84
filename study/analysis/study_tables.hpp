// The tables of a study, made from its finished cases (study_runner.cpp):
// results.csv, sensitivity.csv and fits.json in the output directory.
//
// Which cases inform what:
//   one_at_a_time  the sensitivity and fits of a parameter use the cases of
//                  its own sweep (the others held at the base values);
//   grid           every case; a parameter's levels are compared with the
//                  other parameters averaged over (main effects);
//   latin_hypercube every case; the effect of a parameter is the linear
//                  trend over its range (slope t-test instead of the ANOVA),
//                  the seed scatter from the repetitions of each point.
// The sensitivity criterion (study/analysis/sensitivity.hpp): significant when the
// ANOVA (or slope) p-value is below the study's alpha and the change exceeds
// twice the seed-to-seed scatter. Each row also carries the minimum detectable
// effect of its design (the seeds per level, the pooled seed sd, alpha, power
// 0.8), absolute and in % of the grand mean; empty for Latin-hypercube rows.
#pragma once

#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "study/io/study_definition.hpp"

namespace shearlab {

// results[i]: the result record of s.cases[i] (null when not finished).
void write_study_tables(const Study& s, const std::vector<nlohmann::json>& results, const std::string& dir);

}  // namespace shearlab
