// Which pairs get bonded (bond/bond_list.hpp install rule), bookkeeping of the
// bond list, and the bond input validation (study/io/bond_parameters.hpp).
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include <string>

#include "../physics/bond_rig.hpp"
#include "bond/bond_model.hpp"
#include "study/io/bond_parameters.hpp"
#include "study/io/json_reader.hpp"

namespace shearlab {
namespace {

BondParams params() {
    BondParams p;
    p.radius = 0.5e-3;
    p.normal_stiffness = 1e12;
    p.shear_stiffness = 1e12;
    p.normal_strength = 1e6;
    p.shear_strength = 1e6;
    return p;
}

// Spheres of radius 1 mm along x with the given surface gaps (m, < 0 overlap).
Particles row(const std::vector<double>& gaps, int material = 0) {
    Particles p;
    double x = 0.0;
    p.add(0, material, 1e-3, 2600.0, Vec3(x, 0, 0));
    for (std::size_t k = 0; k < gaps.size(); ++k) {
        x += 2e-3 + gaps[k];
        p.add(static_cast<std::int64_t>(k + 1), material, 1e-3, 2600.0, Vec3(x, 0, 0));
    }
    return p;
}

BondTable one_material() {
    BondTable t(1);
    t.set(0, 0, params());
    return t;
}

TEST(BondInstall, AbsoluteGap) {
    const bondtest::ThreadGuard serial(1);
    const Particles p = row({-1e-6, 0.5e-6, 1.5e-6, 0.99e-6});
    BondModel m(one_material(), {1e-6, 1.0});
    EXPECT_EQ(m.install(p, Domain{}, 0.0), 3u);  // the 1.5 um gap is too wide
    const BondList& b = m.bonds();
    ASSERT_EQ(b.size(), 3u);
    EXPECT_EQ(b.i[0], 0);
    EXPECT_EQ(b.j[0], 1);
    EXPECT_EQ(b.i[1], 1);
    EXPECT_EQ(b.j[1], 2);
    EXPECT_EQ(b.i[2], 3);
    EXPECT_EQ(b.j[2], 4);
    EXPECT_EQ(m.counts().intact, 3u);
    // CSR adjacency: particle 1 has bonds 0 and 1, particle 2 only bond 1
    EXPECT_EQ(b.first[2] - b.first[1], 2);
    EXPECT_EQ(b.first[3] - b.first[2], 1);
    EXPECT_EQ(b.first[4] - b.first[3], 1);
}

// EDEM-style contact radius: gap < (s - 1)(r_i + r_j) = 0.002 * 2 mm = 4 um.
TEST(BondInstall, ContactRadiusScale) {
    const bondtest::ThreadGuard serial(1);
    const Particles p = row({3.9e-6, 4.1e-6});
    BondModel m(one_material(), {0.0, 1.002});
    EXPECT_EQ(m.install(p, Domain{}, 0.0), 1u);
    EXPECT_EQ(m.bonds().j[0], 1);
    // with both rules, the larger threshold wins
    BondModel m2(one_material(), {5e-6, 1.002});
    EXPECT_EQ(m2.install(p, Domain{}, 0.0), 2u);
    // touching exactly at zero gap is not "closer than" a zero contact gap
    const Particles q = row({0.0, -1e-9});
    BondModel m3(one_material(), {0.0, 1.0});
    EXPECT_EQ(m3.install(q, Domain{}, 0.0), 1u);
}

TEST(BondInstall, OnlyMaterialPairsWithBondParameters) {
    const bondtest::ThreadGuard serial(1);
    Particles p = row({0.0, 0.0, 0.0});
    p.material = {0, 1, 1, 0};
    BondTable t(2);
    t.set(0, 1, params());  // only the mixed pair bonds
    BondModel m(t, {1e-6, 1.0});
    EXPECT_EQ(m.install(p, Domain{}, 0.0), 2u);  // 0-1 and 2-3, not 1-2
    EXPECT_EQ(m.bonds().i[1], 2);
    EXPECT_THROW(m.add_bond(p, Domain{}, 1, 2, 0.0), std::invalid_argument);
}

TEST(BondInstall, NoNewBondsUnlessAskedAndBrokenStayBroken) {
    const bondtest::ThreadGuard serial(1);
    Particles p = row({0.0, 0.0});
    BondModel m(one_material(), {1e-6, 1.0});
    EXPECT_EQ(m.install(p, Domain{}, 0.0), 2u);
    EXPECT_EQ(m.install(p, Domain{}, 1.0), 0u);  // nothing new, no duplicates
    EXPECT_THROW(m.add_bond(p, Domain{}, 0, 1, 0.0), std::invalid_argument);
    // pull particle 2 away until its bond breaks, then push it back: no re-bond
    p.v[2] = Vec3(1.0, 0, 0);
    const double dt = 1e-7;
    for (int k = 0; k < 200 && m.counts().broken == 0; ++k) {
        p.x[2] += dt * p.v[2];
        p.f.assign(p.size(), Vec3::Zero());
        p.torque.assign(p.size(), Vec3::Zero());
        m.add_forces(p, Domain{}, dt);
    }
    ASSERT_EQ(m.counts().broken, 1u);
    EXPECT_EQ(m.counts().broken_tension, 1u);
    EXPECT_EQ(m.break_events().front().id_i, 1);
    EXPECT_EQ(m.break_events().front().id_j, 2);
    p.x[2] = Vec3(4e-3, 0, 0);
    EXPECT_EQ(m.install(p, Domain{}, 2.0), 0u);
    EXPECT_EQ(m.counts().intact, 1u);
    EXPECT_EQ(m.counts().total, 2u);
}

TEST(BondInstall, AcrossPeriodicBoundary) {
    const bondtest::ThreadGuard serial(1);
    Particles p;
    p.add(0, 0, 1e-3, 2600.0, Vec3(0.5e-3, 0, 0));
    p.add(1, 0, 1e-3, 2600.0, Vec3(10e-3 - 1.5e-3, 0, 0));  // 2 mm apart through x = 0
    Domain d;
    d.lo = Vec3(0, -5e-3, -5e-3);
    d.hi = Vec3(10e-3, 5e-3, 5e-3);
    d.periodic = {true, false, false};
    BondModel m(one_material(), {1e-6, 1.0});
    ASSERT_EQ(m.install(p, d, 0.0), 1u);
    EXPECT_NEAR(m.bonds().state[0].length, 2e-3, 1e-15);
}

// min sqrt(m*/k) over the springs: here the shear spring seen through the
// lever arm, I*/(St A r^2) with I* = I/2 = 0.2 m r^2, gives sqrt(0.2 m/(St A)).
TEST(BondInstall, CharacteristicTime) {
    const Particles p = row({0.0});
    BondModel m(one_material(), {1e-6, 1.0});
    EXPECT_EQ(m.characteristic_time(p), 0.0);  // no bonds yet
    (void)m.install(p, Domain{}, 0.0);
    const double area = k_pi * 0.25e-6;
    EXPECT_NEAR(m.characteristic_time(p), std::sqrt(0.2 * p.mass[0] / (1e12 * area)), 1e-12 * m.characteristic_time(p));
}

TEST(BondInstall, BadRuleIsRejected) {
    EXPECT_THROW(BondModel(one_material(), {-1e-6, 1.0}), std::invalid_argument);
    EXPECT_THROW(BondModel(one_material(), {0.0, 0.99}), std::invalid_argument);
}

// ---- input validation ------------------------------------------------------

MaterialTable mats() {
    MaterialTable t;
    t.add({"soil", 1e7, 0.25, 1800.0});
    t.add({"steel", 8e10, 0.3, 7800.0});
    return t;
}

BondParameters good_spec() {
    BondParameters s;
    s.contact_gap = 1e-5;
    BondPairSpec b;
    b.material_a = "soil";
    b.material_b = "soil";
    b.radius = 0.93e-3;
    b.normal_stiffness = 1e11;
    b.shear_stiffness = 5e10;
    b.normal_strength = 1e6;
    b.shear_strength = 1e6;
    s.pairs.push_back(b);
    return s;
}

std::string error_of(const BondParameters& s) {
    try {
        validate_bond_parameters(s, mats());
    } catch (const std::invalid_argument& e) {
        return e.what();
    }
    return "";
}

TEST(BondSpecValidation, GoodSpecBuildsAModel) {
    EXPECT_EQ(error_of(good_spec()), "");
    const auto m = make_bond_model(good_spec(), mats());
    EXPECT_TRUE(m->table().has(0, 0));
    EXPECT_FALSE(m->table().has(0, 1));
    EXPECT_DOUBLE_EQ(m->table().at(0, 0).radius, 0.93e-3);
}

TEST(BondSpecValidation, BadValuesNamePathAndUnit) {
    struct Case {
        void (*edit)(BondParameters&);
        const char* needle;
    };
    const Case cases[] = {
        {[](BondParameters& s) { s.pairs[0].radius = 0.0; }, "/bonds/pairs/0/radius: expected a number > 0 (m), got 0"},
        {[](BondParameters& s) { s.pairs[0].radius = -1e-3; }, "/bonds/pairs/0/radius: expected a number > 0 (m)"},
        {[](BondParameters& s) { s.pairs[0].normal_stiffness = -1.0; }, "/bonds/pairs/0/normal_stiffness: expected a number > 0 (N/m^3), got -1"},
        {[](BondParameters& s) { s.pairs[0].shear_stiffness = -5.0; }, "/bonds/pairs/0/shear_stiffness: expected a number > 0 (N/m^3)"},
        {[](BondParameters& s) { s.pairs[0].normal_strength = -1.0; }, "/bonds/pairs/0/normal_strength: expected a number > 0 (Pa)"},
        {[](BondParameters& s) { s.pairs[0].shear_strength = std::nan(""); }, "/bonds/pairs/0/shear_strength: expected a number > 0 (Pa)"},
        {[](BondParameters& s) { s.contact_radius_scale = 0.9; }, "/bonds/contact_radius_scale: expected a number >= 1"},
        {[](BondParameters& s) { s.contact_gap = -1e-6; }, "/bonds/contact_gap: expected a number >= 0 (m)"},
        {[](BondParameters& s) { s.pairs[0].material_b = "clay"; }, "/bonds/pairs/0/materials/1: expected the name of a defined material, got \"clay\""},
        {[](BondParameters& s) { s.pairs[0].radius_scale = 0.5; }, "/bonds/pairs/0: expected exactly one of radius (m) or radius_scale"},
        {[](BondParameters& s) { s.pairs.push_back(s.pairs[0]); }, "/bonds/pairs/1/materials: expected each material pair once"},
        {[](BondParameters& s) { s.bond_time = -1.0; }, "/bonds/bond_time: expected a number >= 0 (s)"},
    };
    for (const Case& c : cases) {
        BondParameters s = good_spec();
        c.edit(s);
        const std::string e = error_of(s);
        EXPECT_NE(e.find(c.needle), std::string::npos) << "message: " << e << "\nexpected: " << c.needle;
        EXPECT_THROW((void)make_bond_model(s, mats()), std::invalid_argument);
    }
}

TEST(BondSpecJson, ReadsAndRejectsWithFileAndPath) {
    const nlohmann::json good = nlohmann::json::parse(R"({
        "bond_time": 0.01, "contact_radius_scale": 1.05,
        "pairs": [{"materials": ["soil", "steel"], "radius_scale": 0.8, "normal_stiffness": 1e11,
                   "shear_stiffness": 5e10, "normal_strength": 2e6, "shear_strength": 3e6,
                   "compression_breaks": true}]})");
    const BondParameters s = read_bond_parameters(JsonReader(good, "scene.json", "/bonds"), mats());
    EXPECT_DOUBLE_EQ(s.bond_time, 0.01);
    EXPECT_DOUBLE_EQ(s.contact_radius_scale, 1.05);
    ASSERT_EQ(s.pairs.size(), 1u);
    EXPECT_EQ(s.pairs[0].material_b, "steel");
    EXPECT_DOUBLE_EQ(*s.pairs[0].radius_scale, 0.8);
    EXPECT_TRUE(s.pairs[0].compression_breaks);

