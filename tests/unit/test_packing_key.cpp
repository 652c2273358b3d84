// The packing cache key (study/protocol/direct_shear.cpp, packing_key): every
// input that shapes the settled packing changes its hash, so a sweep of one of
// them never reuses a packing settled with another value; the inputs the
// settling does not use (bonds, load, shearing, the run's own elastic
// material) leave it alone, so such sweeps share one packing.
#include <gtest/gtest.h>

#include <string>
#include <utility>
#include <vector>

#include <nlohmann/json.hpp>

#include "study/io/json_reader.hpp"
#include "study/io/shear_case.hpp"
#include "study/protocol/direct_shear.hpp"

namespace shearlab {
namespace {

// The calibrated case with the linear law and an own plate material and
// contact, so that every key the settling can read is present.
nlohmann::json linear_case() {
    nlohmann::json d = load_json_file(std::string(SHEARLAB_DATA_DIR) + "/cases/calibrated.json");
    d["contact"]["law"] = {{"normal", "linear"}, {"tangential", "linear"}, {"rolling", "epsd"}};
    d["contact"]["normal_stiffness"] = 2e5;
    d["contact"]["tangential_stiffness"] = 1e5;
    d["wall_contact"]["normal_stiffness"] = 4e5;
    d["wall_contact"]["tangential_stiffness"] = 3e5;
    d["plate_material"] = {{"shear_modulus", 7.9e10}, {"poisson_ratio", 0.3}, {"density", 7850}};
    d["plate_contact"] = {{"restitution", 0.5},       {"friction", 0.3},           {"rolling_friction", 0.05},
                          {"normal_stiffness", 4e5}, {"tangential_stiffness", 3e5}};
    return d;
}

std::string hash_with(const nlohmann::json& base, const std::string& key, const nlohmann::json& value) {
    nlohmann::json d = base;
    set_case_value(d, key, value, "linear_case.json");
    return packing_hash(read_shear_case(d, "linear_case.json"));
}

TEST(PackingKey, EverySettlingInputChangesTheHash) {
    const nlohmann::json base = linear_case();
    const std::string h0 = packing_hash(read_shear_case(base, "linear_case.json"));
    const std::vector<std::pair<std::string, nlohmann::json>> changes = {
        {"contact.normal_stiffness", 2.5e5},
        {"contact.tangential_stiffness", 1.5e5},
        {"wall_contact.normal_stiffness", 5e5},
        {"wall_contact.tangential_stiffness", 3.5e5},
        {"plate_contact.normal_stiffness", 5e5},
        {"plate_contact.tangential_stiffness", 3.5e5},
        {"plate_material.poisson_ratio", 0.25},
        {"plate_material.shear_modulus", 7e10},
        {"plate_contact.rolling_friction", 0.1},
        {"plate_contact.friction", 0.4},
        {"plate_contact.restitution", 0.6},
        {"wall_material.poisson_ratio", 0.25},
        {"wall_material.shear_modulus", 7e10},
        {"wall_contact.friction", 0.4},
        {"wall_contact.rolling_friction", 0.1},
        {"wall_contact.restitution", 0.6},
        {"contact.friction", 0.4},
        {"protocol.settle_friction", 0.1},
        {"contact.rolling_friction", 0.2},
        {"contact.restitution", 0.6},
        {"contact.law", {{"normal", "hertz"}, {"tangential", "mindlin"}, {"rolling", "epsd"}}},
        {"contact.law.rolling", "constant_torque"},
        {"sample.seed", 2},
        {"sample.radius.max", 2.9e-3},
        {"box.width", 0.061},
        {"box.shape", "square"},
        {"protocol.time_step", 4e-6},
        {"protocol.settle_speed", 2e-5},
        {"protocol.settle_damping", 0.2},
        {"protocol.settle_material", {{"shear_modulus", 2e7}, {"poisson_ratio", 0.25}, {"density", 1800}}},
    };
    for (const auto& [key, value] : changes) EXPECT_NE(hash_with(base, key, value), h0) << key;
}

TEST(PackingKey, InputsTheSettlingDoesNotUseLeaveTheHash) {
    const nlohmann::json base = linear_case();
    const std::string h0 = packing_hash(read_shear_case(base, "linear_case.json"));
    const std::vector<std::pair<std::string, nlohmann::json>> changes = {
        {"bond.normal_strength", 5e4},      {"bond.shear_strength", 5e4},       {"bond.radius", 1.1e-3},
        {"bond.normal_stiffness", 2e7},     {"protocol.shear_speed", 0.02},     {"protocol.normal_load", 200.0},
        {"protocol.max_displacement", 0.01}, {"protocol.record_every", 1e-4},   {"material.shear_modulus", 3e7},
        {"material.poisson_ratio", 0.3},    {"material.density", 2000.0},      {"protocol.reequilibrate_time", 0.01},
    };
    for (const auto& [key, value] : changes) EXPECT_EQ(hash_with(base, key, value), h0) << key;
}

// The key names the engine: its revision constant, the version and the build.
TEST(PackingKey, KeyNamesTheEngine) {
    const ShearCase c = read_shear_case(linear_case(), "linear_case.json");
    const nlohmann::json key = packing_key(c);
    EXPECT_EQ(key.at("version").get<std::string>(), std::string(SHEARLAB_VERSION));
    EXPECT_EQ(key.at("format").get<int>(), k_packing_revision);
    EXPECT_EQ(key.at("engine_build").get<std::string>().size(), 16u);
}

}  // namespace
}  // namespace shearlab
