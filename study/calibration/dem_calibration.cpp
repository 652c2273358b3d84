#include "study/calibration/dem_calibration.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <limits>
#include <map>
#include <memory>
#include <set>
#include <stdexcept>

#include "study/analysis/curve_metrics.hpp"
#include "study/calibration/objective.hpp"
#include "study/calibration/strength_envelope.hpp"
#include "study/io/json_reader.hpp"
#include "study/io/output.hpp"
#include "study/protocol/direct_shear.hpp"
#include "study/protocol/packing.hpp"
#include "study/protocol/study_runner.hpp"

namespace shearlab {

namespace fs = std::filesystem;

namespace {

// A run's record or curve in a replayed calibration that cannot be read.
class DamagedRecord : public std::runtime_error {
public:
    using std::runtime_error::runtime_error;
};

using Clock = std::chrono::steady_clock;

// The simulated curve of a run (curves/<id>.csv), read by the measured-curve
// CSV reader: the same checks (every value finite, the displacement
// increasing) make a diverged or truncated run an error, not data.
SimulatedCurve read_study_curve(const fs::path& path) {
    CsvReadOptions o;
    o.columns.displacement = "shear_displacement_mm";
    o.columns.shear_force = "shear_force_N";
    o.columns.vertical_displacement = "vertical_displacement_mm";
    o.min_points = 2;
    MeasuredTest t = read_measured_csv(path.string(), o);
    return {std::move(t.displacement_m), std::move(t.shear_force_N), std::move(t.vertical_displacement_m)};
}


// One run of the batch: which request, which test.
struct RunRef {
    std::size_t request = 0;
    std::size_t test = 0;
    std::string id;
};

// A batch of (parameter point, seed) x tests as a study with an explicit case
// list, run by the study runner in `dir`; returns the curve of every run, or
// the error of the runs that failed.
struct BatchOutcome {
    std::vector<std::vector<SimulatedCurve>> curves;  // [request][test index in `tests`]
    std::vector<std::string> error;                   // per request, "" = ok
    bool interrupted = false;
};

BatchOutcome run_evaluations(const CalibrationDefinition& d, const std::vector<EvaluationRequest>& reqs,
                       const std::vector<std::size_t>& tests, const fs::path& dir, const DemCalibrationOptions& o) {
    // The batch as a study with an explicit case list (read back by the
    // runner's collect step from study.json, so resuming needs the same runs).
    nlohmann::json doc = {{"description", "calibration batch of " + d.file},
                          {"base", d.base_doc},
                          {"design", "list"},
                          {"parameters", nlohmann::json::array()},
                          {"cases", nlohmann::json::array()}};
    if (d.source.contains("metrics")) doc["metrics"] = d.source["metrics"];
    for (const auto& p : d.parameters)
        doc["parameters"].push_back({{"name", p.name}, {"paths", p.paths}, {"unit", p.unit}});
    std::vector<RunRef> refs;
    for (std::size_t r = 0; r < reqs.size(); ++r) {
        // the packing seed: the calibrator chose it (CalibrationOptions::seed_pool)
        const std::uint64_t seed = reqs[r].seed;
        for (std::size_t t : tests) {
            char id[96];
            std::snprintf(id, sizeof id, "e%04zu_a%d_%s", reqs[r].index, reqs[r].attempt, d.tests[t].name.c_str());
            const nlohmann::json run = calibration_case_doc(d, reqs[r].values, d.tests[t], seed);
            doc["cases"].push_back({{"id", id},
                                    {"values", reqs[r].values},
                                    {"seed", seed},
                                    {"set",
                                     {{"protocol.normal_load", run["protocol"]["normal_load"]},
                                      {"protocol.max_displacement", run["protocol"]["max_displacement"]}}}});
            if (d.tests[t].solid_fraction)
                doc["cases"].back()["set"]["sample.preparation.target_solid_fraction"] = *d.tests[t].solid_fraction;
            if (d.tests[t].specimen_height_m) doc["cases"].back()["set"]["sample.height"] = run["sample"]["height"];
            refs.push_back({r, t, id});
        }
    }
    const Study s = read_study(doc, (dir / "study.json").string(), ".");
    BatchExecution how = o.run;
    how.wait_for_all = true;  // a share needs every run of the batch to compute the next points
    how.read_only = !o.write_results;  // a replay reads the finished runs and writes nothing there
    BatchReport rep;
    try {
        rep = run_batch(s, dir.string(), how);
    } catch (const StudyDirectoryMismatch& e) {
        throw StudyDirectoryMismatch(
            d.file + ": " + o.out_dir + " holds a calibration made from another definition (" + e.what() +
            "): its tests, parameters, bounds, seeds, objective, budget or base case differ, or another version of "
            "shearlab made it; " +
            (o.write_results ? "resume only with the definition that made it, or choose another --out"
                             : "run the calibration again with shearlab calibrate, or name another --from"));
    }
    BatchOutcome out;
    out.interrupted = rep.interrupted;
    out.curves.assign(reqs.size(), std::vector<SimulatedCurve>(d.tests.size()));
    out.error.assign(reqs.size(), "");
    std::size_t other_revision = 0;  // a replay's runs made by another shear revision
    for (const RunRef& ref : refs) {
        const fs::path rec = dir / "cases" / (ref.id + ".json");
        std::ifstream in(rec);
        nlohmann::json j;
        try {
            if (!in) throw std::runtime_error("no result (the batch was interrupted)");
            try {
                j = nlohmann::json::parse(in);
                if (!record_of_this_revision(j)) ++other_revision;
                if (j.value("status", "") == "ok")
                    out.curves[ref.request][ref.test] = read_study_curve(dir / "curves" / (ref.id + ".csv"));
            } catch (const std::exception& e) {
                // a record or curve that cannot be read is damage, not a failed run:
                // a replay must not take it for one (a run would be retried)
                if (!o.write_results)
                    throw DamagedRecord(d.file + ": " + rec.string() + " (or its curve) cannot be read (" +
                                             e.what() + "): the calibration there is damaged; run it again with "
                                             "shearlab calibrate, or name another --from");
                throw;
            }
            if (j.value("status", "") != "ok") throw std::runtime_error(j.value("error", std::string("failed")));
        } catch (const DamagedRecord&) {
            throw;
        } catch (const std::exception& e) {
            if (out.error[ref.request].empty())
                out.error[ref.request] = "test " + d.tests[ref.test].name + ": " + e.what();
        }
    }
    // read as they are; a refit the replay makes now is of this revision
    if (!o.write_results && other_revision > 0 && !how.quiet)
        std::fprintf(stderr,
                     "warning: %s: %zu of its %zu runs were made by another shear revision than this shearlab's "
                     "(%d): they are read as they are, and a DEM refit made now is of this revision\n",
                     dir.string().c_str(), other_revision, refs.size(), k_shear_revision);
    return out;
}

ObjectiveWeights weights_of(const CalibrationDefinition& d) {
    ObjectiveWeights w;
    w.peak_force = d.weight_peak_force;
    w.displacement_at_peak = d.weight_displacement_at_peak;
    w.dilation = d.weight_dilation;
    return w;
}

std::string csv_number(double x) {
    std::string s;
    append_number(s, x);
    return s;
}

double peak_of(const std::vector<double>& x, const std::vector<double>& f, const MetricOptions& m) {
    const std::vector<double> empty;
    const std::vector<double> zero(x.size(), 0.0);
    return curve_metrics(x, f, zero, empty, m).peak_force_N;
}


// The calibrator's evaluations as batches of shear tests: batch k is a study
// in DIR/runs/batch_<k>; every fitted test of a point, its pooled misfit.
struct CalibrationInterrupted {};

BatchEvaluator batch_evaluator(const CalibrationDefinition& d, const std::vector<std::size_t>& fitted,
                               const fs::path& dir, const DemCalibrationOptions& o, bool& interrupted) {
    auto batch_no = std::make_shared<std::size_t>(0);
    std::vector<MeasuredTest> fitted_measured;
    for (std::size_t t : fitted) fitted_measured.push_back(d.tests[t].measured);
    const ObjectiveWeights w = weights_of(d);
    return [&d, fitted, fitted_measured, w, dir, &o, &interrupted, batch_no](const std::vector<EvaluationRequest>& reqs) {
        // A stop (SIGINT/SIGTERM) ends the calibration here: the runs of an
        // interrupted batch are not failures to retry or penalise, and no
        // further batch (with its packings) is started.
        if (interrupted || study_stop_requested()) throw CalibrationInterrupted();
        char name[32];
        std::snprintf(name, sizeof name, "batch_%03zu", (*batch_no)++);
        const BatchOutcome b = run_evaluations(d, reqs, fitted, dir / "runs" / name, o);
        if (b.interrupted || study_stop_requested()) {
            interrupted = true;
            throw CalibrationInterrupted();
        }
        std::vector<EvaluationResult> res(reqs.size());
        for (std::size_t r = 0; r < reqs.size(); ++r) {
            if (!b.error[r].empty()) {
                res[r].error = b.error[r];
                continue;
            }
            std::vector<SimulatedCurve> sims;
            for (std::size_t t : fitted) sims.push_back(b.curves[r][t]);
            try {
                const PooledMisfit pm = pooled_misfit(fitted_measured, sims, w, d.metrics);
                res[r].ok = std::isfinite(pm.misfit);
                res[r].misfit = pm.misfit;
                res[r].residual = pm.residual;
                if (!res[r].ok) res[r].error = "non-finite misfit";
            } catch (const std::exception& e) {
                res[r].error = e.what();
            }
        }
        return res;
    };
}

CalibrationOptions calibrator_options(const CalibrationDefinition& d, const DemCalibrationOptions& o) {
    CalibrationOptions co;
    co.prior = o.prior;
    co.budget = d.budget;
    co.initial_points = d.initial_points;
    co.batch_size = std::max<std::size_t>(d.batch, 1);
    co.replicates = d.replicates;
    co.stop_ei = d.stop_expected_improvement;
    co.stop_patience = d.stop_patience;
    co.first_seed = d.first_seed;
    co.seed_pool = d.seed_pool;
    co.refine_steps = k_calibration_refine_steps;
    return co;
}

// The best point once more, every test (the held-out ones predicted), one
// run per replicate seed, in DIR/runs/best: the simulated mean and its band.
BatchOutcome replicate_best(const CalibrationDefinition& d, const CalibrationResult& cr, std::size_t nrep,
                            const fs::path& dir, const DemCalibrationOptions& o) {
    std::vector<EvaluationRequest> final_reqs;
    for (std::size_t k = 0; k < nrep; ++k) {
        EvaluationRequest q;
        q.index = 9000 + k;
        q.values = cr.best_values;
        q.seed = d.first_seed + 1'000'000 + k;  // seeds no evaluation used
        q.attempt = 2;                          // (outside the pool)
        final_reqs.push_back(q);
    }
    std::vector<std::size_t> all(d.tests.size());
    for (std::size_t t = 0; t < all.size(); ++t) all[t] = t;
    BatchOutcome fin = run_evaluations(d, final_reqs, all, dir / "runs" / "best", o);
    if (fin.interrupted) return fin;
    // A replicate run that failed is run once more with another seed (in
    // DIR/runs/best_retry), the tests that failed only; what fails again
    // stays failed, and the report says how many replicates each test has.
    std::vector<EvaluationRequest> again;
    std::vector<std::size_t> again_of;  // the replicate each retry stands for
    std::vector<std::size_t> failed_tests;
    for (std::size_t k = 0; k < nrep; ++k) {
        bool any = false;
        for (std::size_t t = 0; t < d.tests.size(); ++t)
            if (fin.curves[k][t].displacement_m.empty()) {
                any = true;
                if (std::find(failed_tests.begin(), failed_tests.end(), t) == failed_tests.end())
                    failed_tests.push_back(t);
            }
        if (!any) continue;
        EvaluationRequest q = final_reqs[k];
        q.seed = d.first_seed + 2'000'000 + k;
        q.attempt = 3;  // the retry of a replicate (its own case ids)
        again.push_back(q);
        again_of.push_back(k);
    }
    if (again.empty()) return fin;
    std::sort(failed_tests.begin(), failed_tests.end());
    const BatchOutcome re = run_evaluations(d, again, failed_tests, dir / "runs" / "best_retry", o);
    if (re.interrupted) {
        fin.interrupted = true;
        return fin;
    }
    for (std::size_t a = 0; a < again.size(); ++a) {
        const std::size_t k = again_of[a];
        for (std::size_t t : failed_tests)
            if (fin.curves[k][t].displacement_m.empty() && !re.curves[a][t].displacement_m.empty())
                fin.curves[k][t] = re.curves[a][t];
        bool complete = true;
        for (std::size_t t = 0; t < d.tests.size(); ++t) complete = complete && !fin.curves[k][t].displacement_m.empty();
        fin.error[k] = complete ? "" : (re.error[a].empty() ? fin.error[k] : re.error[a]);
    }
    return fin;
}

// What the best point's replicates give on every test: calibration.json's
// "tests", fit.csv's rows, the curves for the loop, and the peak stresses of
// the strength envelope (measured and one set per replicate).
struct BestPointReport {
    nlohmann::json tests = nlohmann::json::array();
    std::string fit_csv;
    std::vector<BestPointCurve> curves;
    std::vector<double> sigma, tau_measured;
    std::vector<std::vector<double>> tau_simulated_sets;
};

BestPointReport best_point_report(const CalibrationDefinition& d, const BatchOutcome& fin, std::size_t nrep) {
    const ObjectiveWeights w = weights_of(d);
    BestPointReport out;
    out.fit_csv = "test,held_out,shear_displacement_mm,measured_shear_force_N,simulated_mean_shear_force_N,"
                  "simulated_min_shear_force_N,simulated_max_shear_force_N,simulated_sd_shear_force_N,replicates\n";
    out.tau_simulated_sets.resize(nrep);
    for (std::size_t t = 0; t < d.tests.size(); ++t) {
        const CalibrationTestSpec& ts = d.tests[t];
        const MeasuredTest& m = ts.measured;
        std::vector<TestMisfit> tm;
        std::vector<std::size_t> ok_reps;
        for (std::size_t k = 0; k < nrep; ++k) {
            if (!fin.error[k].empty() && fin.curves[k][t].displacement_m.empty()) continue;
            try {
                tm.push_back(curve_misfit(m, fin.curves[k][t], w, d.metrics));
                ok_reps.push_back(k);
            } catch (const std::exception&) {
            }
        }
        nlohmann::json j = {{"name", ts.name}, {"file", ts.file}, {"held_out", ts.held_out},
                            {"normal_load_N", ts.normal_load}, {"replicates", ok_reps.size()},
                            {"file_notes", ts.measured.notes}};
        nlohmann::json prep = nlohmann::json::array();
        for (const PreparationStep& st : ts.measured.preparation) prep.push_back({{"step", st.name}, {"detail", st.detail}});
        j["preparation"] = prep;
        if (ts.specimen_height_m) {
            j["specimen_height_m"] = *ts.specimen_height_m;
            j["specimen_height_from"] = ts.specimen_height_from_file ? "file" : "calibration";
        }
        if (ts.solid_fraction) {
            j["target_solid_fraction"] = *ts.solid_fraction;
            j["solid_fraction_from"] = ts.solid_fraction_from_file ? "file" : "calibration";
        }
        if (tm.empty()) {
            j["error"] = "no replicate at the best point finished";
            out.tests.push_back(j);
            continue;
        }
        double nrmse = 0, pe = 0, xe = 0, de = 0;
        std::size_t nd = 0;
        for (const TestMisfit& x : tm) {
            nrmse += x.nrmse;
            pe += x.peak_force_error;
            xe += x.displacement_at_peak_error;
            if (x.dilation_error) {
                de += *x.dilation_error;
                ++nd;
            }
        }
        const double n = static_cast<double>(tm.size());
        j["nrmse"] = nrmse / n;
        j["peak_force_error_rel"] = pe / n;
        j["displacement_at_peak_error_rel"] = xe / n;
        j["dilation_error_rel"] = nd ? nlohmann::json(de / static_cast<double>(nd)) : nlohmann::json(nullptr);
        out.tests.push_back(j);
        // fit.csv on the measured points inside every replicate's range
        BestPointCurve bc;
        bc.test = ts.name;
        bc.held_out = ts.held_out;
        bc.replicates = ok_reps.size();
        bool vertical = true;
        for (std::size_t k : ok_reps) vertical = vertical && !fin.curves[k][t].vertical_displacement_m.empty();
        for (std::size_t i = 0; i < m.size(); ++i) {
            const double x = m.displacement_m[i];
            bool inside = true;
            for (std::size_t k : ok_reps) {
                const SimulatedCurve& s = fin.curves[k][t];
                inside = inside && x >= s.displacement_m.front() && x <= s.displacement_m.back();
            }
            if (!inside) continue;
            double sum = 0, sum_v = 0, lo = std::numeric_limits<double>::infinity(), hi = -lo;
            std::vector<double> fs;
            for (std::size_t k : ok_reps) {
                const SimulatedCurve& s = fin.curves[k][t];
                const double f = interpolate_linear(s.displacement_m, s.shear_force_N, x);
                if (vertical) sum_v += interpolate_linear(s.displacement_m, s.vertical_displacement_m, x);
                sum += f;
                lo = std::min(lo, f);
                hi = std::max(hi, f);
                fs.push_back(f);
            }
            const double cnt = static_cast<double>(fs.size());
            const double mean = sum / cnt;
            double ss = 0.0;
            for (double f : fs) ss += (f - mean) * (f - mean);
            const double sd = fs.size() > 1 ? std::sqrt(ss / (cnt - 1.0)) : 0.0;
            bc.x_m.push_back(x);
            bc.mean_force_N.push_back(mean);
            bc.sd_force_N.push_back(sd);
            bc.replicate_force_N.resize(fs.size());
            for (std::size_t r = 0; r < fs.size(); ++r) bc.replicate_force_N[r].push_back(fs[r]);
            if (vertical) bc.mean_vertical_m.push_back(sum_v / cnt);
            out.fit_csv += ts.name + "," + (ts.held_out ? "1" : "0") + "," + csv_number(x * 1e3) + "," +
                       csv_number(m.shear_force_N[i]) + "," + csv_number(mean) + "," + csv_number(lo) + "," +
                       csv_number(hi) + "," + csv_number(sd) + "," + std::to_string(fs.size()) + "\n";
        }
        out.curves.push_back(std::move(bc));
        // peaks for the strength envelope (stresses on the initial area)
        if (m.specimen_width_m) {
            const double a0 = shear_plane_area(m.box_shape, *m.specimen_width_m, 0.0);
            out.sigma.push_back(ts.normal_load / a0);
            out.tau_measured.push_back(peak_of(m.displacement_m, m.shear_force_N, d.metrics) / a0);
            for (std::size_t k = 0; k < nrep; ++k) {
                const bool ok = std::find(ok_reps.begin(), ok_reps.end(), k) != ok_reps.end();
                out.tau_simulated_sets[k].push_back(ok ? peak_of(fin.curves[k][t].displacement_m, fin.curves[k][t].shear_force_N,
                                                       d.metrics) / a0
                                             : std::numeric_limits<double>::quiet_NaN());
            }
        }
    }

    return out;
}

// c and phi from the measured peaks and from each replicate's simulated ones.
nlohmann::json envelope_json(const BestPointReport& b) {
    try {
        const StrengthEnvelope me = strength_envelope(b.sigma, b.tau_measured);
        nlohmann::json env = {{"measured",
                               {{"cohesion_Pa", me.fit.cohesion_Pa},
                                {"cohesion_interval_90_Pa", {me.cohesion_lower_Pa, me.cohesion_upper_Pa}},
                                {"friction_angle_deg", me.fit.friction_angle_deg},
                                {"friction_angle_interval_90_deg",
                                 {me.friction_angle_lower_deg, me.friction_angle_upper_deg}}}}};
        std::vector<std::vector<double>> sets;
        for (const auto& s : b.tau_simulated_sets)
            if (std::all_of(s.begin(), s.end(), [](double v) { return std::isfinite(v); })) sets.push_back(s);
        if (sets.size() >= 2) {
            const StrengthEnvelope se = strength_envelope_from_sets(b.sigma, sets);
            env["simulated"] = {{"cohesion_Pa", se.fit.cohesion_Pa},
                                {"cohesion_interval_90_Pa", {se.cohesion_lower_Pa, se.cohesion_upper_Pa}},
                                {"friction_angle_deg", se.fit.friction_angle_deg},
                                {"friction_angle_interval_90_deg",
                                 {se.friction_angle_lower_deg, se.friction_angle_upper_deg}},
                                {"seed_sets", sets.size()}};
        }
        return env;
    } catch (const std::exception& e) {
        return {{"error", e.what()}};
    }
}

// history.csv: every evaluation with its packing seed, values and misfit.
std::string history_csv(const std::vector<CalibrationParameter>& params,
                        const CalibrationResult& cr) {
    std::string hist = "index,kind,round,packing_seed,attempts,status";
    for (const auto& p : params) {
        hist += ',';
        hist += p.name;
        if (p.unit != "-") {
            hist += '_';
            hist += p.unit;
        }
    }
    hist += ",misfit\n";
    for (const Evaluation& e : cr.history) {
        hist += std::to_string(e.index) + "," + e.kind + "," + std::to_string(e.round) + "," + std::to_string(e.seed) +
                "," + std::to_string(e.attempts) + "," + (e.ok ? "ok" : "failed");
        for (double v : e.values) {
            hist += ',';
            append_number(hist, v);
        }
        hist += ',';
        if (e.ok) append_number(hist, e.misfit);
        hist += '\n';
    }
    return hist;
}

nlohmann::json parameters_json(const std::vector<CalibrationParameter>& params, const CalibrationResult& cr) {
    nlohmann::json pj = nlohmann::json::array();
    for (std::size_t i = 0; i < cr.parameters.size(); ++i) {
        const ParameterEstimate& p = cr.parameters[i];
        // the estimate itself on a bound of the search (at_lower_bound and
        // at_upper_bound say whether the 90 % interval reaches one)
        const char* bound = estimate_at_bound(p.value, params[i].lower, params[i].upper);
        const nlohmann::json on_bound = bound ? nlohmann::json(bound) : nlohmann::json(nullptr);
        pj.push_back({{"name", p.name},
                      {"estimate_at_bound", on_bound},
                      {"unit", params[i].unit},
                      {"value", p.value},
                      {"posterior_median", p.median},
                      {"interval_90", {p.lower, p.upper}},
                      {"identified", p.unit.identified},
                      {"identified_by_surrogate",
                       i < cr.surrogate_identified.size() ? nlohmann::json(bool(cr.surrogate_identified[i]))
                                                          : nlohmann::json(nullptr)},
                      {"at_lower_bound", p.unit.at_lower_bound},
                      {"at_upper_bound", p.unit.at_upper_bound},
                      {"bounds", {params[i].lower, params[i].upper}}});
    }
    return pj;
}

}  // namespace

std::vector<CalibrationParameter> calibration_parameters(const CalibrationDefinition& d) {
    std::vector<CalibrationParameter> ps;
    for (const auto& p : d.parameters) {
        CalibrationParameter c;
        c.name = p.name;
        c.lower = p.lower;
        c.upper = p.upper;
        c.scale = p.log_scale ? ParameterScale::log : ParameterScale::linear;
        c.unit = p.unit;
        ps.push_back(c);
    }
    return ps;
}

// What decides a calibration's runs: the definition (its description and its
// files' paths aside), the base case as "set" leaves it, each test's record as
// prepared, and the search's revision. Written to DIR/definition.json when a calibration starts.
nlohmann::json calibration_identity(const CalibrationDefinition& d) {
    // as read, not as written: a default spelt out, "path" for "paths", a
    // value moved from "set" into the base case are the same calibration
    nlohmann::json params = nlohmann::json::array();
    for (const CalibrationParameterSpec& p : d.parameters)
        params.push_back({{"name", p.name},
                          {"paths", p.paths},
                          {"min", p.lower},
                          {"max", p.upper},
                          {"log", p.log_scale},
                          {"unit", p.unit}});
    nlohmann::json tests = nlohmann::json::array();
    const auto opt = [](const std::optional<double>& v) { return v ? nlohmann::json(*v) : nlohmann::json(); };
    for (const CalibrationTestSpec& t : d.tests)
        tests.push_back({{"name", t.name},
                         {"held_out", t.held_out},
                         {"normal_load_N", t.normal_load},
                         {"solid_fraction", opt(t.solid_fraction)},
                         {"specimen_height_m", opt(t.specimen_height_m)},
                         {"record", json_hash({t.measured.displacement_m, t.measured.shear_force_N,
                                               t.measured.vertical_displacement_m})}});
    return {{"format", 2},
            {"calibrator_revision", k_calibrator_revision},
            {"base_case", d.base_doc},
            {"parameters", params},
            {"tests", tests},
            {"objective",
             {{"peak_force", d.weight_peak_force},
              {"displacement_at_peak", d.weight_displacement_at_peak},
              {"dilation", d.weight_dilation}}},
            {"metrics", d.source.value("metrics", nlohmann::json())},
            {"seeds", {{"first", d.first_seed}, {"pool", d.seed_pool}}},
            {"budget",
             {{"points", d.budget}, {"initial_points", d.initial_points}, {"batch", d.batch},
              {"replicates", d.replicates}}},
            {"stop", {{"expected_improvement", d.stop_expected_improvement}, {"patience", d.stop_patience}}}};
}

namespace {

// The parts of two identities that differ, in words ("" when none does).
std::string identity_differences(const nlohmann::json& old, const nlohmann::json& now) {
    std::string out;
    const auto add = [&](const std::string& what) { out += (out.empty() ? "" : ", ") + what; };
    for (const std::string& k : differing_keys(old, now)) {
        if (k == "calibrator_revision") {
            add("the search's revision (" + old.value(k, nlohmann::json(0)).dump() + " there, " + now[k].dump() +
                " in this shearlab)");
        } else if (k == "base_case") {
            add("the base case");
        } else if (k == "tests") {
            // a test whose record alone differs is named; any other change is /tests
            const nlohmann::json ot = old.value("tests", nlohmann::json::array());
            const nlohmann::json& nt = now["tests"];
            bool tests_other = !ot.is_array() || ot.size() != nt.size();
            for (std::size_t i = 0; ot.is_array() && i < nt.size() && i < ot.size(); ++i)
                for (const std::string& d : differing_keys(ot[i], nt[i]))
                    if (d == "record" && ot[i].value("name", "") == nt[i]["name"])
                        add("the record of test " + nt[i]["name"].get<std::string>());
                    else
                        tests_other = true;
            if (tests_other) add("/tests");
        } else if (k != "format") {
            add("/" + k);
        }
    }
    if (out.empty() && old != now) add("the folder's definition.json");
    return out;
}

}  // namespace

DemCalibrationReport run_dem_calibration(const CalibrationDefinition& d, const DemCalibrationOptions& o) {
    if (o.out_dir.empty()) throw std::invalid_argument("a calibration needs an output directory");
    const auto t0 = Clock::now();
    const fs::path dir(o.out_dir);
    {
        // the same calibration, or none yet: checked before any run
        const nlohmann::json id = calibration_identity(d);
        nlohmann::json old;
        if (std::ifstream in(dir / "definition.json"); in) {
            try {
                old = nlohmann::json::parse(in);
            } catch (const std::exception& e) {
                throw StudyDirectoryMismatch(d.file + ": " + (dir / "definition.json").string() +
                                             " cannot be read (" + e.what() + "): not a calibration folder this "
                                             "shearlab can continue; choose another --out");
            }
            if (old != id)
                throw StudyDirectoryMismatch(
                    d.file + ": " + o.out_dir + " holds a calibration made from another definition or version (" +
                    "it differs in " + identity_differences(old, id) + "); " +
                    (o.write_results ? "resume only with the definition that made it, or choose another --out"
                                     : "run the calibration again with shearlab calibrate, or name another --from"));
        } else if (o.write_results && !fs::exists(dir / "runs")) {
            // a new folder; one made before definition.json existed gets it
            // when the calibration has matched its runs and finished (below)
            fs::create_directories(dir);
            write_text_atomic((dir / "definition.json").string(), id.dump(1) + "\n");
        }
    }
    if (o.write_results) fs::create_directories(dir / "runs");
    const std::vector<CalibrationParameter> params = calibration_parameters(d);
    std::vector<std::size_t> fitted;
    for (std::size_t t = 0; t < d.tests.size(); ++t)
        if (!d.tests[t].held_out) fitted.push_back(t);

    DemCalibrationReport report;
    try {
        report.result = calibrate(params, batch_evaluator(d, fitted, dir, o, report.interrupted), calibrator_options(d, o));
    } catch (const CalibrationInterrupted&) {
        report.interrupted = true;  // finished runs are kept; nothing is written that looks like a result
        return report;
    }
    const CalibrationResult& cr = report.result;
    const std::size_t nrep = std::max<std::size_t>(d.replicates, 1);
    const BatchOutcome fin = replicate_best(d, cr, nrep, dir, o);
    if (fin.interrupted || study_stop_requested()) {
        report.interrupted = true;
        return report;
    }
    BestPointReport best = best_point_report(d, fin, nrep);
    report.best_curves = std::move(best.curves);

    nlohmann::json out;
    out["calibration"] = d.file;
    out["description"] = d.description;
    out["parameters"] = parameters_json(params, cr);
    std::vector<std::vector<double>> corr;
    for (Eigen::Index r = 0; r < cr.correlation.rows(); ++r) {
        corr.emplace_back();
        for (Eigen::Index c = 0; c < cr.correlation.cols(); ++c) corr.back().push_back(cr.correlation(r, c));
    }
    out["correlation"] = corr;
    out["uncertainty_method"] = cr.uncertainty_method;
    out["uncertainty_mixed_with_surrogate"] = cr.mixed_with_surrogate;
    out["uncertainty_mixed_with_wide_cloud"] = cr.mixed_with_wide_cloud;
    out["noise"] = {{"seed_noise_sd_log_misfit", cr.seed_noise_sd_log},
                    {"surrogate_noise_sd_log_misfit", cr.gp_noise_sd_log},
                    {"sigma2", cr.sigma2},
                    {"sigma2_sim", cr.sigma2_sim},
                    {"n_eff", cr.n_eff},
                    {"posterior_ess", cr.posterior_ess}};
    out["predicted_misfit"] = cr.predicted_misfit;
    out["tests"] = best.tests;
    if (best.sigma.size() >= 2) out["strength_envelope"] = envelope_json(best);
    out["points_used"] = cr.points_used;
    out["failed"] = cr.failed;
    out["rounds"] = cr.rounds;
    out["stop_reason"] = cr.stop_reason;
    out["dem_runs"] = (cr.points_used)*fitted.size() + nrep * d.tests.size();
    report.wall_time_s = std::chrono::duration<double>(Clock::now() - t0).count();
    out["wall_time_s"] = report.wall_time_s;
    out["shearlab_version"] = SHEARLAB_VERSION;
    if (!o.write_results) return report;
    write_text_atomic((dir / "calibration.json").string(), out.dump(2) + "\n");
    if (!fs::exists(dir / "definition.json"))
        write_text_atomic((dir / "definition.json").string(), calibration_identity(d).dump(1) + "\n");
    write_text_atomic((dir / "fit.csv").string(), best.fit_csv);
    write_text_atomic((dir / "history.csv").string(), history_csv(params, cr));
    return report;
}

}  // namespace shearlab
