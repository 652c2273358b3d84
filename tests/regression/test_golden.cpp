// Golden regression (STYLE.md 2.7 item 3, after the LAMMPS force-style YAML
// files): a small random packing of ~100 spheres in a cylinder, run for a
// fixed number of steps; the forces, torques, positions and velocities are
// compared with data/golden/settle_small.json, which stores the set-up, the
// initial state, the reference values and the tolerance `epsilon`. The cases
// of golden_cases.hpp (bonds, the linear law, the servo-driven lid, a short
// shear curve) are compared the same way with data/golden/<case>.json.
//
// Regenerate (only when a change of the results is intended and understood):
//     scripts/regen_golden.sh
// which runs tests/tools/regen_golden (never this test); see data/golden/README.md.
//
// Comparison: every component must satisfy |a - a_ref| <= epsilon * scale, with
// scale the largest |component| of that field in the reference (a normwise
// relative error, so near-zero components do not need a floor).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <fstream>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "tests/regression/golden_case.hpp"
#include "tests/regression/golden_cases.hpp"

namespace shearlab {
namespace {

using nlohmann::json;
using namespace golden;

const std::string k_golden = std::string(SHEARLAB_DATA_DIR) + "/golden/settle_small.json";

// Largest |component| of columns 1..3 of a table.
double scale_of(const json& table) {
    double s = 0.0;
    for (const json& row : table)
        for (int c = 1; c <= 3; ++c) s = std::max(s, std::abs(row.at(c).get<double>()));
    return s;
}

void expect_table(const std::string& what, const json& got, const json& ref, double eps) {
    ASSERT_EQ(got.size(), ref.size()) << what;
    const double scale = scale_of(ref);
    ASSERT_GT(scale, 0.0) << what << ": reference is all zero";
    double worst = 0.0;
    int failures = 0;
    for (std::size_t k = 0; k < ref.size(); ++k) {
        ASSERT_EQ(got[k].at(0), ref[k].at(0)) << what << " row " << k << ": id / name";
        for (int c = 1; c <= 3; ++c) {
            const double d = std::abs(got[k].at(c).get<double>() - ref[k].at(c).get<double>());
            worst = std::max(worst, d / scale);
            if (d > eps * scale && failures++ < 5)
                ADD_FAILURE() << what << ", id " << ref[k].at(0) << ", component " << c - 1 << ": got "
                              << got[k].at(c) << ", reference " << ref[k].at(c) << " (|diff| / scale = " << d / scale
                              << " > epsilon " << eps << ")";
        }
    }
    std::ostringstream os;
    os << worst;
    ::testing::Test::RecordProperty(what + "_max_rel_diff", os.str());
}

TEST(Golden, SettleSmallMatchesReference) {
    // Regeneration is never a test run: a set SHEARLAB_REGEN_GOLDEN (a leaked
    // variable, an old script) fails here instead of skipping or writing.
    const char* regen = std::getenv("SHEARLAB_REGEN_GOLDEN");
    ASSERT_EQ(regen, nullptr) << "SHEARLAB_REGEN_GOLDEN is set: the golden file is regenerated only by "
                                 "scripts/regen_golden.sh (tests/tools/regen_golden.cpp), never by the test";
    std::ifstream in(k_golden);
    ASSERT_TRUE(in) << k_golden << ": missing; run scripts/regen_golden.sh";
    const json doc = json::parse(in);
    const double eps = doc.at("epsilon");
    ASSERT_GT(eps, 0.0);
    const Result r = run(doc.at("setup"), doc.at("particles"));
    EXPECT_EQ(r.contacts, doc.at("contacts_at_end").get<std::size_t>());
    EXPECT_EQ(r.rebuilds, doc.at("rebuilds").get<std::size_t>());
    expect_table("init_forces", r.init_forces, doc.at("init_forces_N"), eps);
    expect_table("run_forces", r.run_forces, doc.at("run_forces_N"), eps);
    expect_table("run_torques", r.run_torques, doc.at("run_torques_N_m"), eps);
    expect_table("run_positions", r.run_positions, doc.at("run_positions_m"), eps);
    expect_table("run_velocities", r.run_velocities, doc.at("run_velocities_m_per_s"), eps);
    expect_table("run_angular_velocities", r.run_angular_velocities, doc.at("run_angular_velocities_rad_per_s"), eps);
    expect_table("wall_forces", r.wall_forces, doc.at("wall_forces_N"), eps);
}

// The reference must describe a run that exercises the contact law: contacts
// with other particles and both walls, and neighbour rebuilds.
TEST(Golden, ReferenceIsNonTrivial) {
    std::ifstream in(k_golden);
    ASSERT_TRUE(in) << k_golden << ": missing; run scripts/regen_golden.sh";
    const json doc = json::parse(in);
    EXPECT_GE(doc.at("contacts_at_end").get<std::size_t>(), 30u);
    EXPECT_GE(doc.at("rebuilds").get<std::size_t>(), 3u);
    for (const json& w : doc.at("wall_forces_N"))
        EXPECT_GT(std::abs(w.at(1).get<double>()) + std::abs(w.at(2).get<double>()) + std::abs(w.at(3).get<double>()),
                  0.0)
            << "wall " << w.at(0) << " never touched";
}

}  // namespace
}  // namespace shearlab

