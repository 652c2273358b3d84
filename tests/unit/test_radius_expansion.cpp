// The pieces of the radius expansion preparation that need no simulation
// (study/protocol/radius_expansion.hpp): the sphere-in-box volume its solid
// fraction is measured with, against closed forms; the validation of
// /sample/preparation; the packing key's preparation parameters.
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <string>
#include <utility>
#include <vector>

#include <nlohmann/json.hpp>

#include "study/io/json_reader.hpp"
#include "study/io/shear_case.hpp"
#include "study/protocol/packing.hpp"
#include "study/protocol/radius_expansion.hpp"

namespace shearlab {
namespace {

constexpr double k_pi = std::numbers::pi;

// Closed forms: the whole sphere, a half (the box face through the centre), a
// cap of height h = r/2 (pi h^2 (3r - h) / 3), an octant (a corner of the box
// at the centre), a quarter (an edge), a sphere outside. The documented
// accuracy of the quadrature is 1e-3 of the sphere's volume; the cap's and
// the corner's kinks are where the midpoint rule is least accurate.
TEST(RadiusExpansion, SphereVolumeInBoxMatchesClosedForms) {
    const double r = 2e-3, v = 4.0 / 3.0 * k_pi * r * r * r;
    const Vec3 lo(-1e-2, -1e-2, -1e-2), hi(1e-2, 1e-2, 1e-2);
    EXPECT_DOUBLE_EQ(sphere_volume_in_box(Vec3::Zero(), r, lo, hi), v);
    EXPECT_EQ(sphere_volume_in_box(Vec3(0.02, 0, 0), r, lo, hi), 0.0);
    EXPECT_NEAR(sphere_volume_in_box(Vec3(0, 0, 1e-2), r, lo, hi), 0.5 * v, 1e-3 * v);
    const double h = 0.5 * r;
    EXPECT_NEAR(sphere_volume_in_box(Vec3(0, 1e-2 + r - h, 0), r, lo, hi), k_pi * h * h * (3 * r - h) / 3.0, 1e-3 * v);
    EXPECT_NEAR(sphere_volume_in_box(Vec3(1e-2, 1e-2, 0), r, lo, hi), 0.25 * v, 1e-3 * v);
    EXPECT_NEAR(sphere_volume_in_box(Vec3(1e-2, -1e-2, 1e-2), r, lo, hi), 0.125 * v, 1e-3 * v);
}

// A simple cubic lattice of touching spheres fills pi/6 of any box made of
// whole cells, whatever the cut through the spheres.
TEST(RadiusExpansion, SolidFractionOfACubicLatticeIsPiOverSix) {
    const double r = 1e-3;
    std::vector<SphereRow> rows;
    for (int i = 0; i < 12; ++i)
        for (int j = 0; j < 12; ++j)
            for (int k = 0; k < 12; ++k)
                rows.push_back({static_cast<std::int64_t>(rows.size() + 1), r, Vec3(i, j, k) * 2 * r});
    // cells [2r a, 2r b] shifted by r: centred on lattice points' midplanes
    const Vec3 lo = Vec3::Constant(3 * r), hi = Vec3::Constant(19 * r);
    EXPECT_NEAR(solid_fraction_in_box(rows, lo, hi), k_pi / 6.0, 1e-4);
}

nlohmann::json enschede() { return load_json_file(std::string(SHEARLAB_DATA_DIR) + "/cases/enschede_sand.json"); }

nlohmann::json expanded(double target) {
    nlohmann::json d = enschede();
    d["sample"].erase("solid_fraction_guess");
    d["sample"]["preparation"] = {{"method", "radius_expansion"}, {"target_solid_fraction", target}};
    return d;
}

std::string error_of(const nlohmann::json& d) {
    try {
        (void)read_shear_case(d, "case.json");
    } catch (const SpecError& e) {
        return e.what();
    }
    return "";
}

TEST(RadiusExpansion, PreparationIsValidated) {
    const ShearCase ok = read_shear_case(expanded(0.62), "case.json");
    EXPECT_EQ(ok.sample.preparation.method, SamplePreparation::Method::radius_expansion);
    EXPECT_DOUBLE_EQ(ok.sample.preparation.target_solid_fraction, 0.62);
    EXPECT_TRUE(ok.warnings.empty());
    // the default, and an explicit gravity, are gravity
    EXPECT_EQ(read_shear_case(enschede(), "case.json").sample.preparation.method, SamplePreparation::Method::gravity);

    std::string e = error_of(expanded(0.8));
    EXPECT_NE(e.find("case.json"), std::string::npos) << e;
    EXPECT_NE(e.find("/sample/preparation/target_solid_fraction"), std::string::npos) << e;
    EXPECT_NE(e.find("0.74"), std::string::npos) << e;
    nlohmann::json d = expanded(0.62);
    d["sample"]["preparation"].erase("target_solid_fraction");
    EXPECT_NE(error_of(d).find("/sample/preparation/target_solid_fraction"), std::string::npos) << error_of(d);
    d = expanded(0.62);
    d["sample"]["preparation"]["method"] = "pluviation";
    EXPECT_NE(error_of(d).find("/sample/preparation/method"), std::string::npos) << error_of(d);
    d = expanded(0.62);
    d["sample"]["preparation"]["targt_solid_fraction"] = 0.6;
    EXPECT_NE(error_of(d).find("targt_solid_fraction"), std::string::npos) << error_of(d);
    d = expanded(0.62);
    d["sample"]["preparation"]["friction"] = -0.1;
    EXPECT_NE(error_of(d).find("/sample/preparation/friction"), std::string::npos) << error_of(d);
    // a gravity deposit uses none of the growth's keys: one given is an error
    d = enschede();
    d["sample"]["preparation"] = {{"method", "gravity"}, {"target_solid_fraction", 0.6}};
    EXPECT_NE(error_of(d).find("target_solid_fraction"), std::string::npos) << error_of(d);
    // the growth fills the box to the specimen height: a count is refused
    d = expanded(0.62);
    d["sample"].erase("height");
    d["sample"]["count"] = 1000;
    e = error_of(d);
    EXPECT_NE(e.find("/sample/preparation"), std::string::npos) << e;
    EXPECT_NE(e.find("/sample/height"), std::string::npos) << e;
    // solid_fraction_guess has no use: said, not ignored
    d = expanded(0.62);
    d["sample"]["solid_fraction_guess"] = 0.6;
    const ShearCase w = read_shear_case(d, "case.json");
    ASSERT_EQ(w.warnings.size(), 1u);
    EXPECT_NE(w.warnings[0].find("solid_fraction_guess"), std::string::npos);
}

// The count follows from the target, the box to the specimen height and the
// mean sphere volume: the 60 x 60 x 25 mm box at 0.62 with radii uniform in
// 1.8-2.7 mm (<R^3> = (b^4 - a^4) / (4 (b - a))).
TEST(RadiusExpansion, CountFollowsFromTheTarget) {
    const ShearCase c = read_shear_case(expanded(0.62), "case.json");
    const double a = 1.8e-3, b = 2.7e-3;
    const double mean_v = 4.0 / 3.0 * k_pi * (std::pow(b, 4) - std::pow(a, 4)) / (4.0 * (b - a));
    EXPECT_EQ(radius_expansion_count(c), std::llround(0.62 * 0.06 * 0.06 * 0.025 / mean_v));
    EXPECT_EQ(packing_key(c).at("count").get<std::int64_t>(), radius_expansion_count(c));
}

std::string hash_of(const nlohmann::json& d) { return packing_hash(read_shear_case(d, "case.json")); }

TEST(RadiusExpansion, PackingKeyHoldsThePreparation) {
    // a gravity deposit keeps its key: an explicit "gravity" is the default
    nlohmann::json g = enschede();
    const std::string hg = hash_of(g);
    g["sample"]["preparation"] = {{"method", "gravity"}};
    EXPECT_EQ(hash_of(g), hg);
    EXPECT_FALSE(packing_key(read_shear_case(g, "case.json")).contains("preparation"));
    const nlohmann::json base = expanded(0.62);
    const std::string h0 = hash_of(base);
    EXPECT_NE(h0, hg);
    const std::vector<std::pair<std::string, nlohmann::json>> changes = {
        {"target_solid_fraction", 0.6}, {"friction", 0.1},   {"damping", 0.5},
        {"tolerance", 0.004},           {"max_overlap", 0.004}};
    for (const auto& [key, value] : changes) {
        nlohmann::json d = base;
        d["sample"]["preparation"][key] = value;
        EXPECT_NE(hash_of(d), h0) << key;
    }
    nlohmann::json d = base;
    d["sample"]["height"] = 0.024;
    EXPECT_NE(hash_of(d), h0) << "height";
    // the time cap decides only whether a preparation is refused
    d = base;
    d["sample"]["preparation"]["max_time"] = 3.0;
    EXPECT_EQ(hash_of(d), h0);
}

}  // namespace
}  // namespace shearlab
