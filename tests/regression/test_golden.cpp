// Golden regression (STYLE.md 2.7 item 3, after the LAMMPS force-style YAML
// files): a small random packing of ~100 spheres in a cylinder, run for a
// fixed number of steps; the forces, torques, positions and velocities are
// compared with data/golden/settle_small.json, which stores the set-up, the
// initial state, the reference values and the tolerance `epsilon`.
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
