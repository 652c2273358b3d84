#include "study/analysis/study_tables.hpp"

#include <cmath>
#include <filesystem>
#include <map>
#include <set>

#include "study/analysis/fits.hpp"
#include "study/analysis/residual_analysis.hpp"
#include "study/io/output.hpp"
#include "study/analysis/sensitivity.hpp"
#include "study/io/json_reader.hpp"

namespace shearlab {

namespace fs = std::filesystem;

namespace {

// |r| above which two design columns are reported as confounded in a fit.
constexpr double k_confounding_r = 0.5;

SensitivityOptions sensitivity_options(const Study& s) {
    SensitivityOptions opt;
    opt.alpha = s.alpha;
    opt.min_ratio = s.min_ratio;
    return opt;
}

std::string csv_quote(const std::string& s) {
    if (s.find_first_of(",\"\n\r") == std::string::npos) return s;
    std::string out = "\"";
    for (char ch : s) {
        if (ch == '"') out += "\"\"";
        else out += ch;
    }
    return out + "\"";
}

std::string number_field(double x) {
    if (!std::isfinite(x)) return "";
    std::string s;
    append_number(s, x);
    return s;
}

std::string json_field(const nlohmann::json& v) {
    if (v.is_null()) return "";
    if (v.is_number()) return number_field(v.get<double>());
    if (v.is_string()) return csv_quote(v.get<std::string>());
    return csv_quote(v.dump());
}

std::string join(const std::vector<std::string>& fields) {
    std::string line;
    for (std::size_t i = 0; i < fields.size(); ++i) line += (i ? "," : "") + fields[i];
    return line + "\n";
}

const nlohmann::json& at_or_null(const nlohmann::json& j, const char* key) {
    static const nlohmann::json null;
    return j.is_object() && j.contains(key) ? j[key] : null;
}

void write_results_csv(const Study& s, const std::vector<nlohmann::json>& results, const fs::path& path) {
    const std::vector<std::string> metrics = study_metric_names(s.metrics);
    std::vector<std::string> head = {"case_id", "status", "seed"};
    for (const StudyParameter& p : s.parameters) head.push_back(p.column());
    for (const std::string& m : metrics) head.push_back(m);
    for (const char* h : {"curve_type", "peak_shear_stress_kPa", "normal_stress_kPa", "normal_force_max_deviation_pct",
                          "lid_height_at_shear_start_mm", "lowest_lid_height_mm", "particles", "particles_lost",
                          "bonds_total", "bonds_broken_tension", "bonds_broken_shear", "wall_time_s", "warnings",
                          "error"})
        head.push_back(h);
    AtomicFile f(path.string());
    f.stream() << join(head);
    for (std::size_t i = 0; i < s.cases.size(); ++i) {
        const StudyCase& c = s.cases[i];
        const nlohmann::json& r = results[i];
        std::vector<std::string> row = {csv_quote(c.id), r.is_null() ? "missing" : r.value("status", "missing"),
                                        std::to_string(c.seed)};
        for (double v : c.values) row.push_back(number_field(v));
        const nlohmann::json& m = at_or_null(r, "metrics");
        for (const std::string& name : metrics) row.push_back(json_field(at_or_null(m, name.c_str())));
        row.push_back(json_field(at_or_null(m, "curve_type")));
        const nlohmann::json& sm = at_or_null(r, "summary");
        const nlohmann::json& area = at_or_null(r, "box_area_m2");
        const nlohmann::json& pk = at_or_null(m, "peak_shear_force_N");
        const nlohmann::json& fn = at_or_null(sm, "normal_force_target_N");
        row.push_back(pk.is_number() && area.is_number() ? number_field(pk.get<double>() / area.get<double>() * 1e-3) : "");
        row.push_back(fn.is_number() && area.is_number() ? number_field(fn.get<double>() / area.get<double>() * 1e-3) : "");
        row.push_back(json_field(at_or_null(sm, "normal_force_max_deviation_pct")));
        row.push_back(json_field(at_or_null(sm, "lid_height_at_shear_start_mm")));
        row.push_back(json_field(at_or_null(sm, "lowest_lid_height_mm")));
        row.push_back(json_field(at_or_null(sm, "particles")));
        row.push_back(json_field(at_or_null(sm, "particles_lost")));
        const nlohmann::json& b = at_or_null(sm, "bonds");
        row.push_back(json_field(at_or_null(b, "total")));
        row.push_back(json_field(at_or_null(b, "broken_tension")));
        row.push_back(json_field(at_or_null(b, "broken_shear")));
        row.push_back(json_field(at_or_null(r, "wall_time_s")));
        std::string warnings;
        for (const auto& w : at_or_null(sm, "warnings"))
            if (w.is_string()) warnings += (warnings.empty() ? "" : "; ") + w.get<std::string>();
        row.push_back(csv_quote(warnings));
        row.push_back(json_field(at_or_null(r, "error")));
        f.stream() << join(row);
    }
    f.commit();
}

// The finished cases that inform parameter `p` (index into s.parameters).
// Whether case i belongs to parameter p's sweep (every case but in a one at
// a time design).
bool in_sweep(const Study& s, std::size_t i, std::size_t p) {
    const auto& sw = s.cases[i].sweeps;
    return s.design != "one_at_a_time" || std::find(sw.begin(), sw.end(), s.parameters[p].name) != sw.end();
}

std::vector<std::size_t> cases_for(const Study& s, const std::vector<nlohmann::json>& results, std::size_t p) {
    std::vector<std::size_t> out;
    for (std::size_t i = 0; i < s.cases.size(); ++i) {
        if (results[i].is_null() || results[i].value("status", "") != "ok") continue;
        if (in_sweep(s, i, p)) out.push_back(i);
    }
    return out;
}

// The cases of parameter p's sweep that failed, and those with no result yet.
std::pair<std::size_t, std::size_t> cases_without_data(const Study& s, const std::vector<nlohmann::json>& results,
                                                       std::size_t p) {
    std::size_t failed = 0, missing = 0;
    for (std::size_t i = 0; i < s.cases.size(); ++i) {
        if (!in_sweep(s, i, p)) continue;
        if (results[i].is_null()) ++missing;
        else if (results[i].value("status", "") != "ok") ++failed;
    }
    return {failed, missing};
}

double metric_of(const nlohmann::json& r, const std::string& name) {
    const nlohmann::json& v = at_or_null(at_or_null(r, "metrics"), name.c_str());
    return v.is_number() ? v.get<double>() : std::nan("");
}

// Latin hypercube: the linear trend over the range, tested by its slope; the
// seed scatter pooled over the repetitions of each design point. The minimum
// detectable effect (sensitivity.hpp) is a two-level comparison and is left
// undefined (NaN, empty in the CSV) for the trend.
SensitivityRow trend_row(const Study& s, std::size_t p, const std::string& metric, const std::vector<double>& x,
                         const std::vector<double>& y, const std::vector<std::vector<double>>& reps) {
    SensitivityRow row;
    row.parameter = s.parameters[p].name;
    row.metric = metric;
    row.observations = x.size();
    row.levels = std::set<double>(x.begin(), x.end()).size();
    row.seeds = s.seeds.size();
    row.min_value = s.parameters[p].min;
    row.max_value = s.parameters[p].max;
    double g = 0.0;
    for (double v : y) g += v;
    g /= static_cast<double>(y.size());
    row.grand_mean = g;
    const PolyFit f = fit_polynomial(x, y, 1);
    row.mean_at_min = f.coef[0] + f.coef[1] * row.min_value;
    row.mean_at_max = f.coef[0] + f.coef[1] * row.max_value;
    row.signed_change = (row.mean_at_max - row.mean_at_min) / std::abs(g);
    row.relative_change = std::abs(row.signed_change);
    double ssw = 0.0;
    std::size_t dof = 0;
    for (const auto& r : reps) {
        if (r.size() < 2) continue;
        double m = 0.0;
        for (double v : r) m += v;
        m /= static_cast<double>(r.size());
        for (double v : r) ssw += (v - m) * (v - m);
        dof += r.size() - 1;
    }
    row.seed_scatter = dof ? std::sqrt(ssw / static_cast<double>(dof)) / std::abs(g) : std::nan("");
    row.ratio = row.relative_change / row.seed_scatter;
    const double t = f.coef[1] / f.se[1];
    row.f_statistic = t * t;
    row.p_value = std::isfinite(row.f_statistic) ? f_distribution_sf(row.f_statistic, 1.0, static_cast<double>(x.size() - 2))
                                                 : (f.coef[1] != 0.0 ? 0.0 : 1.0);
    if (!dof || x.size() < 3) row.verdict = "undetermined";
    else row.verdict = sensitivity_verdict(row.p_value, row.ratio, sensitivity_options(s));
    return row;
}

void write_sensitivity_csv(const Study& s, const std::vector<nlohmann::json>& results, const fs::path& path) {
    std::vector<std::string> head = sensitivity_csv_header();
    head.insert(head.begin() + 1, "parameter_unit");
    // last: the sweep's cases that give no observation, failed or not run yet
    head.push_back("cases_failed");
    head.push_back("cases_missing");
    AtomicFile f(path.string());
    f.stream() << join(head);
    const SensitivityOptions opt = sensitivity_options(s);
    for (std::size_t p = 0; p < s.parameters.size(); ++p) {
        const std::vector<std::size_t> idx = cases_for(s, results, p);
        const auto [failed, missing] = cases_without_data(s, results, p);
        for (const std::string& metric : study_metric_names(s.metrics)) {
            std::vector<SensitivityObservation> obs;
            std::vector<double> x, y;
            std::map<std::vector<double>, std::vector<double>> reps;  // design point -> values over seeds
            for (std::size_t i : idx) {
                const double v = metric_of(results[i], metric);
                if (!std::isfinite(v)) continue;
                obs.push_back({s.cases[i].values[p], s.cases[i].seed, v});
                x.push_back(s.cases[i].values[p]);
                y.push_back(v);
                reps[s.cases[i].values].push_back(v);
            }
            if (obs.empty()) continue;
            SensitivityRow row;
            try {
                if (s.design == "latin_hypercube") {
                    if (x.size() < 3) continue;
                    std::vector<std::vector<double>> groups;
                    for (auto& [k, v] : reps) groups.push_back(v);
                    row = trend_row(s, p, metric, x, y, groups);
                } else {
                    row = sensitivity_row(s.parameters[p].name, metric, obs, opt);
                }
            } catch (const std::invalid_argument&) {
                continue;  // e.g. a metric that is constant zero everywhere in a fit
            }
            std::vector<std::string> fields = sensitivity_csv_fields(row);
            fields.insert(fields.begin() + 1, csv_quote(s.parameters[p].unit));
            fields.push_back(std::to_string(failed));
            fields.push_back(std::to_string(missing));
            f.stream() << join(fields);
        }
    }
    f.commit();
}

void write_fits_json(const Study& s, const std::vector<nlohmann::json>& results, const fs::path& path) {
    nlohmann::json out;
    out["fits"] = nlohmann::json::array();
    for (const StudyFit& fit : s.fits) {
        const std::size_t p = s.parameter_index(fit.parameter);
        std::vector<double> x, y;
        std::vector<std::uint64_t> seeds;
        for (std::size_t i : cases_for(s, results, p)) {
            const double v = metric_of(results[i], fit.metric);
            if (!std::isfinite(v)) continue;
            x.push_back(s.cases[i].values[p]);
            y.push_back(v);
            seeds.push_back(s.cases[i].seed);
        }
        nlohmann::json e = {{"parameter", fit.parameter},
                            {"parameter_unit", s.parameters[p].unit},
                            {"metric", fit.metric},
                            {"degree", fit.degree},
                            {"x", x},
                            {"y", y},
                            {"seed", seeds}};
        // As many points as coefficients: the polynomial passes through
        // every point, and R^2 = 1 says nothing about the trend.
        const auto coefficients = static_cast<std::size_t>(fit.degree) + 1;
        if (x.size() <= coefficients) {
            e["fit"] = nullptr;
            e["skipped"] = std::to_string(x.size()) + " points for " + std::to_string(coefficients) +
                           " coefficients: the fit would pass through every point (no residual degree of freedom); "
                           "add seeds or levels";
        } else {
            try {
                e["fit"] = to_json(fit_polynomial(x, y, fit.degree));
            } catch (const std::invalid_argument& err) {
                e["fit"] = nullptr;
                e["skipped"] = err.what();
            }
        }
        // Another parameter that moves with this one over the same cases (a
        // small random design) makes the one-parameter trend partly its.
        const std::vector<std::size_t> used = cases_for(s, results, p);
        double worst = 0.0;
        std::string with;
        for (std::size_t q = 0; q < s.parameters.size() && used.size() >= 3; ++q) {
            if (q == p) continue;
            std::vector<double> a, b;
            for (std::size_t i : used) {
                a.push_back(s.cases[i].values[p]);
                b.push_back(s.cases[i].values[q]);
            }
            const double r = pearson(a, b);  // 0 when either column is constant
            if (std::abs(r) > std::abs(worst)) {
                worst = r;
                with = s.parameters[q].name;
            }
        }
        if (std::abs(worst) > k_confounding_r) {
            e["confounded_with"] = {{"parameter", with}, {"r", worst}};
            e["warning"] = fit.parameter + " and " + with + " are correlated (r = " + format_number(worst, 3) +
                           ") over these cases: the trend fitted to " + fit.parameter +
                           " is partly that of " + with + "; use more samples or a one-at-a-time or grid design";
        }
        out["fits"].push_back(e);
    }
    if (!s.mohr_coulomb_parameter.empty()) {
        const std::size_t p = s.parameter_index(s.mohr_coulomb_parameter);
        std::vector<double> sn, tau;
        for (std::size_t i : cases_for(s, results, p)) {
            const double pk = metric_of(results[i], "peak_shear_force_N");
            const nlohmann::json& area = at_or_null(results[i], "box_area_m2");
            if (!std::isfinite(pk) || !area.is_number()) continue;
            sn.push_back(s.cases[i].values[p] / area.get<double>());
            tau.push_back(pk / area.get<double>());
        }
        nlohmann::json e = {{"parameter", s.mohr_coulomb_parameter},
                            {"normal_stress_Pa", sn},
                            {"peak_shear_stress_Pa", tau},
                            {"note", "normal stress = target normal load / box area; shear stress = peak shear "
                                     "force (smoothed) / box area"}};
        try {
            e["fit"] = to_json(fit_mohr_coulomb(sn, tau));
        } catch (const std::invalid_argument& err) {
            e["fit"] = nullptr;
            e["skipped"] = err.what();
        }
        out["mohr_coulomb"] = e;
    }
    write_text_atomic(path.string(), out.dump(2) + "\n");
}

}  // namespace

void write_study_tables(const Study& s, const std::vector<nlohmann::json>& results, const std::string& dir) {
    const fs::path d(dir);
    write_results_csv(s, results, d / "results.csv");
    if (s.design == "list") return;  // a calibration's batch: no sweep to analyse
    write_sensitivity_csv(s, results, d / "sensitivity.csv");
    write_fits_json(s, results, d / "fits.json");
}

}  // namespace shearlab
