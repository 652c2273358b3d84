// Shear-test inputs and the servo controller (no simulation runs here).
#include <gtest/gtest.h>

#include <cmath>
#include <string>
#include <utility>

#include "core/simulation.hpp"
#include "geometry/servo.hpp"
#include "study/io/shear_case.hpp"
#include "study/io/json_reader.hpp"
#include "study/protocol/direct_shear.hpp"
#include "study/protocol/packing.hpp"

namespace shearlab {
namespace {

nlohmann::json calibrated() { return load_json_file(std::string(SHEARLAB_DATA_DIR) + "/cases/calibrated.json"); }

std::string error_of(const nlohmann::json& doc) {
    try {
        (void)read_shear_case(doc, "case.json");
    } catch (const SpecError& e) {
        return e.what();
    }
    return "";
}

TEST(ShearCase, CalibratedCaseReads) {
    const ShearCase c = read_shear_case(calibrated(), "calibrated.json");
    EXPECT_DOUBLE_EQ(c.material.shear_modulus, 1.488e7);
    EXPECT_DOUBLE_EQ(c.protocol.normal_load, 400.0);
    ASSERT_EQ(c.bonds.pairs.size(), 1u);
    EXPECT_DOUBLE_EQ(*c.bonds.pairs[0].radius, 0.93e-3);
}

TEST(ShearCase, NonPositiveLidLoadNamesThePath) {
    auto doc = calibrated();
    doc["protocol"]["normal_load"] = 0.0;
    const std::string e = error_of(doc);
    EXPECT_NE(e.find("case.json: /protocol/normal_load"), std::string::npos) << e;
    EXPECT_NE(e.find("> 0"), std::string::npos) << e;
}

TEST(ShearCase, FastLoadingPhaseKeys) {
    auto doc = calibrated();
    const ShearCase d = read_shear_case(doc, "case.json");
    EXPECT_DOUBLE_EQ(d.protocol.load_fast_velocity, 0.05);
    EXPECT_DOUBLE_EQ(d.protocol.load_fast_fraction, 0.5);
    doc["protocol"]["load_fast_fraction"] = 0.0;  // the slow cap all the way
    EXPECT_DOUBLE_EQ(read_shear_case(doc, "case.json").protocol.load_fast_fraction, 0.0);
    doc["protocol"]["load_fast_fraction"] = 1.0;  // the target itself: never slow down before it
    std::string e = error_of(doc);
    EXPECT_NE(e.find("case.json: /protocol/load_fast_fraction"), std::string::npos) << e;
    doc["protocol"]["load_fast_fraction"] = 0.5;
    doc["protocol"]["load_fast_velocity"] = 0.0;
    e = error_of(doc);
    EXPECT_NE(e.find("case.json: /protocol/load_fast_velocity"), std::string::npos) << e;
    EXPECT_NE(e.find("m/s"), std::string::npos) << e;
}

TEST(ShearCase, WideGapIsAnErrorUnlessAllowed) {
    auto doc = calibrated();
    doc["box"]["gap"] = 3e-3;  // wider than the smallest particle (2.66 mm)
    doc["sample"]["height"] = 0.023;  // still one diameter above the raised shear plane
    const std::string e = error_of(doc);
    EXPECT_NE(e.find("/box/gap"), std::string::npos) << e;
    doc["box"]["allow_leaky_gap"] = true;
    const ShearCase c = read_shear_case(doc, "case.json");
    ASSERT_EQ(c.warnings.size(), 1u);
    EXPECT_NE(c.warnings[0].find("escape"), std::string::npos);
}

TEST(ShearCase, LidTiltIsAFreedomBetweenZeroAndOne) {
    auto doc = calibrated();
    EXPECT_EQ(read_shear_case(doc, "case.json").box.lid_tilt, 0.0);  // held level unless asked
    doc["box"]["lid_tilt"] = 1.5;
    std::string e = error_of(doc);
    EXPECT_NE(e.find("case.json: /box/lid_tilt"), std::string::npos) << e;
    EXPECT_NE(e.find("[0, 1]"), std::string::npos) << e;
    doc["box"]["lid_tilt"] = 1.0;
    doc["box"]["lid_max_tilt"] = 0.0;
    e = error_of(doc);
    EXPECT_NE(e.find("case.json: /box/lid_max_tilt"), std::string::npos) << e;
    EXPECT_NE(e.find("rad"), std::string::npos) << e;
    doc["box"]["lid_max_tilt"] = 0.03;
    const ShearCase c = read_shear_case(doc, "case.json");
    EXPECT_EQ(c.box.lid_tilt, 1.0);
    EXPECT_EQ(c.box.lid_max_tilt, 0.03);
}

TEST(Servo, TheTiltServoStaysWithinItsSeat) {
    // a moment far beyond what the sample could hold: the rate is capped and
    // the tilt stops at max_tilt exactly
    TiltServo t;
    t.freedom = 1.0;
    t.max_rate = 2.0;
    t.max_tilt = 0.05;
    double theta = 0.0;
    const double dt = 1e-4;
    for (int k = 0; k < 2000; ++k) {
        const double w = t.step(100.0, theta, 10.0, dt);
        EXPECT_LE(std::abs(w), 2.0);
        theta += w * dt;
    }
    EXPECT_NEAR(theta, 0.05, 1e-15);
    // held level: never turns, whatever the moment
    TiltServo fixed;
    EXPECT_EQ(fixed.step(100.0, 0.0, 10.0, dt), 0.0);
}

TEST(ShearCase, SampleThatDoesNotFitIsRefused) {
    auto doc = calibrated();
    doc["sample"]["height"] = 0.030;  // above the 25.4 mm rings
    EXPECT_NE(error_of(doc).find("/sample/height"), std::string::npos);
    doc["sample"]["height"] = 0.013;  // not one diameter above the shear plane
    EXPECT_NE(error_of(doc).find("/sample/height"), std::string::npos);
    // spheres of up to 9.6 mm: the 12.7 mm upper ring holds no settled bed
    // that reaches a diameter above the shear plane, whatever the height; the
    // ring is named first (no height to chase between two messages)
    doc["sample"]["radius"]["min"] = 2.128e-3;
    doc["sample"]["radius"]["max"] = 4.8e-3;
    for (const double h : {0.020, 0.0224}) {
        doc["sample"]["height"] = h;
        const std::string e = error_of(doc);
        EXPECT_NE(e.find("/box/upper_ring_height"), std::string::npos) << e;
        EXPECT_NE(e.find("19.2 mm"), std::string::npos) << e;
    }
    doc["box"]["upper_ring_height"] = 0.020;
    EXPECT_EQ(error_of(doc), "");
}

// /protocol/time_step as {"rayleigh_fraction": f}: the step follows the
// material. Checked against the Rayleigh step written out here (Li et al.'s
// form, pi r sqrt(rho / G) / (0.1631 nu + 0.8766)) to 1e-12 relative (the two
// evaluate the same closed form in a different order), and against its own
// scaling: four times the shear modulus halves the step.
TEST(ShearCase, TimeStepAsAFractionOfTheRayleighStep) {
    auto doc = calibrated();
    doc["protocol"]["time_step"] = {{"rayleigh_fraction", 0.25}};
    const ShearCase c = read_shear_case(doc, "case.json");
    const double r = c.sample.radius.min, rho = c.material.density, g = c.material.shear_modulus,
                 nu = c.material.poisson_ratio;
    const double t_r = 3.14159265358979323846 * r * std::sqrt(rho / g) / (0.1631 * nu + 0.8766);
    EXPECT_NEAR(c.protocol.time_step, 0.25 * t_r, 1e-12 * t_r);
    ASSERT_TRUE(c.protocol.time_step_rayleigh_fraction.has_value());
    EXPECT_DOUBLE_EQ(*c.protocol.time_step_rayleigh_fraction, 0.25);

    doc["material"]["shear_modulus"] = 4.0 * g;
    EXPECT_NEAR(read_shear_case(doc, "case.json").protocol.time_step, 0.125 * t_r, 1e-12 * t_r);

    // a number stays a fixed step
    doc["protocol"]["time_step"] = 2e-6;
    const ShearCase fixed = read_shear_case(doc, "case.json");
    EXPECT_DOUBLE_EQ(fixed.protocol.time_step, 2e-6);
    EXPECT_FALSE(fixed.protocol.time_step_rayleigh_fraction.has_value());

    doc["protocol"]["time_step"] = {{"rayleigh_fraction", 0.6}};
    std::string e = error_of(doc);
    EXPECT_NE(e.find("case.json: /protocol/time_step/rayleigh_fraction"), std::string::npos) << e;
    doc["protocol"]["time_step"] = {{"rayleigh_fraction", 0.2}, {"fixed", 1e-6}};
    e = error_of(doc);
    EXPECT_NE(e.find("/protocol/time_step"), std::string::npos) << e;
    EXPECT_NE(e.find("fixed"), std::string::npos) << e;
    doc["protocol"]["time_step"] = "auto";
    e = error_of(doc);
    EXPECT_NE(e.find("/protocol/time_step"), std::string::npos) << e;
}

// A fixed step above the Rayleigh step of the smallest sphere is refused when
// the case is read (before any settling), naming the file, /protocol/time_step,
// the material that sets the Rayleigh step and both steps in significant
// digits; the settling material is checked too.
TEST(ShearCase, TimeStepAboveTheRayleighStepIsRefusedWhenRead) {
    auto doc = calibrated();
    doc["material"]["shear_modulus"] = 1e15;
    std::string e = error_of(doc);
    EXPECT_NE(e.find("case.json: /protocol/time_step: expected a step <= the Rayleigh step 6.1"), std::string::npos) << e;
    EXPECT_NE(e.find("e-09 s of the smallest sphere (/sample/radius/min 1.33 mm) in /material (shear_modulus 1e+15 Pa"),
              std::string::npos)
        << e;
    EXPECT_NE(e.find("got 5e-06 s"), std::string::npos) << e;
    EXPECT_NE(e.find("a smaller /protocol/time_step, or {\"rayleigh_fraction\": f}"), std::string::npos) << e;
    EXPECT_EQ(e.find("allow_above_rayleigh"), std::string::npos) << e;
    EXPECT_EQ(e.find("0.000000"), std::string::npos) << e;
    // the same material with a step that follows it reads
    doc["protocol"]["time_step"] = {{"rayleigh_fraction", 0.2}};
    doc["protocol"]["max_steps"] = 1e12;
    EXPECT_EQ(error_of(doc), "");

    doc = calibrated();
    doc["material"]["density"] = 1e-10;
    e = error_of(doc);
    EXPECT_NE(e.find("case.json: /protocol/time_step"), std::string::npos) << e;
    EXPECT_NE(e.find("density 1e-10 kg/m^3"), std::string::npos) << e;
    doc = calibrated();
    doc["protocol"]["time_step"] = 1e-3;
    e = error_of(doc);
    EXPECT_NE(e.find("case.json: /protocol/time_step"), std::string::npos) << e;
    EXPECT_NE(e.find("got 0.001 s"), std::string::npos) << e;

    // a case with its own settling material: both the run's and the settling's
    nlohmann::json en = load_json_file(std::string(SHEARLAB_DATA_DIR) + "/cases/enschede_sand.json");
    EXPECT_EQ(error_of(en), "");
    en["material"]["shear_modulus"] = 1e15;
    e = error_of(en);
    EXPECT_NE(e.find("case.json: /protocol/time_step"), std::string::npos) << e;
    EXPECT_NE(e.find(" in /material (shear_modulus 1e+15 Pa"), std::string::npos) << e;
    en["material"]["shear_modulus"] = 1e8;
    en["protocol"]["settle_material"]["shear_modulus"] = 1e15;
    e = error_of(en);
    EXPECT_NE(e.find("case.json: /protocol/time_step"), std::string::npos) << e;
    EXPECT_NE(e.find(" in /protocol/settle_material, the material the sample is settled with (shear_modulus 1e+15 Pa"),
              std::string::npos)
        << e;
}

// The same step checked on the spheres present when a stage starts (a radius
// expansion can make them smaller than /sample/radius/min): the case file,
// /protocol/time_step and both steps in significant digits.
TEST(ShearCase, StageTimeStepAboveTheRayleighStepNamesTheCase) {
    const ShearCase c = read_shear_case(calibrated(), "case.json");
    Simulation sim;
    sim.materials = case_materials(c);
    sim.particles.add(1, 0, 1e-4, c.material.density, Vec3(0.0, 0.0, 0.01));
    EXPECT_NO_THROW(set_case_time_step(sim, c, 1e-6, "shear test's"));
    try {
        set_case_time_step(sim, c, 5e-6, "shear test's");
        ADD_FAILURE() << "accepted";
    } catch (const SpecError& e) {
        const std::string m = e.what();
        EXPECT_NE(m.find("case.json: /protocol/time_step: the shear test's step 5e-06 s exceeds the Rayleigh step 3.7"),
                  std::string::npos)
            << m;
        EXPECT_NE(m.find("e-06 s of the smallest sphere present (radius 0.1 mm; shear_modulus 1.488e+07 Pa"),
                  std::string::npos)
            << m;
        EXPECT_NE(m.find("rayleigh_fraction"), std::string::npos) << m;
    }
}

// Bond values that would give NaN or inf (a 1e-300 m bond radius, a 1e300
// N/m^3 stiffness whose springs need a step 1e144 times shorter) are refused
// when the case is read, naming the bond key (and for the springs the step);
// the extremes of the shipped bonded studies read.
TEST(ShearCase, ImplausibleBondValuesAreRefusedWhenRead) {
    auto doc = calibrated();
    doc["bond"]["radius"] = 1e-300;
    std::string e = error_of(doc);
    EXPECT_NE(e.find("case.json: /bond/radius: expected a bond radius of at least 0.001 of the smallest sphere's "
                     "radius (1.33 mm: >= 1.33e-06 m), got 1e-300 m"),
              std::string::npos)
        << e;
    doc["bond"].erase("radius");
    doc["bond"]["radius_scale"] = 1e-6;
    e = error_of(doc);
    EXPECT_NE(e.find("case.json: /bond/radius_scale: expected at least 0.001"), std::string::npos) << e;

    doc = calibrated();
    doc["bond"]["normal_stiffness"] = 1e300;
    e = error_of(doc);
    EXPECT_NE(e.find("case.json: /bond/normal_stiffness: the bond's springs (normal_stiffness 1e+300 N/m^3"),
              std::string::npos)
        << e;
    EXPECT_NE(e.find("expected /protocol/time_step <= "), std::string::npos) << e;
    EXPECT_NE(e.find("got 5e-06 s; use a smaller /protocol/time_step"), std::string::npos) << e;
    doc["bond"]["normal_stiffness"] = 9.5e6;
    doc["bond"]["shear_stiffness"] = 1e300;
    EXPECT_NE(error_of(doc).find("case.json: /bond/shear_stiffness: the bond's springs"), std::string::npos);

    // bond_regime.json's stiffest and thickest bonds, table2.json's thinnest,
    // an unbreakable strength: all read
    for (const auto& [radius, stiffness] : {std::pair{1.5e-3, 7e9}, std::pair{0.5e-3, 7e9}, std::pair{0.5e-3, 1e6}}) {
        doc = calibrated();
        doc["bond"]["radius"] = radius;
        doc["bond"]["normal_stiffness"] = doc["bond"]["shear_stiffness"] = stiffness;
        doc["bond"]["normal_strength"] = doc["bond"]["shear_strength"] = 1e300;
        EXPECT_EQ(error_of(doc), "") << radius << " m, " << stiffness << " N/m^3";
    }
}

// The bonds installed are checked against the step on the spheres present
// (a radius expansion can make them smaller than /sample/radius/min).
TEST(ShearCase, InstalledBondsNeedingAShorterStepAreRefused) {
    const ShearCase c = read_shear_case(calibrated(), "case.json");
    Particles p;
    p.add(1, 0, 1e-3, c.material.density, Vec3(0.0, 0.0, 0.0));
    p.add(2, 0, 1e-3, c.material.density, Vec3(2e-3, 0.0, 0.0));
    const auto model = make_bond_model(c.bonds, case_materials(c));
    ASSERT_EQ(model->install(p, Domain{}, 0.0), 1u);
    const double t_c = model->characteristic_time(p);
    EXPECT_NO_THROW(check_bond_time_step(c, *model, p, 2.0 * t_c));
    try {
        check_bond_time_step(c, *model, p, 2.1 * t_c);
        ADD_FAILURE() << "accepted";
    } catch (const SpecError& e) {
        const std::string m = e.what();
        EXPECT_NE(m.find("case.json: /protocol/time_step: the 1 bonds installed (/bond/normal_stiffness 9.5e+06 N/m^3, "
                         "/bond/shear_stiffness 9.5e+06 N/m^3, /bond/radius 0.00093 m) oscillate in sqrt(m*/k) = " +
                         format_number(t_c, 4) + " s"),
                  std::string::npos)
            << m;
        EXPECT_NE(m.find("expected a time step <= " + format_number(2.0 * t_c, 4) + " s"), std::string::npos) << m;
    }
}

// /sample/preparation/target_solid_fraction_offset is added to the target
// (a calibration can fit it on top of the files' solid fractions), and a sum
// outside (0.3, 0.74) is refused naming the offset.
TEST(ShearCase, SolidFractionOffsetIsAddedToTheTarget) {
    nlohmann::json doc = load_json_file(std::string(SHEARLAB_DATA_DIR) + "/cases/enschede_sand.json");
    doc["sample"]["preparation"] = {{"method", "radius_expansion"}, {"target_solid_fraction", 0.6}};
    EXPECT_DOUBLE_EQ(read_shear_case(doc, "case.json").sample.preparation.target_solid_fraction, 0.6);
    doc["sample"]["preparation"]["target_solid_fraction_offset"] = 0.02;
    const ShearCase c = read_shear_case(doc, "case.json");
    EXPECT_NEAR(c.sample.preparation.target_solid_fraction, 0.62, 1e-15);
    EXPECT_DOUBLE_EQ(c.sample.preparation.target_solid_fraction_offset, 0.02);
    doc["sample"]["preparation"]["target_solid_fraction"] = 0.73;
    const std::string e = error_of(doc);
    EXPECT_NE(e.find("/sample/preparation/target_solid_fraction_offset"), std::string::npos) << e;
    EXPECT_NE(e.find("0.75"), std::string::npos) << e;
    doc["sample"]["preparation"]["target_solid_fraction_offset"] = 0.2;
    EXPECT_NE(error_of(doc).find("/sample/preparation/target_solid_fraction_offset"), std::string::npos);
}

TEST(ShearCase, UnknownKeyAndOverride) {
    auto doc = calibrated();
    doc["protocol"]["normal_lod"] = 100;
    EXPECT_NE(error_of(doc).find("/protocol"), std::string::npos);
    auto ok = calibrated();
    apply_override(ok, "material.shear_modulus=2e7", "case.json");
    EXPECT_DOUBLE_EQ(read_shear_case(ok, "case.json").material.shear_modulus, 2e7);
    EXPECT_THROW(apply_override(ok, "materal.shear_modulus=2e7", "case.json"), SpecError);
    EXPECT_THROW(apply_override(ok, "no_equals_sign", "case.json"), SpecError);
}

// A --set number beyond the double range names the key (it was nlohmann's
// "number overflow parsing '1e400'", with no key).
TEST(ShearCase, OverrideBeyondTheDoubleRangeNamesTheKey) {
    auto doc = calibrated();
    for (const std::string v : {"1e400", "-1e400", "[1, 1e400]"}) {
        try {
            apply_override(doc, "material.shear_modulus=" + v, "case.json");
            ADD_FAILURE() << v << " accepted";
        } catch (const SpecError& e) {
            EXPECT_EQ(std::string(e.what()), "case.json: /material/shear_modulus: --set material.shear_modulus=" + v +
                                                 ": the value '" + v +
                                                 "' is out of the double range (expected numbers of magnitude below "
                                                 "about 1.8e308)");
            EXPECT_EQ(e.path(), "/material/shear_modulus");
        }
    }
    EXPECT_DOUBLE_EQ(doc["material"]["shear_modulus"].get<double>(), 1.488e7);  // unchanged
}

// The servo against a linear spring sample F = k (z0 - z): it must reach the
// target within 1 % and never overshoot it by more than 1 % (a stiffness
// estimate equal to the true k, as the lid's summed contact stiffness is).
TEST(Servo, ReachesTheTargetWithoutOvershoot) {
    ServoController s;
    const double k = 2e5, target = 400.0, dt = 5e-6, z0 = 0.0;
    double z = 1e-3;  // starts 1 mm above the sample
    double max_f = 0.0;
    for (int i = 0; i < 200000; ++i) {
        const double f = z < z0 ? k * (z0 - z) : 0.0;
        max_f = std::max(max_f, f);
        const double v = s.step(f, target, z < z0 ? k : 0.0, dt);
        z -= v * dt;
    }
    const double f_end = k * (z0 - z);
    EXPECT_NEAR(f_end, target, 0.01 * target);
    EXPECT_LT(max_f, 1.01 * target);
}

}  // namespace
}  // namespace shearlab

