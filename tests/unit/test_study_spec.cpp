// Study definitions: expansion of the designs into cases, tied parameters,
// de-duplication of the base point, and bad input rejected with the study file
// and the JSON path before any case runs.
#include <gtest/gtest.h>

#include <set>
#include <string>

#include "study/io/json_reader.hpp"
#include "study/io/study_definition.hpp"

namespace shearlab {
namespace {

const std::string k_data = SHEARLAB_DATA_DIR;

nlohmann::json oat() {
    return nlohmann::json::parse(R"({
      "base_case": "cases/calibrated.json",
      "design": "one_at_a_time",
      "seeds": [1, 2],
      "parameters": [
        {"name": "shear_modulus", "path": "material.shear_modulus", "values": [1e7, 1.488e7, 3e7]},
        {"name": "bond_stiffness", "paths": ["bond.normal_stiffness", "bond.shear_stiffness"],
         "values": [1e6, 9.5e6]}
      ]})");
}

Study read(const nlohmann::json& d) { return read_study(d, "study.json", k_data); }

// The error names the study file and the JSON path, and says what was expected.
void expect_error(const nlohmann::json& d, const std::string& path, const std::string& words) {
    try {
        (void)read(d);
        FAIL() << "no error; expected one at " << path;
    } catch (const SpecError& e) {
        EXPECT_EQ(e.file(), "study.json") << e.what();
        EXPECT_EQ(e.path(), path) << e.what();
        EXPECT_NE(std::string(e.what()).find(words), std::string::npos) << e.what();
    }
}

TEST(StudySpec, OneAtATimeHoldsTheOthersAtBaseAndRunsTheBasePointOnce) {
    const Study s = read(oat());
    // 3 + 2 points, of which two are the base case (1.488e7 and 9.5e6): 4 distinct, x 2 seeds
    ASSERT_EQ(s.cases.size(), 8u);
    std::set<std::string> ids;
    for (const StudyCase& c : s.cases) ids.insert(c.id);
    EXPECT_EQ(ids.size(), 8u);
    EXPECT_TRUE(ids.count("base_s1"));
    EXPECT_TRUE(ids.count("shear_modulus=3e7_s2"));
    EXPECT_TRUE(ids.count("bond_stiffness=1e6_s1"));
    for (const StudyCase& c : s.cases) {
        if (c.id == "base_s1") {
            EXPECT_EQ(c.sweeps, (std::vector<std::string>{"shear_modulus", "bond_stiffness"}));
            EXPECT_EQ(c.values, (std::vector<double>{1.488e7, 9.5e6}));
        }
        if (c.id == "bond_stiffness=1e6_s1") {
            // tied: both stiffnesses set; the other parameter at its base value
            EXPECT_EQ(c.doc["bond"]["normal_stiffness"], 1e6);
            EXPECT_EQ(c.doc["bond"]["shear_stiffness"], 1e6);
            EXPECT_EQ(c.doc["material"]["shear_modulus"], 1.488e7);
            EXPECT_EQ(c.doc["sample"]["seed"], 1);
            EXPECT_EQ(c.sweeps, std::vector<std::string>{"bond_stiffness"});
        }
    }
    EXPECT_EQ(s.parameter("shear_modulus").column(), "shear_modulus_Pa");
    EXPECT_EQ(s.parameter("bond_stiffness").column(), "bond_stiffness_N_per_m3");
    // default fits: quadratic peak force for each parameter with >= 3 values
    ASSERT_EQ(s.fits.size(), 1u);
    EXPECT_EQ(s.fits[0].parameter, "shear_modulus");
}

TEST(StudySpec, GridRangesAndLatinHypercube) {
    nlohmann::json d = oat();
    d["design"] = "grid";
    d["parameters"][0].erase("values");
    d["parameters"][0]["range"] = {{"min", 1e6}, {"max", 1e8}, {"count", 3}, {"spacing", "log"}};
    const Study g = read(d);
    ASSERT_EQ(g.cases.size(), 3u * 2u * 2u);
    EXPECT_NEAR(g.parameters[0].values[1], 1e7, 1e7 * 1e-12);  // exp(log) round-off

    nlohmann::json l = oat();
    l["design"] = "latin_hypercube";
    l["samples"] = 10;
    l["sample_seed"] = 3;
    for (auto& p : l["parameters"]) p.erase("values");
    l["parameters"][0]["range"] = {{"min", 1e6}, {"max", 1e8}};
    l["parameters"][0]["spacing"] = "log";
    l["parameters"][1]["range"] = {{"min", 1e6}, {"max", 2e6}};
    const Study h = read(l);
    ASSERT_EQ(h.cases.size(), 20u);
    // one sample in each of the 10 equal strata of every parameter (log strata for G)
    for (std::size_t p = 0; p < 2; ++p) {
        std::set<int> strata;
        for (std::size_t k = 0; k < 10; ++k) {
            const double v = h.cases[k].values[p];
            const double t = p == 0 ? std::log(v / 1e6) / std::log(100.0) : (v - 1e6) / 1e6;
            strata.insert(static_cast<int>(t * 10.0));
        }
        EXPECT_EQ(strata.size(), 10u) << p;
    }
    // the same sample_seed gives the same design
    EXPECT_EQ(read(l).cases[3].values, h.cases[3].values);
}

TEST(StudySpec, BadInputNamesTheFileAndJsonPathBeforeAnyCaseRuns) {
    {  // unknown case path
        nlohmann::json d = oat();
        d["parameters"][0]["path"] = "material.shear_modulu";
        d["parameters"][0]["unit"] = "Pa";
        d["design"] = "grid";
        expect_error(d, "/parameters/0/path", "shear_modulu");
    }
    {  // a path the base case lacks in a one-at-a-time study
        nlohmann::json d = oat();
        d["parameters"][0]["path"] = "protocol.settle_friction";  // a key of the case, not in this one
        d["parameters"][0]["unit"] = "-";
        d["parameters"][0]["values"] = {0.3, 0.5};
        expect_error(d, "/parameters/0/path", "base case");
    }
    {  // a fit of a higher degree than the design's distinct values allow (3 moduli)
        nlohmann::json d = oat();
        d["fits"] = {{{"parameter", "shear_modulus"}, {"metric", "peak_shear_force_N"}, {"degree", 3}}};
        expect_error(d, "/fits/0/degree", "at least 4 distinct values of 'shear_modulus'");
        d["fits"][0]["degree"] = 2;
        EXPECT_NO_THROW((void)read(d));
    }
    {  // a force at a displacement beyond every case's travel (15 mm)
        nlohmann::json d = oat();
        d["metrics"] = {{"force_at", {0.005, 0.05}}};
        expect_error(d, "/metrics/force_at/1", "within the shortest travel of the cases (15 mm");
        d["metrics"]["force_at"] = {0.005, 0.015};
        EXPECT_NO_THROW((void)read(d));
    }
    {  // the default distances (5, 10 mm) beyond a shorter travel are left out, not empty columns
        nlohmann::json d = oat();
        EXPECT_EQ(read(d).metrics.force_at_m, (std::vector<double>{0.005, 0.010}));
        d["set"] = {{"protocol.max_displacement", 0.006}};
        EXPECT_EQ(read(d).metrics.force_at_m, (std::vector<double>{0.005}));
        d["set"] = {{"protocol.max_displacement", 0.002}};
        EXPECT_TRUE(read(d).metrics.force_at_m.empty());
    }
    {  // a base case that is a study file
        nlohmann::json d = oat();
        d["base_case"] = "studies/table2.json";
        expect_error(d, "/base_case", "expected a shear case file");
    }
    {  // empty value list
        nlohmann::json d = oat();
        d["parameters"][1]["values"] = nlohmann::json::array();
        expect_error(d, "/parameters/1/values", "at least 1");
    }
    {  // a value of the wrong type
        nlohmann::json d = oat();
        d["parameters"][0]["values"][1] = "2e7";
        expect_error(d, "/parameters/0/values/1", "number");
    }
    {  // out of range for the case: Poisson ratio 0.7
        nlohmann::json d = oat();
        d["parameters"].push_back({{"name", "nu"}, {"path", "material.poisson_ratio"}, {"values", {0.25, 0.7}}});
        expect_error(d, "/parameters/2/values/1", "(-1, 0.5)");
    }
    {  // negative bond radius
        nlohmann::json d = oat();
        d["parameters"].push_back({{"name", "rb"}, {"path", "bond.radius"}, {"values", {-1e-3}}});
        expect_error(d, "/parameters/2/values/0", "> 0");
    }
    {  // unknown key in the study
        nlohmann::json d = oat();
        d["seed"] = 3;
        expect_error(d, "/seed", "did you mean 'seeds'");
    }
    {  // a path without a known unit needs one
        nlohmann::json d = oat();
        d["parameters"][0]["path"] = "protocol.load_tolerance";
        d["design"] = "grid";
        expect_error(d, "/parameters/0/unit", "unit");
    }
    {  // fit of an unknown metric
        nlohmann::json d = oat();
        d["fits"] = {{{"parameter", "shear_modulus"}, {"metric", "peak_force"}}};
        expect_error(d, "/fits/0/metric", "peak_shear_force_N");
    }
    {  // duplicate values, repeated seeds, bad design
        nlohmann::json d = oat();
        d["parameters"][0]["values"] = {1e7, 1e7};
        expect_error(d, "/parameters/0/values/1", "distinct");
        d = oat();
        d["seeds"] = {1, 1};
        expect_error(d, "/seeds/1", "distinct");
        d = oat();
        d["design"] = "random";
        expect_error(d, "/design", "one_at_a_time");
    }
    {  // two values that name their cases alike, a unit that is not the key's,
       // a misspelt path without a unit, "set" of a swept key or of the seed,
       // a force_at distance twice
        nlohmann::json d = oat();
        d["parameters"][0]["values"] = {1e7, 1.0000001e7};
        expect_error(d, "/parameters/0/values/1", "both \"1e7\"");
        d = oat();
        d["parameters"][0]["unit"] = "MPa";
        expect_error(d, "/parameters/0/unit", "is in Pa, got \"MPa\"");
        d = oat();
        d["parameters"][0]["path"] = "material.shear_modulis";
        expect_error(d, "/parameters/0/path", "expected a number key of the shear case");
        d = oat();
        d["design"] = "grid";  // (one at a time holds a parameter at the value "set" gives)
        d["set"] = {{"material.shear_modulus", 2e7}};
        expect_error(d, "/set/material.shear_modulus", "swept by /parameters");
        d["design"] = "one_at_a_time";
        EXPECT_EQ(read(d).parameters[0].base, 2e7);
        d = oat();
        d["set"] = {{"sample.seed", 7}};
        expect_error(d, "/set/sample.seed", "set by \"seeds\"");
        d.erase("seeds");  // with repetitions it is the first seed
        d["repetitions"] = 2;
        EXPECT_EQ(read(d).seeds, (std::vector<std::uint64_t>{7, 8}));
        d = oat();
        d["metrics"] = {{"force_at", {0.002, 0.002}}};
        expect_error(d, "/metrics/force_at/1", "a distance not given before");
    }
    {  // Mohr-Coulomb must name the normal-load parameter
        nlohmann::json d = oat();
        d["mohr_coulomb"] = {{"parameter", "shear_modulus"}};
        expect_error(d, "/mohr_coulomb/parameter", "protocol.normal_load");
    }
    {  // the verdict's options: alpha in (0, 1), min_ratio >= 0, nothing else
        nlohmann::json d = oat();
        d["sensitivity"] = {{"alpha", 0.01}, {"min_ratio", 0.0}};
        const Study s = read(d);
        EXPECT_EQ(s.alpha, 0.01);
        EXPECT_EQ(s.min_ratio, 0.0);
        EXPECT_EQ(read(oat()).min_ratio, 2.0);
        d["sensitivity"] = {{"min_ratio", -1.0}};
        expect_error(d, "/sensitivity/min_ratio", ">= 0");
        d["sensitivity"] = {{"min_ratio", "two"}};
        expect_error(d, "/sensitivity/min_ratio", "number");
        d["sensitivity"] = {{"minratio", 1.0}};
        expect_error(d, "/sensitivity/minratio", "min_ratio");
    }
}

TEST(StudySpec, ShippedStudiesRead) {
    const Study t = load_study(k_data + "/studies/table2.json");
    // 6 + 5 + 3 + 5 + 5 values with the base point in four sweeps: 21 distinct, x 16 seeds
    EXPECT_EQ(t.cases.size(), 336u);
    const Study m = load_study(k_data + "/studies/mohr_coulomb.json");
    EXPECT_EQ(m.cases.size(), 12u);
    EXPECT_EQ(m.mohr_coulomb_parameter, "normal_load");
    EXPECT_EQ(load_study(k_data + "/studies/tiny.json").cases.size(), 4u);
    // the resolved study reads back to the same cases (what `study collect` relies on)
    const Study r = study_from_resolved(t.resolved(), "study.json");
    ASSERT_EQ(r.cases.size(), t.cases.size());
    for (std::size_t i = 0; i < r.cases.size(); ++i) {
        EXPECT_EQ(r.cases[i].id, t.cases[i].id);
        EXPECT_EQ(r.cases[i].key, t.cases[i].key);
    }
}

}  // namespace
}  // namespace shearlab