namespace shearlab {
namespace {

using nlohmann::json;
using namespace golden;

json read_reference(const std::string& name) {
    const std::string path = std::string(SHEARLAB_DATA_DIR) + "/golden/" + name + ".json";
    std::ifstream in(path);
    EXPECT_TRUE(in) << path << ": missing; run scripts/regen_golden.sh";
    return in ? json::parse(in) : json();
}

// A case of golden_cases.hpp against its file: the exact values equal, every
// table within epsilon of its reference (scale per table or per column).
void expect_case_matches(const std::string& name) {
    const char* regen = std::getenv("SHEARLAB_REGEN_GOLDEN");
    ASSERT_EQ(regen, nullptr) << "SHEARLAB_REGEN_GOLDEN is set: the golden files are regenerated only by "
                                 "scripts/regen_golden.sh (tests/tools/regen_golden.cpp), never by the test";
    const Case* c = find_case(name);
    ASSERT_NE(c, nullptr) << name;
    const json doc = read_reference(name);
    ASSERT_TRUE(doc.is_object()) << name;
    const double eps = doc.at("epsilon");
    // the tolerance is the case's (golden_cases.hpp), not whatever the file says
    ASSERT_EQ(eps, c->epsilon) << name << ": the file's epsilon differs from the case's";
    const Outcome o = c->run(doc.at("setup"), doc.at("initial"));
    const json& exact = doc.at("exact");
    EXPECT_EQ(o.exact.size(), exact.size()) << name << ": exact values " << o.exact.dump();
    for (const auto& [key, value] : exact.items()) EXPECT_EQ(o.exact.value(key, json()), value) << name << ": " << key;
    const json& tables = doc.at("tables");
    EXPECT_EQ(o.tables.size(), tables.size()) << name;
    for (const auto& [tname, t] : o.tables) {
        ASSERT_TRUE(tables.contains(tname)) << name << ": table " << tname << " not in the file";
        const json& ref = tables.at(tname);
        EXPECT_EQ(json(t.columns), ref.at("columns")) << name << ": " << tname;
        EXPECT_EQ(t.per_column, ref.at("scale") == "column") << name << ": " << tname;
        const json& rows = ref.at("rows");
        ASSERT_EQ(t.rows.size(), rows.size()) << name << ": " << tname;
        const std::size_t nc = t.columns.size();
        std::vector<double> scale(nc, 0.0);
        double all = 0.0;
        for (const json& row : rows)
            for (std::size_t k = 0; k < nc; ++k) {
                scale[k] = std::max(scale[k], std::abs(row.at(k + 1).get<double>()));
                all = std::max(all, scale[k]);
            }
        double worst = 0.0;
        int failures = 0;
        for (std::size_t r = 0; r < rows.size(); ++r) {
            ASSERT_EQ(t.rows[r].at(0), rows[r].at(0)) << name << ": " << tname << " row " << r << ": key";
            for (std::size_t k = 0; k < nc; ++k) {
                const double sc = ref.at("scale") == "column" ? scale[k] : all;
                const double got = t.rows[r].at(k + 1), want = rows[r].at(k + 1);
                const double d = std::abs(got - want);
                if (sc > 0.0) worst = std::max(worst, d / sc);
                if ((sc > 0.0 ? d > eps * sc : d > 0.0) && failures++ < 5)
                    ADD_FAILURE() << name << ": " << tname << ", " << rows[r].at(0) << ", " << t.columns[k] << ": got "
                                  << got << ", reference " << want << " (|diff| / scale = " << d / sc << " > epsilon "
                                  << eps << ")";
            }
        }
        std::ostringstream os;
        os << worst;
        ::testing::Test::RecordProperty(name + "_" + tname + "_max_rel_diff", os.str());
    }
}

TEST(Golden, BondedBlockMatchesReference) { expect_case_matches("bonded_block"); }
TEST(Golden, LinearSettleMatchesReference) { expect_case_matches("linear_settle"); }
TEST(Golden, ServoLidMatchesReference) { expect_case_matches("servo_lid"); }
TEST(Golden, ShearCurveMatchesReference) { expect_case_matches("shear_curve"); }

double column_max_abs(const json& table, std::size_t col) {
    double m = 0.0;
    for (const json& row : table.at("rows")) m = std::max(m, std::abs(row.at(col + 1).get<double>()));
    return m;
}

// Each file must describe a run that exercises what it is there for, and its
// epsilon must stand well above the round-off amplification it recorded.
TEST(Golden, CaseReferencesAreNonTrivial) {
    for (const Case& c : cases()) {
        const json doc = read_reference(c.name);
        ASSERT_TRUE(doc.is_object()) << c.name;
        double sensitivity = 0.0;
        for (const auto& [k, v] : doc.at("ulp_sensitivity").items())
            if (v.is_number()) sensitivity = std::max(sensitivity, v.get<double>());
        EXPECT_TRUE(doc["ulp_sensitivity"].value("exact_values_unchanged", false)) << c.name;
        EXPECT_LT(20.0 * sensitivity, doc.at("epsilon").get<double>()) << c.name << ": one ulp moves it by " << sensitivity;
    }
    {  // bonds: some, not all, broke; the floor was hit
        const json d = read_reference("bonded_block");
        const auto& e = d.at("exact");
        EXPECT_GT(e.at("bonds_broken").get<int>(), 0);
        EXPECT_LT(e.at("bonds_broken").get<int>(), e.at("bonds_total").get<int>());
        EXPECT_GE(e.at("bonds_total").get<int>(), 60);
        EXPECT_GT(column_max_abs(d["tables"]["floor_force_N"], 2), 1.0);  // N, the impact
    }
    {  // the linear law: contacts with each other and the floor at the end (the
       // cylinder's, overlapped at t = 0, are in the initial forces)
        const json d = read_reference("linear_settle");
        EXPECT_EQ(d["setup"]["law"]["normal"], "linear");
        EXPECT_GE(d["exact"].at("contacts_at_end").get<int>(), 30);
        EXPECT_GT(column_max_abs(d["tables"]["init_forces_N"], 0), 0.0);
        const json& floor = d["tables"]["wall_forces_N"]["rows"][0];
        EXPECT_EQ(floor.at(0), "bottom");
        EXPECT_LT(floor.at(3).get<double>(), 0.0);  // the spheres press on it
    }
    {  // the servo: the lid moved down, ends within 1 % of the target, off its velocity cap
        const json d = read_reference("servo_lid");
        const json& rows = d["tables"]["lid"]["rows"];
        const double target = d["setup"]["normal_load_N"], cap = d["setup"]["servo"]["max_velocity_m_per_s"];
        EXPECT_LT(rows.back().at(1).get<double>(), rows.front().at(1).get<double>());
        EXPECT_NEAR(rows.back().at(2).get<double>(), target, 0.01 * target);
        EXPECT_LT(std::abs(rows.back().at(4).get<double>()), 0.5 * cap);
        EXPECT_GT(std::abs(rows.front().at(4).get<double>()), 0.99 * cap);  // it started at the cap
    }
    {  // the shear curve: the ring moved, every wall force took part, the servo held the load
        const json d = read_reference("shear_curve");
        const json& t = d["tables"]["curve"];
        const json& rows = t.at("rows");
        const double travel = d["setup"]["shear_speed_m_per_s"].get<double>() * d["setup"]["dt_s"].get<double>() *
                              d["setup"]["record_steps"].get<double>() * d["setup"]["records"].get<double>();
        EXPECT_NEAR(rows.back().at(1).get<double>(), travel, 1e-9);
        for (std::size_t k = 1; k <= 4; ++k) EXPECT_GT(column_max_abs(t, k), 0.1) << t["columns"][k];
        const double target = d["setup"]["normal_load_N"];
        for (std::size_t r = rows.size() / 2; r < rows.size(); ++r)
            EXPECT_NEAR(rows[r].at(6).get<double>(), target, 0.05 * target) << "record " << r + 1;
    }
}

}  // namespace
}  // namespace shearlab