namespace shearlab {
namespace {

TEST(ShearCase, PlatesCanHaveTheirOwnFriction) {
    auto doc = load_json_file(std::string(SHEARLAB_DATA_DIR) + "/cases/calibrated.json");
    EXPECT_EQ(read_shear_case(doc, "c.json").box.plate_material, 1);  // default: the rings' material
    doc["plate_contact"] = {{"restitution", 0.4}, {"friction", 0.1}};
    const ShearCase c = read_shear_case(doc, "c.json");
    ASSERT_EQ(c.box.plate_material, 2);
    const MaterialTable t = case_materials(c);
    ASSERT_EQ(t.size(), 3);
    EXPECT_DOUBLE_EQ(t.interaction(0, 2).friction, 0.1);
    EXPECT_DOUBLE_EQ(t.interaction(0, 1).friction, c.wall_contact.friction);
    doc["plate_contact"]["friction"] = -1.0;
    try {
        (void)read_shear_case(doc, "c.json");
        ADD_FAILURE() << "negative plate friction accepted";
    } catch (const SpecError& e) {
        EXPECT_NE(std::string(e.what()).find("/plate_contact/friction"), std::string::npos) << e.what();
    }
}

}  // namespace
}  // namespace shearlab

namespace shearlab {
namespace {

// A dilating sample lifts the lid at tan(psi) times the shear speed: unless
// the case sets it, the lid's velocity cap is at least the shear speed.
TEST(ShearCase, TheLidsCapFollowsTheShearSpeedUnlessSet) {
    auto doc = load_json_file(std::string(SHEARLAB_DATA_DIR) + "/cases/calibrated.json");
    doc["protocol"]["shear_speed"] = 0.05;
    EXPECT_DOUBLE_EQ(read_shear_case(doc, "c.json").protocol.shear_lid_max_velocity, 0.05);
    EXPECT_DOUBLE_EQ(read_shear_case(doc, "c.json").protocol.servo.max_velocity, 0.02);  // loading and tilt keep it
    doc["protocol"]["shear_speed"] = 0.005;
    EXPECT_DOUBLE_EQ(read_shear_case(doc, "c.json").protocol.shear_lid_max_velocity, 0.02);  // the servo's own
    doc["protocol"]["shear_speed"] = 0.05;
    doc["protocol"]["servo"] = {{"max_velocity", 0.01}};
    EXPECT_DOUBLE_EQ(read_shear_case(doc, "c.json").protocol.shear_lid_max_velocity, 0.01);  // the user's stays
    doc["protocol"]["servo"] = {{"gain", 0.2}};
    EXPECT_DOUBLE_EQ(read_shear_case(doc, "c.json").protocol.shear_lid_max_velocity, 0.05);
}

}  // namespace
}  // namespace shearlab

