// The values in a study's tables (study/analysis/study_tables.cpp), on small
// synthetic results with the expected numbers computed here by hand, with
// formulas of their own (closed-form least squares, ANOVA sums, Student t and
// F tails of small degrees of freedom), independent of the fits and the
// incomplete beta function the tables use:
//   * the Latin-hypercube trend row: the linear trend over the range, its
//     slope test and the seed scatter pooled over the design points;
//   * the Mohr-Coulomb fit: normal stress = target load / box area, shear
//     stress = peak force / box area, cohesion and friction angle with their
//     standard errors, and the stresses of results.csv;
//   * one-at-a-time: a parameter's row and fit use the cases of its own sweep
//     only, and never a failed or a missing case.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <map>
#include <sstream>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "study/analysis/study_tables.hpp"
#include "study/io/study_definition.hpp"
#include "tests/temp_dir.hpp"

namespace shearlab {
namespace {

using nlohmann::json;
namespace fs = std::filesystem;

const double k_pi_ = 3.14159265358979323846;

Study read(const json& d) { return read_study(d, "study.json", SHEARLAB_DATA_DIR); }

// A finished case as the runner records it, with only what the tables read.
json ok_result(const json& metrics, double area_m2, double load_N) {
    return {{"status", "ok"}, {"metrics", metrics}, {"box_area_m2", area_m2}, {"summary", {{"normal_force_target_N", load_N}}}};
}
json ok_result(double peak_N, double area_m2, double load_N) {
    return ok_result(json{{"peak_shear_force_N", peak_N}}, area_m2, load_N);
}

// A CSV file as rows of named fields (no quoted commas in these tables' rows).
std::vector<std::map<std::string, std::string>> read_csv(const fs::path& p) {
    std::ifstream in(p);
    EXPECT_TRUE(in.good()) << p;
    std::vector<std::string> head;
    std::vector<std::map<std::string, std::string>> rows;
    for (std::string line; std::getline(in, line);) {
        std::vector<std::string> f;
        std::stringstream ss(line);
        for (std::string x; std::getline(ss, x, ',');) f.push_back(x);
        if (!line.empty() && line.back() == ',') f.emplace_back();
        if (head.empty()) {
            head = f;
            continue;
        }
        EXPECT_EQ(f.size(), head.size()) << line;
        std::map<std::string, std::string> r;
        for (std::size_t i = 0; i < head.size() && i < f.size(); ++i) r[head[i]] = f[i];
        rows.push_back(r);
    }
    return rows;
}

const std::map<std::string, std::string>& row_of(const std::vector<std::map<std::string, std::string>>& rows,
                                                 const std::string& parameter, const std::string& metric) {
    for (const auto& r : rows)
        if (r.at("parameter") == parameter && r.at("metric") == metric) return r;
    static const std::map<std::string, std::string> none;
    ADD_FAILURE() << "no sensitivity row for " << parameter << " / " << metric;
    return none;
}

double num(const std::map<std::string, std::string>& r, const std::string& k) {
    const auto it = r.find(k);
    if (it == r.end() || it->second.empty()) return std::nan("");
    return std::stod(it->second);
}

void expect_rel(double got, double want, double rel, const std::string& what) {
    EXPECT_NEAR(got, want, rel * std::max(1e-300, std::abs(want))) << what;
}

// Least squares line y = a + b x by the closed form, with the standard
// errors of a and b and the residual sum of squares.
struct Line {
    double a = 0, b = 0, se_a = 0, se_b = 0, sse = 0, sst = 0;
};
Line line_fit(const std::vector<double>& x, const std::vector<double>& y) {
    const double n = static_cast<double>(x.size());
    double xm = 0, ym = 0;
    for (std::size_t i = 0; i < x.size(); ++i) {
        xm += x[i] / n;
        ym += y[i] / n;
    }
    double sxx = 0, sxy = 0;
    for (std::size_t i = 0; i < x.size(); ++i) {
        sxx += (x[i] - xm) * (x[i] - xm);
        sxy += (x[i] - xm) * (y[i] - ym);
    }
    Line l;
    l.b = sxy / sxx;
    l.a = ym - l.b * xm;
    for (std::size_t i = 0; i < x.size(); ++i) {
        l.sse += std::pow(y[i] - l.a - l.b * x[i], 2);
        l.sst += std::pow(y[i] - ym, 2);
    }
    const double s2 = l.sse / (n - 2.0);
    l.se_b = std::sqrt(s2 / sxx);
    l.se_a = std::sqrt(s2 * (1.0 / n + xm * xm / sxx));
    return l;
}

// Two-sided Student t tail P(|T| > t) for 2 and 4 degrees of freedom
// (t = sqrt(nu) tan(theta): the density becomes a power of cos(theta)).
double t_two_sided(double t, int nu) {
    const double s = std::abs(t) / std::sqrt(t * t + nu);
    if (nu == 2) return 1.0 - s;
    if (nu == 4) return 1.0 - 1.5 * s + 0.5 * s * s * s;
    ADD_FAILURE() << "nu " << nu;
    return std::nan("");
}
// P(F > f) for F(2, d2): (1 + 2 f / d2)^(-d2 / 2).
double f_sf_d1_2(double f, double d2) { return std::pow(1.0 + 2.0 * f / d2, -0.5 * d2); }

TEST(StudyTables, LatinHypercubeTrendRowByHand) {
    const json d = {{"base_case", "cases/calibrated.json"},
                    {"design", "latin_hypercube"},
                    {"samples", 3},
                    {"sample_seed", 5},
                    {"seeds", {1, 2}},
                    {"parameters",
                     {{{"name", "shear_modulus"}, {"path", "material.shear_modulus"}, {"range", {{"min", 1e7}, {"max", 3e7}}}},
                      {{"name", "bond_radius"}, {"path", "bond.radius"}, {"range", {{"min", 0.5e-3}, {"max", 1.5e-3}}}}}}};
    const Study s = read(d);
    ASSERT_EQ(s.cases.size(), 6u);  // 3 points x 2 seeds
    // two metrics: the peak, a trend in both parameters, and the final
    // dilation, negative (a contracting sample) and falling with the modulus,
    // so the changes are taken relative to |grand mean| with their sign kept;
    // each with a seed offset that differs from point to point (so the pooled
    // scatter is not a single number)
    std::map<std::vector<double>, int> point;
    std::vector<json> results;
    std::map<std::string, std::vector<double>> y;
    for (const StudyCase& c : s.cases) {
        const int k = point.emplace(c.values, static_cast<int>(point.size())).first->second;
        const double noise = (c.seed == 1 ? 1.0 : -1.3) * (1.0 + 0.4 * k);
        y["peak_shear_force_N"].push_back(50.0 + 2e-6 * c.values[0] + 1e4 * c.values[1] + noise);
        y["final_dilation_mm"].push_back(-0.5 - 1e-8 * c.values[0] + 0.01 * noise);
        results.push_back(ok_result(json{{"peak_shear_force_N", y["peak_shear_force_N"].back()},
                                         {"final_dilation_mm", y["final_dilation_mm"].back()}},
                                    2.8e-3, 400.0));
    }
    ASSERT_EQ(point.size(), 3u);
    const test::TempDir tmp("tables_lhs");
    write_study_tables(s, results, tmp.path().string());
    const auto rows = read_csv(tmp / "sensitivity.csv");

    const double lo[] = {1e7, 0.5e-3}, hi[] = {3e7, 1.5e-3};
    for (const auto& [metric, ym] : y)
        for (std::size_t p = 0; p < 2; ++p) {
            std::vector<double> x;
            for (const StudyCase& c : s.cases) x.push_back(c.values[p]);
            const Line l = line_fit(x, ym);
            double g = 0.0;
            for (double v : ym) g += v / 6.0;
            const double at_min = l.a + l.b * lo[p], at_max = l.a + l.b * hi[p];
            // seed scatter: the two seeds of each point, pooled over the 3 points
            std::map<int, std::vector<double>> by_point;
            for (std::size_t i = 0; i < s.cases.size(); ++i) by_point[point.at(s.cases[i].values)].push_back(ym[i]);
            double ssw = 0.0;
            for (const auto& [k, v] : by_point) ssw += std::pow(v[0] - v[1], 2) / 2.0;  // 2 values: sum of squares
            const double scatter = std::sqrt(ssw / 3.0) / std::abs(g);
            const double rel = std::abs(at_max - at_min) / std::abs(g);
            const double t = l.b / l.se_b;
            const double pv = t_two_sided(t, 4);  // n - 2 = 4
            const std::string verdict = !(pv < 0.05) ? "negligible" : rel / scatter > 2.0 ? "significant" : "small";

            const auto& r = row_of(rows, s.parameters[p].name, metric);
            const std::string what = s.parameters[p].name + " / " + metric;
            EXPECT_EQ(r.at("levels"), "3") << what;
            EXPECT_EQ(r.at("seeds"), "2") << what;
            EXPECT_EQ(r.at("observations"), "6") << what;
            EXPECT_EQ(num(r, "parameter_min"), lo[p]) << what;
            EXPECT_EQ(num(r, "parameter_max"), hi[p]) << what;
            expect_rel(num(r, "mean_at_min"), at_min, 1e-9, what + " mean_at_min");
            expect_rel(num(r, "mean_at_max"), at_max, 1e-9, what + " mean_at_max");
            expect_rel(num(r, "grand_mean"), g, 1e-12, what + " grand_mean");
            expect_rel(num(r, "relative_change_pct"), 100.0 * rel, 1e-9, what + " relative_change_pct");
            expect_rel(num(r, "signed_change_pct"), 100.0 * (at_max - at_min) / std::abs(g), 1e-9, what + " signed");
            expect_rel(num(r, "seed_scatter_pct"), 100.0 * scatter, 1e-9, what + " seed_scatter_pct");
            expect_rel(num(r, "effect_to_scatter_ratio"), rel / scatter, 1e-9, what + " ratio");
            expect_rel(num(r, "f_statistic"), t * t, 1e-9, what + " f_statistic");
            expect_rel(num(r, "p_value"), pv, 1e-8, what + " p_value");
            EXPECT_EQ(r.at("verdict"), verdict) << what;
        }
    // the trend of the modulus (2e-6 per Pa over 2e7 Pa: +40 N against a
    // scatter of ~2 N) is significant, and the dilation falls with it; the
    // numbers above decide it, this pins the case
    EXPECT_EQ(row_of(rows, "shear_modulus", "peak_shear_force_N").at("verdict"), "significant");
    EXPECT_LT(num(row_of(rows, "shear_modulus", "final_dilation_mm"), "signed_change_pct"), 0.0);
}

// A fit with as many points as coefficients is not made (a quadratic through
// 3 points has R^2 = 1 whatever the data), and a fit over a design where
// another parameter moves with the fitted one carries a warning naming it.
// The Latin hypercube of 3 samples above: its two columns correlate (the
// design is random), and with one seed the quadratic has 3 points.
TEST(StudyTables, FitsWithoutDegreesOfFreedomOrWithAConfoundedParameterSaySo) {
    for (const int seeds : {1, 2}) {
        json d = {{"base_case", "cases/calibrated.json"},
                  {"design", "latin_hypercube"},
                  {"samples", 3},
                  {"sample_seed", 5},
                  {"seeds", seeds == 1 ? json{1} : json{1, 2}},
                  {"fits", {{{"parameter", "shear_modulus"}, {"metric", "peak_shear_force_N"}, {"degree", 2}}}},
                  {"parameters",
                   {{{"name", "shear_modulus"}, {"path", "material.shear_modulus"}, {"range", {{"min", 1e7}, {"max", 3e7}}}},
                    {{"name", "bond_radius"}, {"path", "bond.radius"}, {"range", {{"min", 0.5e-3}, {"max", 1.5e-3}}}}}}};
        const Study s = read(d);
        std::vector<json> results;
        std::vector<double> g, r;
        for (const StudyCase& c : s.cases) {
            results.push_back(ok_result(50.0 + 2e-6 * c.values[0] + (c.seed == 1 ? 1.0 : -1.0), 2.8e-3, 400.0));
            g.push_back(c.values[0]);
            r.push_back(c.values[1]);
        }
        const test::TempDir tmp("tables_fit_guard");
        write_study_tables(s, results, tmp.path().string());
        std::ifstream in(tmp / "fits.json");
        const json fits = json::parse(in);
        ASSERT_EQ(fits.at("fits").size(), 1u);
        const json& e = fits.at("fits")[0];
        if (seeds == 1) {
            EXPECT_TRUE(e.at("fit").is_null()) << e.dump();
            EXPECT_NE(e.at("skipped").get<std::string>().find("3 points for 3 coefficients"), std::string::npos);
        } else {
            EXPECT_FALSE(e.at("fit").is_null()) << e.dump();  // 6 points, 3 residual degrees of freedom
        }
        // the design's own correlation, by hand
        double mg = 0, mr = 0;
        for (std::size_t i = 0; i < g.size(); ++i) {
            mg += g[i] / static_cast<double>(g.size());
            mr += r[i] / static_cast<double>(r.size());
        }
        double sgr = 0, sgg = 0, srr = 0;
        for (std::size_t i = 0; i < g.size(); ++i) {
            sgr += (g[i] - mg) * (r[i] - mr);
            sgg += (g[i] - mg) * (g[i] - mg);
            srr += (r[i] - mr) * (r[i] - mr);
        }
        const double rho = sgr / std::sqrt(sgg * srr);
        ASSERT_GT(std::abs(rho), 0.5);  // -0.999 with this sample seed
        ASSERT_TRUE(e.contains("confounded_with")) << rho;
        EXPECT_EQ(e.at("confounded_with").at("parameter"), "bond_radius");
        EXPECT_NEAR(e.at("confounded_with").at("r").get<double>(), rho, 1e-12);
        EXPECT_NE(e.at("warning").get<std::string>().find("correlated"), std::string::npos);
    }
}

TEST(StudyTables, MohrCoulombLoadToStressByHand) {
    const json d = {{"base_case", "cases/calibrated.json"},
                    {"design", "grid"},
                    {"seeds", {1, 2}},
                    {"parameters", {{{"name", "normal_load"}, {"path", "protocol.normal_load"}, {"values", {200, 400, 800}}}}},
                    {"mohr_coulomb", {{"parameter", "normal_load"}}}};
    const Study s = read(d);
    ASSERT_EQ(s.cases.size(), 6u);
    // the 60 mm ring box of the base case: A = pi (0.03 m)^2
    const double area = k_pi_ * 0.03 * 0.03;
    // peaks on a line tau = c + tan(phi) sigma, c = 5 kPa, phi = 30 deg, with
    // a seed offset so that the fit has residuals and standard errors
    const double c = 5e3, tan_phi = std::tan(30.0 * k_pi_ / 180.0);
    std::vector<json> results;
    std::vector<double> sn, tau;
    for (const StudyCase& sc : s.cases) {
        const double load = sc.values[0];
        const double peak = area * (c + tan_phi * load / area) + (sc.seed == 1 ? 3.0 : -2.0) * load / 400.0;
        results.push_back(ok_result(peak, area, load));
        sn.push_back(load / area);
        tau.push_back(peak / area);
    }
    const test::TempDir tmp("tables_mc");
    write_study_tables(s, results, tmp.path().string());
    std::ifstream in(tmp / "fits.json");
    const json fits = json::parse(in);
    const json& mc = fits.at("mohr_coulomb");
    ASSERT_EQ(mc.at("normal_stress_Pa").size(), 6u);
    for (std::size_t i = 0; i < 6; ++i) {
        expect_rel(mc["normal_stress_Pa"][i].get<double>(), sn[i], 1e-15, "normal stress " + std::to_string(i));
        expect_rel(mc["peak_shear_stress_Pa"][i].get<double>(), tau[i], 1e-15, "shear stress " + std::to_string(i));
    }
    const Line l = line_fit(sn, tau);
    const json& f = mc.at("fit");
    expect_rel(f.at("cohesion_Pa").get<double>(), l.a, 1e-8, "cohesion");
    expect_rel(f.at("cohesion_se_Pa").get<double>(), l.se_a, 1e-8, "cohesion se");
    expect_rel(f.at("friction_angle_deg").get<double>(), std::atan(l.b) * 180.0 / k_pi_, 1e-10, "friction angle");
    expect_rel(f.at("friction_angle_se_deg").get<double>(), l.se_b / (1.0 + l.b * l.b) * 180.0 / k_pi_, 1e-8,
               "friction angle se");
    expect_rel(f.at("r2").get<double>(), 1.0 - l.sse / l.sst, 1e-12, "r2");
    EXPECT_EQ(f.at("n").get<int>(), 6);
    // the synthetic line is recovered up to the seed offsets
    EXPECT_NEAR(f.at("friction_angle_deg").get<double>(), 30.0, 0.1);
    EXPECT_NEAR(f.at("cohesion_Pa").get<double>(), c, 300.0);

    // results.csv: the same stresses in kPa
    const auto res = read_csv(tmp / "results.csv");
    ASSERT_EQ(res.size(), 6u);
    for (std::size_t i = 0; i < 6; ++i) {
        expect_rel(num(res[i], "normal_stress_kPa"), sn[i] * 1e-3, 1e-15, "results normal stress");
        expect_rel(num(res[i], "peak_shear_stress_kPa"), tau[i] * 1e-3, 1e-15, "results shear stress");
        EXPECT_EQ(res[i].at("status"), "ok");
    }
}

TEST(StudyTables, OneAtATimeUsesOnlyItsSweepAndOnlyFinishedCases) {
    const json d = {{"base_case", "cases/calibrated.json"},
                    {"design", "one_at_a_time"},
                    {"seeds", {1, 2}},
                    {"parameters",
                     {{{"name", "shear_modulus"}, {"path", "material.shear_modulus"}, {"values", {1e7, 1.488e7, 3e7}}},
                      {{"name", "bond_stiffness"},
                       {"paths", {"bond.normal_stiffness", "bond.shear_stiffness"}},
                       {"values", {1e6, 9.5e6}}}}}};
    const Study s = read(d);
    ASSERT_EQ(s.cases.size(), 8u);  // 4 distinct points (the base shared) x 2 seeds
    const double g_base = 1.488e7, k_base = 9.5e6;
    // metric: a modest modulus effect, a large bond-stiffness one (k = 1e6
    // removes 60 N), so the cases of the other sweep would change a row
    auto metric = [](double g, double k, std::uint64_t seed) {
        return 100.0 + 2e-6 * (g - 1e7) + (k < 5e6 ? -60.0 : 0.0) + (seed == 1 ? 1.5 : -1.0) * (1.0 + g / 3e7);
    };
    std::vector<json> results;
    for (const StudyCase& c : s.cases) {
        if (c.id == "shear_modulus=3e7_s2") {
            // failed, with a stale metric in it: the status excludes it
            results.push_back({{"status", "failed"}, {"error", "diverged"}, {"metrics", {{"peak_shear_force_N", 1e6}}}});
        } else if (c.id == "bond_stiffness=1e6_s2") {
            results.push_back(nullptr);  // not finished
        } else {
            results.push_back(ok_result(metric(c.values[0], c.values[1], c.seed), 2.8e-3, 400.0));
        }
    }
    const test::TempDir tmp("tables_oat");
    write_study_tables(s, results, tmp.path().string());
    const auto rows = read_csv(tmp / "sensitivity.csv");

    // shear_modulus: its sweep holds k at the base value; finished: 1e7 x2,
    // base x2, 3e7 seed 1 -> 5 observations, 3 levels
    {
        std::map<double, std::vector<double>> lv;
        for (std::size_t i = 0; i < s.cases.size(); ++i) {
            const StudyCase& c = s.cases[i];
            if (c.values[1] != k_base || !results[i].is_object() || results[i]["status"] != "ok") continue;
            lv[c.values[0]].push_back(metric(c.values[0], c.values[1], c.seed));
        }
        ASSERT_EQ(lv.size(), 3u);
        double n = 0, g = 0;
        for (const auto& [x, v] : lv)
            for (double y : v) {
                g += y;
                ++n;
            }
        g /= n;
        ASSERT_EQ(n, 5.0);
        double ssb = 0, ssw = 0;
        std::map<double, double> mean;
        for (const auto& [x, v] : lv) {
            double m = 0;
            for (double y : v) m += y / static_cast<double>(v.size());
            mean[x] = m;
            ssb += static_cast<double>(v.size()) * (m - g) * (m - g);
            for (double y : v) ssw += (y - m) * (y - m);
        }
        const double f = (ssb / 2.0) / (ssw / 2.0);  // k - 1 = 2, N - k = 2
        const auto& r = row_of(rows, "shear_modulus", "peak_shear_force_N");
        EXPECT_EQ(r.at("levels"), "3");
        EXPECT_EQ(r.at("observations"), "5");
        EXPECT_EQ(r.at("cases_failed"), "1");   // 3e7 at seed 2
        EXPECT_EQ(r.at("cases_missing"), "0");
        expect_rel(num(r, "grand_mean"), g, 1e-12, "grand mean");
        expect_rel(num(r, "mean_at_min"), mean.at(1e7), 1e-12, "mean at 1e7");
        expect_rel(num(r, "mean_at_max"), mean.at(3e7), 1e-12, "mean at 3e7");
        expect_rel(num(r, "f_statistic"), f, 1e-9, "F");
        expect_rel(num(r, "p_value"), f_sf_d1_2(f, 2.0), 1e-8, "p");
    }
    // bond_stiffness: its sweep holds the modulus at the base value; finished:
    // 1e6 seed 1, base x2 -> 3 observations, 2 levels
    {
        std::vector<double> at_k, at_base;
        for (std::size_t i = 0; i < s.cases.size(); ++i) {
            const StudyCase& c = s.cases[i];
            if (c.values[0] != g_base || !results[i].is_object() || results[i]["status"] != "ok") continue;
            (c.values[1] == k_base ? at_base : at_k).push_back(metric(c.values[0], c.values[1], c.seed));
        }
        ASSERT_EQ(at_k.size(), 1u);
        ASSERT_EQ(at_base.size(), 2u);
        const double m0 = at_k[0], m1 = 0.5 * (at_base[0] + at_base[1]);
        const double g = (at_k[0] + at_base[0] + at_base[1]) / 3.0;
        const double ssb = std::pow(m0 - g, 2) + 2.0 * std::pow(m1 - g, 2);
        const double ssw = std::pow(at_base[0] - at_base[1], 2) / 2.0;
        const double f = ssb / (ssw / 1.0);  // k - 1 = 1, N - k = 1
        const auto& r = row_of(rows, "bond_stiffness", "peak_shear_force_N");
        EXPECT_EQ(r.at("levels"), "2");
        EXPECT_EQ(r.at("observations"), "3");
        EXPECT_EQ(r.at("cases_failed"), "0");
        EXPECT_EQ(r.at("cases_missing"), "1");  // 1e6 at seed 2
        expect_rel(num(r, "grand_mean"), g, 1e-12, "grand mean");
        expect_rel(num(r, "mean_at_min"), m0, 1e-12, "mean at 1e6");
        expect_rel(num(r, "mean_at_max"), m1, 1e-12, "mean at base");
        expect_rel(num(r, "f_statistic"), f, 1e-9, "F");
        // F(1, 1) = t^2 with one degree of freedom: P = 1 - 2/pi atan(sqrt(F))
        expect_rel(num(r, "p_value"), 1.0 - 2.0 / k_pi_ * std::atan(std::sqrt(f)), 1e-8, "p");
    }
    // the default fit (quadratic peak against the parameter with >= 3 values)
    // takes the same cases: the modulus sweep's five
    std::ifstream in(tmp / "fits.json");
    const json fits = json::parse(in);
    ASSERT_EQ(fits.at("fits").size(), 1u);
    std::vector<double> x = fits["fits"][0].at("x").get<std::vector<double>>();
    std::sort(x.begin(), x.end());
    EXPECT_EQ(x, (std::vector<double>{1e7, 1e7, 1.488e7, 1.488e7, 3e7}));
    // results.csv names every case's state
    const auto res = read_csv(tmp / "results.csv");
    ASSERT_EQ(res.size(), 8u);
    std::map<std::string, std::string> status;
    for (const auto& r : res) status[r.at("case_id")] = r.at("status");
    EXPECT_EQ(status.at("shear_modulus=3e7_s2"), "failed");
    EXPECT_EQ(status.at("bond_stiffness=1e6_s2"), "missing");
    EXPECT_EQ(status.at("base_s1"), "ok");
}

}  // namespace
}  // namespace shearlab