    auto message = [](const std::string& text) {
        const nlohmann::json j = nlohmann::json::parse(text);
        try {
            (void)read_bond_parameters(JsonReader(j, "scene.json", "/bonds"), mats());
        } catch (const SpecError& e) {
            return std::string(e.what());
        }
        return std::string("no error");
    };
    const std::string pair = R"("shear_stiffness": 5e10, "normal_strength": 2e6, "shear_strength": 3e6)";
    EXPECT_NE(message(R"({"pairs": [{"materials": ["soil", "soil"], "radius": -1, "normal_stiffness": 1e11, )" + pair + "}]}")
                  .find("scene.json: /bonds/pairs/0/radius: expected a number > 0 (m), got -1"),
              std::string::npos);
    EXPECT_NE(message(R"({"pairs": [{"materials": ["soil", "mud"], "radius": 1e-3, "normal_stiffness": 1e11, )" + pair + "}]}")
                  .find("scene.json: /bonds/pairs/0/materials/1: expected the name of a defined material (soil, steel)"),
              std::string::npos);
    EXPECT_NE(message(R"({"contact_radius_scale": 0.5, "pairs": [{"materials": ["soil", "soil"], "radius": 1e-3, "normal_stiffness": 1e11, )" + pair + "}]}")
                  .find("scene.json: /bonds/contact_radius_scale: expected a number >= 1"),
              std::string::npos);
    EXPECT_NE(message(R"({"pairs": [{"materials": ["soil", "soil"], "radius": 1e-3, "normal_stiffness": -3, )" + pair + "}]}")
                  .find("/bonds/pairs/0/normal_stiffness: expected a number > 0 (N/m^3), got -3"),
              std::string::npos);
    EXPECT_NE(message(R"({"pairs": [{"materials": ["soil", "soil"], "radius": 1e-3, "radius_scale": 1, "normal_stiffness": 1, )" + pair + "}]}")
                  .find("/bonds/pairs/0: expected exactly one of the keys radius, radius_scale"),
              std::string::npos);
    EXPECT_NE(message(R"({"pairs": [{"materials": ["soil", "soil"], "radius": 1e-3, "normal_stifness": 1, )" + pair + "}]}")
                  .find("did you mean 'normal_stiffness'"),
              std::string::npos);
    const std::string dup = R"({"materials": ["soil", "steel"], "radius": 1e-3, "normal_stiffness": 1, )" + pair + "}";
    EXPECT_NE(message(R"({"pairs": [)" + dup + "," + dup + "]}").find("scene.json: /bonds/pairs/1/materials: expected each material pair once"),
              std::string::npos);
}

// The read-time estimate of implausible_bond_pair (spheres of one radius)
// is BondModel::characteristic_time of such a pair, and the step is refused
// above k_bond_step_limit (2) times it, naming the step's path and the key.
TEST(BondSpecValidation, StepAboveTwiceTheSpringTimeIsImplausible) {
    const Particles p = row({0.0});
    BondModel m(one_material(), {1e-6, 1.0});
    (void)m.install(p, Domain{}, 0.0);
    const double t_c = m.characteristic_time(p);
    BondPairSpec b;
    b.material_a = b.material_b = "soil";
    b.radius = 0.5e-3;
    b.normal_stiffness = b.shear_stiffness = 1e12;
    b.normal_strength = b.shear_strength = 1e6;
    EXPECT_FALSE(implausible_bond_pair(b, {1e-3, 1e-3, 2600.0, 1.99 * t_c, "/time_step"}).has_value());
    const auto bad = implausible_bond_pair(b, {1e-3, 1e-3, 2600.0, 2.01 * t_c, "/time_step"});
    ASSERT_TRUE(bad.has_value());
    EXPECT_EQ(bad->key, "normal_stiffness");
    EXPECT_NE(bad->what.find("oscillate in sqrt(m*/k) = " + format_number(t_c, 4) + " s"), std::string::npos)
        << bad->what;
    EXPECT_NE(bad->what.find("expected /time_step <= " + format_number(2.0 * t_c, 4) + " s"), std::string::npos)
        << bad->what;
    // the pair's own spring time is the model's
    EXPECT_DOUBLE_EQ(bond_spring_time(params(), bond_section(0.5e-3), p.inv_mass[0] + p.inv_mass[1],
                                      p.inv_inertia[0] + p.inv_inertia[1], 1e-3),
                     t_c);
}

// A bond radius below 1e-3 of the smallest sphere's (1e-300 m gave NaN
// stresses) and products that overflow are refused, naming the key.
TEST(BondSpecValidation, ThinBondsAndOverflowingProductsAreImplausible) {
    BondPairSpec b;
    b.radius = 0.5e-3;
    b.normal_stiffness = b.shear_stiffness = 1e12;
    b.normal_strength = b.shear_strength = 1e6;
    const BondedSpheres s{1e-3, 2e-3, 2600.0, 0.0, "/time_step"};  // no step: the products only
    EXPECT_FALSE(implausible_bond_pair(b, s).has_value());
    b.radius = 1e-300;
    auto bad = implausible_bond_pair(b, s);
    ASSERT_TRUE(bad.has_value());
    EXPECT_EQ(bad->key, "radius");
    EXPECT_NE(bad->what.find("expected a bond radius of at least 0.001 of the smallest sphere's radius (1 mm: >= 1e-06 m), got 1e-300 m"),
              std::string::npos)
        << bad->what;
    b.radius = 1e100;
    bad = implausible_bond_pair(b, s);
    ASSERT_TRUE(bad.has_value());
    EXPECT_EQ(bad->key, "radius");
    b.radius.reset();
    b.radius_scale = 1e-4;
    bad = implausible_bond_pair(b, s);
    ASSERT_TRUE(bad.has_value());
    EXPECT_EQ(bad->key, "radius_scale");
    b.radius_scale = 1e3;  // a 2 m bond: its stiffness x area overflows
    b.normal_stiffness = 1e308;
    bad = implausible_bond_pair(b, s);
    ASSERT_TRUE(bad.has_value());
    EXPECT_EQ(bad->key, "normal_stiffness");
    EXPECT_NE(bad->what.find("normal force, bending moment, stress and energy are finite numbers"), std::string::npos)
        << bad->what;
    EXPECT_NE(bad->what.find("got 1e+308 N/m^3"), std::string::npos) << bad->what;
    b.normal_stiffness = 1e12;
    b.shear_stiffness = 1e308;
    bad = implausible_bond_pair(b, s);
    ASSERT_TRUE(bad.has_value());
    EXPECT_EQ(bad->key, "shear_stiffness");
    b.shear_stiffness = 1e12;
    b.shear_strength = 1e308;
    bad = implausible_bond_pair(b, s);
    ASSERT_TRUE(bad.has_value());
    EXPECT_EQ(bad->key, "shear_strength");
    b.radius_scale = 0.5;
    EXPECT_FALSE(implausible_bond_pair(b, s).has_value());  // a strength of 1e308 Pa: never reached, allowed
}

}  // namespace
}  // namespace shearlab