namespace shearlab {
namespace {

// A null value removes a case key: a calibration that grows the Enschede
// specimens by radius expansion drops the base case's solid_fraction_guess
// (which only a gravity deposition uses) instead of carrying its warning.
TEST(ShearCase, ANullValueRemovesTheKey) {
    auto doc = load_json_file(std::string(SHEARLAB_DATA_DIR) + "/cases/enschede_sand.json");
    set_case_value(doc, "sample.preparation", {{"method", "radius_expansion"}, {"target_solid_fraction", 0.62}}, "c.json");
    const auto warned = [](const ShearCase& c) {
        for (const std::string& w : c.warnings)
            if (w.find("solid_fraction_guess is not used") != std::string::npos) return true;
        return false;
    };
    EXPECT_TRUE(warned(read_shear_case(doc, "c.json")));
    set_case_value(doc, "sample.solid_fraction_guess", nullptr, "c.json");
    EXPECT_FALSE(doc["sample"].contains("solid_fraction_guess"));
    EXPECT_FALSE(warned(read_shear_case(doc, "c.json")));
    // the reader's default then applies
    set_case_value(doc, "sample.preparation", nullptr, "c.json");
    EXPECT_DOUBLE_EQ(read_shear_case(doc, "c.json").sample.solid_fraction_guess, 0.58);
    EXPECT_THROW(set_case_value(doc, "nosuch.key", nullptr, "c.json"), SpecError);  // the parents must exist
    // a misspelt key is refused, not silently left alone
    EXPECT_THROW(set_case_value(doc, "sample.solid_fraction_gues", nullptr, "c.json"), SpecError);
}

}  // namespace
}  // namespace shearlab
