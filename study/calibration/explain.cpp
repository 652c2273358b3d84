#include "study/calibration/explain.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <limits>
#include <set>
#include <stdexcept>

#include "study/calibration/dem_calibration.hpp"
#include "study/io/json_reader.hpp"
#include "study/io/output.hpp"
#include "study/io/shear_case.hpp"
#include "study/protocol/study_runner.hpp"

namespace shearlab {

namespace fs = std::filesystem;

namespace {

using Clock = std::chrono::steady_clock;

// z of the central 90 % interval of a normal distribution: the calibration's
// 90 % interval half-width / k_z90 is the standard error it implies.
constexpr double k_z90 = 1.6448536269514722;

std::vector<const EffectDefinition*> read_effects(const JsonReader& root) {
    const JsonReader e = root.at("effects");
    std::vector<std::string> names;
    if (e.json().is_string()) {
        names.push_back(e.as_string());
    } else if (e.json().is_array()) {
        for (const JsonReader& x : e.elements(1)) names.push_back(x.as_string());
    } else {
        root.fail("effects", "expected \"all\" or an array of effect names, got " + describe_json(e.json()));
    }
    try {
        return select_effects(names);
    } catch (const std::invalid_argument& ex) {
        root.fail("effects", ex.what());
    }
    return {};
}

SelectionOptions read_selection(const JsonReader& root) {
    SelectionOptions o;
    if (!root.has("selection")) return o;
    const JsonReader s = root.at("selection");
    s.require_object();
    s.only_keys({"bic_threshold", "min_error_reduction", "min_structure_removed", "ambiguity_margin", "noise_runs_z",
                 "noise_variance_ratio", "force_scale", "scale_min", "scale_max", "starts", "pair_candidates",
                 "cross_validation", "level_per_test", "level_per_test_nested",
                 "withhold_at_calibration_bound", "require_noise_after"});
    o.bic_threshold = s.number_or("bic_threshold", o.bic_threshold, Range::non_negative(), "-");
    o.min_error_reduction = s.number_or("min_error_reduction", o.min_error_reduction, Range::closed(0, 1), "-");
    o.min_structure_removed = s.number_or("min_structure_removed", o.min_structure_removed, Range::closed(0, 1), "-");
    o.ambiguity_margin = s.number_or("ambiguity_margin", o.ambiguity_margin, Range::non_negative(), "-");
    o.noise_runs_z = s.number_or("noise_runs_z", o.noise_runs_z, Range::positive(), "-");
    o.noise_variance_ratio = s.number_or("noise_variance_ratio", o.noise_variance_ratio, Range::at_least(1.0), "-");
    o.force_scale = s.boolean_or("force_scale", o.force_scale);
    o.cross_validation = s.boolean_or("cross_validation", o.cross_validation);
    o.level_per_test = s.boolean_or("level_per_test", o.level_per_test);
    o.level_per_test_nested = s.boolean_or("level_per_test_nested", o.level_per_test_nested);
    o.withhold_at_calibration_bound = s.boolean_or("withhold_at_calibration_bound", o.withhold_at_calibration_bound);
    o.require_noise_after = s.boolean_or("require_noise_after", o.require_noise_after);
    o.scale_lower = s.number_or("scale_min", o.scale_lower, Range::open(0.0, 1.0), "-");
    o.scale_upper = s.number_or("scale_max", o.scale_upper, Range::at_least(1.0), "-");
    if (!(o.scale_upper > 1.0 || o.scale_lower < 1.0) && o.force_scale)
        s.fail("scale_max", "expected a range of the force scale around 1, got [" + format_number(o.scale_lower) +
                                ", " + format_number(o.scale_upper) + "]");
    o.starts = static_cast<std::size_t>(s.integer_or("starts", static_cast<std::int64_t>(o.starts), 1, 100));
    o.pair_candidates =
        static_cast<std::size_t>(s.integer_or("pair_candidates", static_cast<std::int64_t>(o.pair_candidates), 0, 50));
    return o;
}

// The automatic budget of a dem refit over `dims` parameters: the initial
// design (as the calibrator makes it), 4 acquisition points, the refinement
// steps and the replicates.
std::size_t auto_dem_points(std::size_t dims, std::size_t replicates) {
    return std::max<std::size_t>(4 * dims, dims + 3) + 4 + k_calibration_refine_steps + replicates;
}

// The calibration of a dem effect: the calibrated parameters and the
// effect's case keys fitted together. Empty `error`: ok; else why it is not
// refitted (the effect is already a calibrated parameter).
struct DemRefitDefinition {
    CalibrationDefinition d;
    std::string error;
};

DemRefitDefinition dem_refit_definition(const LoopDefinition& l, const EffectDefinition& e) {
    DemRefitDefinition r;
    r.d = l.calibration;
    std::set<std::string> calibrated;
    for (const CalibrationParameterSpec& p : r.d.parameters)
        for (const std::string& path : p.paths) calibrated.insert(path);
    for (std::size_t i = 0; i < e.parameters.size(); ++i) {
        const std::string& key = e.case_keys.at(i);
        if (calibrated.count(key)) {
            r.error = "its case key '" + key + "' is already a calibrated parameter: the model has this effect";
            return r;
        }
        CalibrationParameterSpec p;
        p.name = e.name + "_" + e.parameters[i].name;
        p.paths = {key};
        p.lower = e.parameters[i].lower;
        p.upper = e.parameters[i].upper;
        p.unit = e.parameters[i].unit;
        r.d.parameters.push_back(p);
    }
    r.d.replicates = l.dem_replicates;
    r.d.batch = l.dem_batch;
    r.d.initial_points = 0;
    r.d.budget = l.dem_points ? l.dem_points : auto_dem_points(r.d.parameters.size(), r.d.replicates);
    return r;
}

// The calibration's finished evaluations as points of a refit's space: the
// calibration's parameters at their unit coordinates, the effect's at the
// value the base case gives its key (the catalogue's neutral value when the
// case leaves the key out: the case default, see effects.hpp). None when that
// value lies outside the effect's bounds or the spaces do not line up.
std::vector<PriorEvaluation> refit_prior(const CalibrationDefinition& cal_def, const CalibrationResult& cal,
                                         const CalibrationDefinition& refit_def, const EffectDefinition& e) {
    std::vector<PriorEvaluation> out;
    const std::vector<CalibrationParameter> rp = calibration_parameters(refit_def);
    const std::size_t d0 = cal_def.parameters.size();
    if (rp.size() != d0 + e.parameters.size()) return out;
    std::vector<double> extra;
    for (std::size_t i = 0; i < e.parameters.size(); ++i) {
        double v = e.parameters[i].neutral;
        if (const nlohmann::json* j = find_case_value(cal_def.base_doc, e.case_keys.at(i))) {
            if (!j->is_number()) return out;
            v = j->get<double>();
        }
        const CalibrationParameter& q = rp[d0 + i];
        if (!(v >= q.lower && v <= q.upper)) return out;
        extra.push_back(q.to_unit(v));
    }
    for (std::size_t k = 0; k < cal.history.size(); ++k) {
        const Evaluation& ev = cal.history[k];
        if (!ev.ok || ev.unit.size() != d0) continue;
        PriorEvaluation p;
        if (k < cal.residuals.size()) p.residual = cal.residuals[k];
        p.unit = ev.unit;
        p.unit.insert(p.unit.end(), extra.begin(), extra.end());
        p.misfit = ev.misfit;
        p.seed = ev.seed;
        p.attempts = ev.attempts;
        out.push_back(std::move(p));
    }
    return out;
}

// The fitted tests' best-point curves, in the order of the definition.
std::vector<const BestPointCurve*> fitted_curves(const CalibrationDefinition& d, const DemCalibrationReport& rep) {
    std::vector<const BestPointCurve*> out;
    for (const CalibrationTestSpec& t : d.tests) {
        if (t.held_out) continue;
        const BestPointCurve* found = nullptr;
        for (const BestPointCurve& c : rep.best_curves)
            if (c.test == t.name) found = &c;
        if (found == nullptr || found->x_m.size() < 2)
            throw std::runtime_error("test '" + t.name + "': no replicate of the calibration's best point finished");
        out.push_back(found);
    }
    return out;
}

SignalCurve signal_of(const BestPointCurve& c) { return {c.x_m, c.mean_force_N, c.mean_vertical_m}; }

nlohmann::json calibration_json(const CalibrationDefinition& d, const DemCalibrationReport& rep) {
    nlohmann::json ps = nlohmann::json::array();
    for (std::size_t i = 0; i < rep.result.parameters.size(); ++i) {
        const ParameterEstimate& p = rep.result.parameters[i];
        const char* at = estimate_at_bound(p.value, d.parameters[i].lower, d.parameters[i].upper);
        ps.push_back({{"name", p.name},
                      {"unit", d.parameters[i].unit},
                      {"value", p.value},
                      {"interval_90", {p.lower, p.upper}},
                      {"identified", p.unit.identified},
                      {"estimate_at_bound", at ? nlohmann::json(at) : nlohmann::json(nullptr)}});
    }
    return {{"parameters", ps}, {"points_used", rep.result.points_used}, {"failed", rep.result.failed}};
}

void write_curves_csv(const SelectionReport& r, const fs::path& path) {
    const bool vertical = std::any_of(r.curves.begin(), r.curves.end(),
                                      [](const LoopCurves& c) { return !c.measured_v_m.empty(); });
    std::string s =
        "test,shear_displacement_mm,measured_shear_force_N,model_before_shear_force_N,model_after_shear_force_N,"
        "residual_before_N,residual_after_N";
    // with a vertical channel: its three curves in mm (empty cells for a test without one)
    if (vertical)
        s += ",measured_vertical_displacement_mm,model_before_vertical_displacement_mm,"
             "model_after_vertical_displacement_mm";
    s += '\n';
    for (const LoopCurves& c : r.curves)
        for (std::size_t i = 0; i < c.x_m.size(); ++i) {
            s += c.name;
            for (double v : {c.x_m[i] * 1e3, c.measured_N[i], c.before_N[i], c.after_N[i],
                             c.measured_N[i] - c.before_N[i], c.measured_N[i] - c.after_N[i]}) {
                s += ',';
                append_number(s, v);
            }
            if (vertical) {
                if (c.measured_v_m.size() == c.x_m.size()) {
                    for (const std::vector<double>* v : {&c.measured_v_m, &c.before_v_m, &c.after_v_m}) {
                        s += ',';
                        append_number(s, (*v)[i] * 1e3);
                    }
                } else {
                    s += ",,,";
                }
            }
            s += '\n';
        }
    write_text_atomic(path.string(), s);
}

std::string pct(double v) {
    if (!std::isfinite(v)) return "n/a";
    char b[32];
    std::snprintf(b, sizeof b, "%.2f %%", 100.0 * v);
    return b;
}

std::string num(double v, int digits = 4) { return std::isfinite(v) ? format_number(v, digits) : "n/a"; }

}  // namespace

LoopDefinition read_loop(const nlohmann::json& doc, const std::string& file, const std::string& base_dir) {
    const JsonReader root(doc, file);
    root.require_object();
    std::vector<std::string> keys = calibration_keys();
    keys.insert(keys.end(), {"effects", "selection", "dem_refit"});
    root.only_keys(keys);
    LoopDefinition l;
    if (!root.has("effects")) root.fail("effects", "expected \"all\" or an array of effect names, got none");
    l.effects = read_effects(root);
    l.selection = read_selection(root);
    if (root.has("dem_refit")) {
        const JsonReader r = root.at("dem_refit");
        r.require_object();
        r.only_keys({"points", "batch", "replicates"});
        l.dem_points = static_cast<std::size_t>(r.integer_or("points", 0, 0, 10000));
        l.dem_batch = static_cast<std::size_t>(r.integer_or("batch", 2, 1, 256));
        l.dem_replicates = static_cast<std::size_t>(r.integer_or("replicates", 3, 1, 100));
    }
    nlohmann::json cal = doc;
    for (const char* k : {"effects", "selection", "dem_refit"}) cal.erase(k);
    l.calibration = read_calibration(cal, file, base_dir);
    // every dem refit must be a valid calibration too, before any run
    for (const EffectDefinition* e : l.effects) {
        if (e->site != EffectSite::dem) continue;
        const DemRefitDefinition r = dem_refit_definition(l, *e);
        if (!r.error.empty()) continue;
        const std::size_t n0 = std::max<std::size_t>(4 * r.d.parameters.size(), r.d.parameters.size() + 3);
        const std::size_t least = n0 + k_calibration_refine_steps + r.d.replicates;
        if (r.d.budget < least)
            root.fail("dem_refit", "expected points >= " + std::to_string(least) + " for effect '" + e->name + "' (" +
                                       std::to_string(r.d.parameters.size()) +
                                       " parameters: the initial design, the refinement steps and the replicates), "
                                       "got " + std::to_string(r.d.budget));
        if (r.d.seed_pool != 0 && r.d.seed_pool < r.d.replicates)
            root.fail("dem_refit", "expected replicates <= the seed pool (" + std::to_string(r.d.seed_pool) +
                                       "), got " + std::to_string(r.d.replicates));
        // every run of the refit a valid case
        try {
            check_runs_at_bounds(r.d, "effect " + e->name + ", ");
        } catch (const SpecError& err) {
            root.fail("effects", "effect '" + e->name + "' cannot be refitted on this case: a run with its " +
                                     "parameters at their bounds is not a valid case (" + err.what() +
                                     "); leave it out of \"effects\", or change the case");
        }
    }
    return l;
}

LoopDefinition load_loop(const std::string& path) {
    const std::string dir = fs::path(path).parent_path().string();
    return read_loop(load_json_file(path), path, dir.empty() ? "." : dir);
}

ExplainReport run_explain(const LoopDefinition& l, const ExplainOptions& o) {
    if (o.out_dir.empty()) throw std::invalid_argument("explain needs an output directory");
    const auto t0 = Clock::now();
    const fs::path dir(o.out_dir);
    fs::create_directories(dir);
    // With --from, the calibration is the one that made that folder: its
    // batches are named after its own file (calibration.json "calibration"),
    // which a loop file holding the same definition takes over.
    CalibrationDefinition from_def;
    if (!o.from_dir.empty() && fs::exists(fs::path(o.from_dir) / "calibration.json")) {
        from_def = l.calibration;
        const nlohmann::json made = load_json_file((fs::path(o.from_dir) / "calibration.json").string());
        if (made.contains("calibration") && made["calibration"].is_string())
            from_def.file = made["calibration"].get<std::string>();
    }
    const CalibrationDefinition& d = o.from_dir.empty() ? l.calibration : from_def;
    ExplainReport rep;
    auto say = [&](const std::string& line) {
        if (!o.run.quiet) std::fprintf(stderr, "[explain] %s\n", line.c_str());
    };

    // 1. the calibration (reused from --from, or run / resumed in DIR/calibration)
    DemCalibrationOptions co;
    co.out_dir = o.from_dir.empty() ? (dir / "calibration").string() : o.from_dir;
    co.run = o.run;
    co.write_results = o.from_dir.empty();  // --from reads a finished calibration, never rewrites it
    if (!o.from_dir.empty() && !fs::exists(fs::path(o.from_dir) / "calibration.json"))
        throw std::runtime_error(o.from_dir + ": not a finished calibration (no calibration.json); run shearlab "
                                              "calibrate first, or leave out --from");
    say("stage calibration: " + co.out_dir);
    const DemCalibrationReport cal = run_dem_calibration(d, co);
    if (cal.interrupted) {
        rep.interrupted = true;
        return rep;
    }
    const std::vector<const BestPointCurve*> best = fitted_curves(d, cal);

    // 2. the tests: measured, the calibrated model's mean and seed band
    double case_width = 0.06;
    try {
        case_width = read_shear_case(d.base_doc, d.base_case_file).box.width;
    } catch (const std::exception&) {
    }
    std::vector<LoopTest> tests;
    std::size_t k = 0;
    for (const CalibrationTestSpec& t : d.tests) {
        if (t.held_out) continue;
        LoopTest lt;
        lt.name = t.name;
        lt.measured = {t.measured.displacement_m, t.measured.shear_force_N, t.measured.vertical_displacement_m};
        lt.model = signal_of(*best[k]);
        if (lt.model.vertical_m.empty() || lt.measured.vertical_m.empty()) {
            lt.model.vertical_m.clear();
            lt.measured.vertical_m.clear();
        }
        if (best[k]->replicates > 1) {
            lt.model_sd_N = best[k]->sd_force_N;
            lt.model_replicates_N = best[k]->replicate_force_N;
        }
        lt.context.width_m = t.measured.specimen_width_m.value_or(case_width);
        lt.context.normal_load_N = t.normal_load;
        tests.push_back(std::move(lt));
        ++k;
    }

    // 3. the candidates; a dem one through a second calibration in DIR/dem/<name>
    const DemRefit refit = [&](const EffectDefinition& e) {
        DemRefitResult r;
        const DemRefitDefinition rd = dem_refit_definition(l, e);
        if (!rd.error.empty()) {
            r.error = rd.error;
            return r;
        }
        say("stage dem refit '" + e.name + "': " + std::to_string(rd.d.budget) + " points over " +
            std::to_string(rd.d.parameters.size()) + " parameters");
        DemCalibrationOptions eo = co;
        eo.out_dir = (dir / "dem" / e.name).string();
        eo.write_results = true;  // this loop's own calibration, written also when --from reads another one
        eo.prior = refit_prior(d, cal.result, rd.d, e);
        if (!eo.prior.empty())
            say("dem refit '" + e.name + "': starts from the calibration's " + std::to_string(eo.prior.size()) +
                " runs (the effect at the base case's value)");
        DemCalibrationReport er;
        try {
            er = run_dem_calibration(rd.d, eo);
        } catch (const StudyDirectoryMismatch& ex) {
            // DIR/dem/<name> holds another refit: stop before the report is
            // rewritten, rather than call the candidate "not fitted"
            throw StudyDirectoryMismatch("the DEM refit of '" + e.name + "' in " + eo.out_dir +
                                         " was made from another loop definition or calibration (its dem_refit, "
                                         "effects, the calibration it starts from, or the shearlab version "
                                         "differ); use another --out, or remove " + eo.out_dir +
                                         " to refit it: " + ex.what());
        } catch (const std::exception& ex) {
            r.error = ex.what();
            return r;
        }
        if (er.interrupted) {
            rep.interrupted = true;
            r.error = "interrupted";
            return r;
        }
        r.runs = er.result.points_used * d.fitted_tests() + rd.d.replicates * d.tests.size();
        rep.dem_runs += r.runs;
        const std::size_t first = d.parameters.size();
        for (std::size_t i = 0; i < e.parameters.size(); ++i) {
            const ParameterEstimate& p = er.result.parameters.at(first + i);
            r.values.push_back(p.value);
            r.stderrs.push_back(p.unit.identified ? (p.upper - p.lower) / (2.0 * k_z90)
                                                  : std::numeric_limits<double>::infinity());
        }
        try {
            for (const BestPointCurve* c : fitted_curves(rd.d, er)) {
                SignalCurve s = signal_of(*c);
                r.model.push_back(s);
                r.model_sd_N.push_back(c->sd_force_N);
            }
        } catch (const std::exception& ex) {
            r.error = ex.what();
            return r;
        }
        // the selection compares on the vertical only when the model before had it
        for (std::size_t t = 0; t < r.model.size(); ++t)
            if (tests[t].model.vertical_m.empty()) r.model[t].vertical_m.clear();
        r.ok = true;
        return r;
    };
    say("stage selection: " + std::to_string(l.effects.size()) + " candidate(s) on " + std::to_string(tests.size()) +
        " test(s)");
    rep.selection = select_effect(tests, l.effects, l.selection, refit);
    if (rep.interrupted) return rep;
    if (const std::string why = withhold_reason(d, cal.result, rep.selection, l.selection); !why.empty())
        withhold_effect(rep.selection, why);
    rep.wall_time_s = std::chrono::duration<double>(Clock::now() - t0).count();

    // 4. the report
    nlohmann::json j = to_json(rep.selection);
    j["loop"] = l.calibration.file;  // the loop's own file, also when --from reads another calibration
    j["calibration"] = calibration_json(d, cal);
    j["calibration_dir"] = co.out_dir;
    j["dem_runs"] = rep.dem_runs;
    j["wall_time_s"] = rep.wall_time_s;
    j["shearlab_version"] = SHEARLAB_VERSION;
    write_text_atomic((dir / "report.json").string(), j.dump(2) + "\n");
    write_text_atomic((dir / "report.md").string(), loop_report_markdown(rep.selection, j["calibration"]));
    write_curves_csv(rep.selection, dir / "curves.csv");
    say("decision: " + rep.selection.decision + (rep.selection.effect ? " (" + *rep.selection.effect + ")" : "") +
        "; pooled NRMSE " + pct(rep.selection.error_before.nrmse) + " -> " + pct(rep.selection.error_after.nrmse));
    return rep;
}

std::string withhold_reason(const CalibrationDefinition& d, const CalibrationResult& r, const SelectionReport& s,
                            const SelectionOptions& opt) {
    if (s.decision != "effect" || !s.effect) return {};
    if (opt.withhold_at_calibration_bound) {
        const std::vector<std::string> at = calibration_estimates_at_bound(d, r, k_withhold_near_bound);
        std::string list;
        for (const std::string& a : at) list += (list.empty() ? "" : ", ") + a;
        if (!at.empty())
            return "the calibration ended with " + list +
                   ": the residual carries what that bound holds back, which the effect may stand in for; widen the "
                   "bound and calibrate again";
    }
    // the named candidate's rows: a force factor alone or in a pair
    const auto named = std::find_if(s.candidates.begin(), s.candidates.end(),
                                    [&s](const CandidateResult& c) { return c.name == *s.effect; });
    const bool force_factor =
        named != s.candidates.end() && std::any_of(named->effects.begin(), named->effects.end(), [](const std::string& n) {
            return select_effects({n}).front()->scales_force;
        });
    if (!force_factor) return {};
    std::string free;
    for (const ParameterEstimate& p : r.parameters)
        if (!p.unit.identified)
            free += (free.empty() ? "" : ", ") + p.name + " (90 % interval " + format_number(p.lower, 3) + " to " +
                    format_number(p.upper, 3) + ")";
    if (free.empty()) return {};
    return "the calibration did not identify " + free +
           ": the calibrated force level is free within that interval, and a force factor of the load cell cannot be "
           "told from it";
}

std::vector<std::string> calibration_estimates_at_bound(const CalibrationDefinition& d, const CalibrationResult& r,
                                                        double within) {
    std::vector<std::string> out;
    for (std::size_t i = 0; i < r.parameters.size() && i < d.parameters.size(); ++i) {
        const ParameterEstimate& p = r.parameters[i];
        const CalibrationParameterSpec& q = d.parameters[i];
        const char* at = estimate_at_bound(p.value, q.lower, q.upper);
        bool near = false;
        if (!at && within > 0.0) {
            // the estimate's place in the search's own coordinate (log for a log parameter)
            const double u = q.log_scale && p.value > 0.0 && q.lower > 0.0
                                 ? std::log(p.value / q.lower) / std::log(q.upper / q.lower)
                                 : (p.value - q.lower) / (q.upper - q.lower);
            if (u <= within) at = "lower";
            if (u >= 1.0 - within) at = "upper";
            near = at != nullptr;
        }
        if (at)
            out.push_back(p.name + " = " + format_number(p.value, 4) +
                          (q.unit.empty() || q.unit == "-" ? "" : " " + q.unit) +
                          (near ? " within " + format_number(100.0 * within, 3) + " % of the search from its " + at +
                                      " bound"
                                : " on its " + std::string(at) + " bound"));
    }
    return out;
}

std::string loop_report_markdown(const SelectionReport& r, const nlohmann::json& calibration) {
    std::string s = "# Closing the loop\n\n";
    s += "**Decision: " + r.decision + "**";
    if (r.effect) s += " — " + *r.effect;
    s += ".\n\n" + r.reason + ".\n\n";
    s += "## Calibrated parameters\n\n| parameter | value | 90 % interval | identified |\n|---|---|---|---|\n";
    for (const auto& p : calibration.at("parameters"))
        s += "| " + p.at("name").get<std::string>() + " (" + p.at("unit").get<std::string>() + ") | " +
             num(p.at("value").get<double>()) + " | " + num(p.at("interval_90")[0].get<double>()) + " – " +
             num(p.at("interval_90")[1].get<double>()) + " | " + (p.at("identified").get<bool>() ? "yes" : "no") +
             " |\n";
    for (const auto& p : calibration.at("parameters"))
        if (p.contains("estimate_at_bound") && p.at("estimate_at_bound").is_string())
            s += "\nThe calibrated " + p.at("name").get<std::string>() + " sits on the " +
                 p.at("estimate_at_bound").get<std::string>() +
                 " bound of its search: the fit wanted a value beyond that bound, and the residual below "
                 "carries what the bound holds back. An effect may stand in for that, so none is named while it "
                 "lasts; widen the bound and calibrate again.\n";
    if (!r.effect_parameters.empty()) {
        s += "\n## The effect's parameters\n\n| parameter | value | standard error | unit |\n|---|---|---|---|\n";
        for (const FittedParameter& p : r.effect_parameters)
            s += "| " + p.name + " | " + num(p.value) + " | " + num(p.stderr_value, 2) + " | " + p.unit + " |\n";
    }
    s += "\n## Error before and after\n\n| test | NRMSE before | NRMSE after | peak error before | peak error after "
         "|\n|---|---|---|---|---|\n";
    for (std::size_t t = 0; t < r.error_before.names.size(); ++t)
        s += "| " + r.error_before.names[t] + " | " + pct(r.error_before.test_nrmse[t]) + " | " +
             pct(t < r.error_after.test_nrmse.size() ? r.error_after.test_nrmse[t] : NAN) + " | " +
             pct(r.error_before.test_peak_error_rel[t]) + " | " +
             pct(t < r.error_after.test_peak_error_rel.size() ? r.error_after.test_peak_error_rel[t] : NAN) + " |\n";
    s += "| pooled (root mean square over the tests) | " + pct(r.error_before.nrmse) + " | " + pct(r.error_after.nrmse) + " | " +
         pct(r.error_before.peak_error_rel) + " | " + pct(r.error_after.peak_error_rel) + " |\n";
    s += "\n## Candidates\n\nBIC on the effective sample size n_e = " + num(r.n_eff_criterion, 3) +
         "; supported: Delta BIC >= " + num(r.options.bic_threshold, 3) + ", error reduced by >= " +
         pct(r.options.min_error_reduction) + " (or noise left), structure removed >= " +
         pct(r.options.min_structure_removed) + "." +
         (r.options.require_noise_after ? " What a candidate leaves must pass the noise check of `none`." : "");
    const bool cv = std::isfinite(r.cv_misfit_before);
    if (cv)
        s += " Leave one test out: the left-out tests must be predicted better than by the model as it is (NRMSE " +
             pct(std::sqrt(r.cv_misfit_before)) + ")" +
             (r.force_scale_reference && std::isfinite(r.force_scale_reference->cv_misfit)
                  ? ", by the force scale alone (" + pct(std::sqrt(r.force_scale_reference->cv_misfit)) + ")"
                  : std::string()) +
             " and by a pair's better member.";
    if (r.level_per_test_reference)
        s += std::string(" A level of its own for every test (the specimens' scatter, BIC ") +
             num(r.level_per_test_reference->bic, 4) + "): a candidate must do as well in BIC" +
             (r.options.level_per_test_nested ? ", or, added to those levels, beat them by Delta BIC >= " +
                                                    num(r.options.bic_threshold, 3)
                                              : std::string()) +
             ".";
    s += "\n\n";
    s += std::string("| candidate | site | k | Delta BIC | error reduction | structure removed |") +
         (cv ? " left-out NRMSE |" : "") + " supported | note |\n|---|---|---|---|---|---|" + (cv ? "---|" : "") +
         "---|---|\n";
    for (const CandidateResult& c : r.candidates)
        s += "| " + c.name + " | " + c.site + " | " + std::to_string(c.k) + " | " +
             (c.fitted ? num(c.delta_bic, 3) : "—") + " | " + (c.fitted ? pct(c.error_reduction) : "—") + " | " +
             (c.fitted ? pct(c.structure_removed) : "—") + " | " +
             (cv ? (std::isfinite(c.cv_misfit) ? pct(std::sqrt(c.cv_misfit)) : std::string("—")) + " | "
                 : std::string()) +
             (c.supported ? "yes" : "no") + " | " + c.note + " |\n";
    if (r.decision != "effect") {
        std::string rows;
        for (const CandidateResult& c : r.candidates) {
            if (c.effects.size() != 1 || c.site != "apparatus" || !c.fitted) continue;
            const EffectDefinition& e = *select_effects({c.effects.front()}).front();
            for (std::size_t i = 0; i < c.parameters.size() && i < e.parameters.size(); ++i) {
                const FittedParameter& p = c.parameters[i];
                if (!std::isfinite(p.lower)) continue;
                const double n = e.parameters[i].neutral;
                rows += "| " + c.name + " | " + e.parameters[i].name + " | " + num(p.value) + " | " +
                        num(p.range_low()) + " to " + num(p.range_high()) + " | " + p.unit + " | " +
                        (p.range_low() <= n && n <= p.range_high() ? "yes" : "no") + " |\n";
            }
        }
        if (!rows.empty())
            s += "\n## What the data cannot exclude\n\nNo effect is named. Each apparatus candidate alone, refitted "
                 "with the force scale beside it, is consistent with the sizes below (its value within two standard "
                 "errors, inside the catalogue's bounds): an effect in that range could be in the data and not be "
                 "told from the noise. A force factor (the gain) sets the level, as the calibrated parameters do: "
                 "its range is what is left after the calibration took its share.\n\n| candidate | parameter | "
                 "fitted | range (2 se) | unit | includes the neutral value |\n|---|---|---|---|---|---|\n" +
                 rows;
    }
    s += "\n## What the residual shows\n\n";
    for (const std::string& line : r.structure) s += "- " + line + "\n";
    s += "\nFigures: `scripts/plot_loop.py DIR` (measured, model before and after; residual before and after; its "
         "spectrum). Data: `curves.csv`; everything above: `report.json`.\n";
    return s;
}

}  // namespace shearlab
