// The calibration file: a valid one resolves every test and parameter (the
// normal load of a run is the test's, the travel covers the measured curve),
// and each bad entry is refused before any run with the file and the JSON path
// of the entry in the message.
#include <gtest/gtest.h>

#include <sstream>

#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <string>
#include <system_error>

#include <nlohmann/json.hpp>

#include "study/calibration/dem_calibration.hpp"
#include "study/io/calibration_definition.hpp"
#include "study/io/json_reader.hpp"
#include "study/io/shear_case.hpp"

namespace shearlab {
namespace {

namespace fs = std::filesystem;

struct Scratch {
    fs::path dir = fs::temp_directory_path() / ("shearlab_caldef_" + std::to_string(::getpid()));
    Scratch() {
        fs::create_directories(dir);
        // a measured curve that peaks at 1 mm: 60 points over 0..3 mm
        // (lab.csv; the same rows in lab_copy.csv, and under names that state
        // no unit, and a stress's name, in lab_plain.csv and lab_tau.csv)
        std::ofstream f(dir / "lab.csv"), copy(dir / "lab_copy.csv"), plain(dir / "lab_plain.csv"),
            tau(dir / "lab_tau.csv");
        f << "d_mm,F_N\n";
        copy << "d_mm,F_N\n";
        plain << "d,F\n";
        tau << "d_mm,tau_kPa\n";
        for (int i = 0; i < 60; ++i) {
            const double x = 0.05 * i;
            for (std::ofstream* o : {&f, &copy, &plain, &tau}) *o << x << "," << 300.0 * x / (1.0 + x * x) << "\n";
        }
        // a DST-1 file with the header of 2_450N (147.09 g, 25 mm, 60 x 60 mm)
        std::ostringstream xs, fs_;
        for (int i = 0; i < 40; ++i) {
            xs << (i ? "," : "") << 0.05 * i;
            fs_ << (i ? "," : "") << 300.0 * 0.05 * i / (1.0 + 0.0025 * i * i);
        }
        std::ofstream g(dir / "lab.ini");
        g << "[Test Data]\nMachine=\"DST-1\"\n\n[Physical Properties]\nSample Height=25.000000\n"
          << "Sample Weight=147.090000\n\n[Apparatus Sizes]\nBox Area=3600.000000\nLever Ratio=10.000000\n\n"
          << "[Consolidation Stage]\nStress Applied=122.625000\nWeight Applied=45.000000\n\n[Shearing Stage]\n"
          << "Rate of Shear Displacement=0.028578\nWeight Applied=45.000000\nHorizontal Displacement=\"" << xs.str()
          << "\"\nForce=\"" << fs_.str() << "\"\n";
    }
    ~Scratch() {
        std::error_code ec;
        fs::remove_all(dir, ec);
    }
};

const fs::path& scratch() {
    static const Scratch s;
    return s.dir;
}

nlohmann::json good() {
    return {{"base_case", std::string(SHEARLAB_DATA_DIR) + "/cases/enschede_sand.json"},
            {"tests",
             {{{"name", "lab"},
               {"file", "lab.csv"},
               {"format", "csv"},
               {"columns", {{"displacement", "d_mm"}, {"shear_force", "F_N"}}},
               {"normal_load", 441.0}}}},
            {"parameters",
             {{{"name", "friction"}, {"path", "contact.friction"}, {"min", 0.2}, {"max", 0.9}},
              {{"name", "shear_modulus"}, {"path", "material.shear_modulus"}, {"min", 5e7}, {"max", 2e8},
               {"scale", "log"}}}},
            {"budget", {{"points", 20}, {"batch", 2}, {"replicates", 3}}}};
}

CalibrationDefinition read(const nlohmann::json& j) {
    return read_calibration(j, "cal.json", scratch().string());
}

// The message of the SpecError thrown for j, "" when none is thrown.
std::string error_of(const nlohmann::json& j) {
    try {
        (void)read(j);
    } catch (const SpecError& e) {
        return e.what();
    }
    return "";
}

TEST(CalibrationDefinition, ReadsTestsAndParameters) {
    const CalibrationDefinition d = read(good());
    ASSERT_EQ(d.tests.size(), 1u);
    EXPECT_EQ(d.tests[0].measured.size(), 60u);
    EXPECT_DOUBLE_EQ(d.tests[0].normal_load, 441.0);
    ASSERT_EQ(d.parameters.size(), 2u);
    EXPECT_TRUE(d.parameters[1].log_scale);
    EXPECT_EQ(d.parameters[1].unit, "Pa");  // known unit of the case key
    EXPECT_EQ(d.budget, 20u);
    EXPECT_EQ(d.fitted_tests(), 1u);
}

// A test's own "preparation" replaces the keys it gives of the definition's:
// one lab file whose first points are on the rising limb can have its zero
// offset off while the others keep theirs. A bad key names the test's path.
TEST(CalibrationDefinition, ATestCanHaveItsOwnPreparation) {
    nlohmann::json j = good();
    j["tests"].push_back(j["tests"][0]);
    j["tests"][1]["name"] = "lab_own";
    j["tests"][1]["file"] = "lab_copy.csv";
    j["tests"][1]["preparation"] = {{"zero_force_points", 0}};
    j["preparation"] = {{"zero_force_points", 2}, {"displacement_origin", false}};
    const CalibrationDefinition d = read(j);
    ASSERT_EQ(d.tests.size(), 2u);
    const auto steps = [](const CalibrationTestSpec& t) {
        std::string s;
        for (const PreparationStep& p : t.measured.preparation) s += p.name + ";";
        return s;
    };
    EXPECT_EQ(steps(d.tests[0]), "force_zero_offset;");
    EXPECT_EQ(steps(d.tests[1]), "");  // its own zero offset off, the definition's origin off too
    j["tests"][1]["preparation"] = {{"zero_force_points", "three"}};
    const std::string e = error_of(j);
    EXPECT_NE(e.find("/tests/1/preparation/zero_force_points"), std::string::npos) << e;
    j["tests"][1]["preparation"] = {{"smooth", true}};
    EXPECT_NE(error_of(j).find("/tests/1/preparation"), std::string::npos) << error_of(j);
}

TEST(CalibrationDefinition, AStressColumnIsTurnedIntoForceOnTheCasesBox) {
    // lab.csv's F_N read as a stress in kPa, corrected for the shrinking plane
    // of the Enschede case's 60 mm square box: F = tau W (W - x)
    // (no zero offset taken: it would not scale with the area)
    nlohmann::json f = good();
    f["preparation"] = {{"zero_force_points", 0}};
    nlohmann::json j = f;
    j["tests"][0]["file"] = "lab_tau.csv";
    j["tests"][0]["columns"] = {{"displacement", "d_mm"}, {"shear_stress", "tau_kPa"}, {"stress_area", "corrected"},
                                {"delimiter", ","}};
    const CalibrationDefinition force = read(f), stress = read(j);
    ASSERT_EQ(stress.tests[0].measured.size(), force.tests[0].measured.size());
    const std::size_t k = 30;
    const double x = force.tests[0].measured.displacement_m[k];  // as recorded
    EXPECT_NEAR(stress.tests[0].measured.shear_force_N[k], force.tests[0].measured.shear_force_N[k] * 1e3 * 0.06 * (0.06 - x),
                1e-9 * stress.tests[0].measured.shear_force_N[k]);
    // both a force and a stress column, a stress without its area, a stress
    // key without a stress column: refused with the path
    j["tests"][0]["columns"]["shear_force"] = "F_N";
    EXPECT_NE(error_of(j).find("/tests/0/columns/shear_stress"), std::string::npos) << error_of(j);
    j["tests"][0]["columns"].erase("shear_force");
    j["tests"][0]["columns"].erase("stress_area");
    EXPECT_NE(error_of(j).find("/tests/0/columns/stress_area"), std::string::npos) << error_of(j);
    nlohmann::json g = good();
    g["tests"][0]["columns"]["stress_unit"] = "kPa";
    EXPECT_NE(error_of(g).find("/tests/0/columns/stress_unit"), std::string::npos) << error_of(g);
    g = good();
    g["tests"][0]["columns"]["delimiter"] = "|";
    EXPECT_NE(error_of(g).find("/tests/0/columns/delimiter"), std::string::npos) << error_of(g);
}

TEST(CalibrationDefinition, RunDocumentSetsTheTestsLoadAndTravel) {
    CalibrationDefinition d = read(good());
    const nlohmann::json doc = calibration_case_doc(d, {0.61, 1.5e8}, d.tests[0], 7);
    const ShearCase c = read_shear_case(doc, "run");
    EXPECT_DOUBLE_EQ(c.contact.friction, 0.61);
    EXPECT_DOUBLE_EQ(c.material.shear_modulus, 1.5e8);
    EXPECT_DOUBLE_EQ(c.protocol.normal_load, 441.0);
    EXPECT_EQ(c.sample.seed, 7u);
    // the measured curve ends at 2.95 mm: the travel covers it (the base's 5 mm is kept)
    EXPECT_GE(c.protocol.max_displacement, d.tests[0].measured.displacement_m.back());
    d.base_doc["protocol"]["max_displacement"] = 0.001;
    const ShearCase c2 = read_shear_case(calibration_case_doc(d, {0.61, 1.5e8}, d.tests[0], 7), "run");
    EXPECT_NEAR(c2.protocol.max_displacement, 2.95e-3 + 2.0 * c2.protocol.record_every, 1e-12);
}

// The target solid fraction from the file: 147.09 g / (2650 kg/m^3 x 60 x 60
// x 25 mm^3) = 0.61673; a number per test overrides; both need a base case
// prepared by radius expansion, and the runs carry the target.
TEST(CalibrationDefinition, SolidFractionFromTheFile) {
    nlohmann::json j = good();
    j["set"] = {{"sample.preparation", {{"method", "radius_expansion"}, {"target_solid_fraction", 0.6}}}};
    j["tests"].push_back({{"name", "ini"}, {"file", "lab.ini"}, {"format", "dst1_ini"}});
    j["solid_fraction"] = "from_file";
    std::string e = error_of(j);
    EXPECT_NE(e.find("cal.json: /solid_fraction"), std::string::npos) << e;  // lab.csv has no mass
    EXPECT_NE(e.find("lab.csv"), std::string::npos) << e;
    j["tests"][0]["solid_fraction"] = 0.58;
    const CalibrationDefinition d = read(j);
    ASSERT_TRUE(d.tests[1].solid_fraction);
    EXPECT_NEAR(*d.tests[1].solid_fraction, 0.14709 / (2650.0 * 0.06 * 0.06 * 0.025), 1e-12);
    EXPECT_NEAR(*d.tests[1].solid_fraction, 0.6167, 1e-4);
    EXPECT_TRUE(d.tests[1].solid_fraction_from_file);
    EXPECT_DOUBLE_EQ(*d.tests[0].solid_fraction, 0.58);
    const ShearCase c = read_shear_case(calibration_case_doc(d, {0.5, 1e8}, d.tests[1], 3), "run");
    EXPECT_DOUBLE_EQ(c.sample.preparation.target_solid_fraction, *d.tests[1].solid_fraction);
    // the base case deposits under gravity: refused
    j.erase("set");
    e = error_of(j);
    EXPECT_NE(e.find("/tests/0/solid_fraction"), std::string::npos) << e;
    EXPECT_NE(e.find("radius_expansion"), std::string::npos) << e;
    j["set"] = {{"sample.preparation", {{"method", "radius_expansion"}, {"target_solid_fraction", 0.6}}}};
    j["tests"][0]["solid_fraction"] = 0.8;
    EXPECT_NE(error_of(j).find("/tests/0/solid_fraction"), std::string::npos) << error_of(j);
    j["tests"][0]["solid_fraction"] = "from_the_file";
    EXPECT_NE(error_of(j).find("from_file"), std::string::npos) << error_of(j);
}

TEST(CalibrationDefinition, SpecimenHeightFromTheFileAndTheBoxChecked) {
    // lab.ini gives 25 mm; the case's sample is 25 mm too, so set it to 30
    // mm first to see which one the run takes.
    nlohmann::json j = good();
    j["set"] = {{"sample.height", 0.030}};
    j["tests"].push_back({{"name", "ini"}, {"file", "lab.ini"}, {"format", "dst1_ini"}});
    CalibrationDefinition d = read(j);
    EXPECT_FALSE(d.tests[0].specimen_height_m);  // the CSV gives no height: the case's
    ASSERT_TRUE(d.tests[1].specimen_height_m);
    EXPECT_DOUBLE_EQ(*d.tests[1].specimen_height_m, 0.025);
    EXPECT_TRUE(d.tests[1].specimen_height_from_file);
    ShearCase c = read_shear_case(calibration_case_doc(d, {0.5, 1e8}, d.tests[1], 3), "run");
    ASSERT_TRUE(c.sample.height);
    EXPECT_DOUBLE_EQ(*c.sample.height, 0.025);
    c = read_shear_case(calibration_case_doc(d, {0.5, 1e8}, d.tests[0], 3), "run");
    EXPECT_DOUBLE_EQ(*c.sample.height, 0.030);
    // "case" keeps the case's; a number is the height in m
    j["specimen_height"] = "case";
    d = read(j);
    EXPECT_FALSE(d.tests[1].specimen_height_m);
    j["tests"][1]["specimen_height"] = 0.027;
    d = read(j);
    ASSERT_TRUE(d.tests[1].specimen_height_m);
    EXPECT_DOUBLE_EQ(*d.tests[1].specimen_height_m, 0.027);
    EXPECT_FALSE(d.tests[1].specimen_height_from_file);
    j["tests"][1]["specimen_height"] = "from_the_file";
    std::string e = error_of(j);
    EXPECT_NE(e.find("/tests/1/specimen_height"), std::string::npos) << e;
    j["tests"][1]["specimen_height"] = 0.010;  // below the shear plane: the run is not a valid case
    e = error_of(j);
    EXPECT_NE(e.find("height"), std::string::npos) << e;
    j["tests"][1].erase("specimen_height");
    j.erase("specimen_height");
    // a base case sized by its particle count keeps it; an explicit height is refused
    j["set"] = {{"sample", {{"radius", {{"distribution", "uniform"}, {"min", 1.8e-3}, {"max", 2.7e-3}}},
                            {"count", 900},
                            {"seed", 1}}}};
    d = read(j);
    EXPECT_FALSE(d.tests[1].specimen_height_m);
    j["specimen_height"] = "from_file";
    e = error_of(j);
    EXPECT_NE(e.find("cal.json: /specimen_height"), std::string::npos) << e;
    EXPECT_NE(e.find("/sample/count"), std::string::npos) << e;
    j.erase("specimen_height");
    j.erase("set");
    // the file's box (lab.ini: 3600 mm^2, a 60 mm square) against the case's
    j["set"] = {{"box.width", 0.1}};
    e = error_of(j);
    EXPECT_NE(e.find("/tests/1/file"), std::string::npos) << e;
    EXPECT_NE(e.find("60 mm"), std::string::npos) << e;
    EXPECT_NE(e.find("100 mm"), std::string::npos) << e;
    EXPECT_NE(e.find("box.width"), std::string::npos) << e;
}

// The error of j names the JSON path `path` (with the file) and says `words`.
void expect_refused(const nlohmann::json& j, const std::string& path, const std::string& words) {
    const std::string e = error_of(j);
    EXPECT_NE(e.find(path), std::string::npos) << path << ": " << e;
    EXPECT_NE(e.find(words), std::string::npos) << words << ": " << e;
}

// Records and definitions that read without a syntax error but cannot be what
// the user meant: each refused before any run, naming where to look.
TEST(CalibrationDefinition, ImplausibleRecordsAndContradictionsAreRefused) {
    {
        std::ofstream f(scratch() / "negative.csv");
        f << "d_mm,F_N\n";
        for (int i = 0; i < 60; ++i) f << 0.05 * i << "," << -300.0 * 0.05 * i / (1.0 + 0.0025 * i * i) << "\n";
    }
    nlohmann::json j = good();
    j["tests"][0]["file"] = "negative.csv";
    expect_refused(j, "/tests/0/file", "sign reversed");
    // a force in kN declared as N: 0.15 N of shear under 441 N
    j = good();
    j["tests"][0]["columns"]["force_unit"] = "kN";  // against the column's name F_N
    expect_refused(j, "/tests/0/file", "its name says N, but it would be read in kN");
    j["tests"][0]["file"] = "lab_plain.csv";  // no unit in the names: 150 kN under 441 N
    j["tests"][0]["columns"]["displacement"] = "d";
    j["tests"][0]["columns"]["shear_force"] = "F";
    expect_refused(j, "/tests/0/file", "force unit");
    j = good();
    j["tests"][0]["normal_load"] = 4.41e6;  // 1.2 GPa on the 60 mm box
    expect_refused(j, "/tests/0/normal_load", "normal stress of 1.225e+06 kPa");
    j["tests"][0]["normal_load"] = 3.5e4;  // 9.7 MPa: a stress a test can have, but 150 N of shear under it
    expect_refused(j, "/tests/0/file", "normal load right");
    // one column in two roles
    j = good();
    j["tests"][0]["columns"]["shear_force"] = "d_mm";
    expect_refused(j, "/tests/0/columns/shear_force", "displacement");
    j = good();
    j["tests"][0]["columns"]["vertical_displacement"] = "F_N";
    expect_refused(j, "/tests/0/columns/vertical_displacement", "shear_force");
    j = good();
    j["tests"][0]["columns"]["vertical_unit"] = "um";
    expect_refused(j, "/tests/0/columns/vertical_unit", "vertical_displacement column");
    // one value for keys of two units
    j = good();
    j["parameters"][0].erase("path");
    j["parameters"][0]["paths"] = {"contact.friction", "material.shear_modulus"};
    j["parameters"].erase(1);
    expect_refused(j, "/parameters/0/paths/1", "one unit");
    // weights far beyond the NRMSE's scale, one initial point, fewer seeds than replicates
    j = good();
    j["objective"] = {{"peak_force", 1e308}};
    expect_refused(j, "/objective/peak_force", "");
    j = good();
    j["budget"]["initial_points"] = 1;
    expect_refused(j, "/budget/initial_points", ">= 2");
    j = good();
    j.erase("budget");
    j["seeds"] = {{"pool", 1}};
    expect_refused(j, "/seeds", "by default");
    // a dilation weight with a record that has no vertical displacement
    j = good();
    j["objective"] = {{"dilation", 1.0}};
    expect_refused(j, "/objective/dilation", "vertical displacement");
    // a directory where a measured file was expected
    j = good();
    j["tests"][0]["file"] = ".";
    expect_refused(j, "/tests/0/file", "got a directory");
    // keys the calibration sets for every run
    j = good();
    j["set"] = {{"sample.seed", 5}};
    expect_refused(j, "/set/sample.seed", "ignored");
    j = good();
    j["set"] = {{"protocol.normal_load", 1e4}};
    expect_refused(j, "/set/protocol.normal_load", "ignored");
}

TEST(CalibrationDefinition, WhatCannotBeFittedIsRefusedBeforeAnyRun) {
    // a record whose force never varies
    {
        std::ofstream f(scratch() / "flat.csv");
        f << "d_mm,F_N\n";
        for (int i = 0; i < 40; ++i) f << 0.05 * i << ",50\n";
    }
    nlohmann::json j = good();
    j["tests"][0]["file"] = "flat.csv";
    expect_refused(j, "/tests/0/file", "never varies");
    // a record longer than half the case's box (a unit given wrong)
    j = good();
    j["tests"][0]["columns"]["displacement_unit"] = "um";  // 2.95 mm read as um: 3 um of travel
    expect_refused(j, "/tests/0/file", "displacement_unit");
    j["set"] = {{"box.width", 0.005}, {"sample.radius.min", 0.2e-3}, {"sample.radius.max", 0.3e-3},
                {"box.gap", 0.1e-3}, {"protocol.max_displacement", 0.002}, {"protocol.time_step", 1e-6}};
    j["tests"][0]["columns"].erase("displacement_unit");
    expect_refused(j, "/tests/0/file", "half the base case's box");
    // a fitted key also set in "set"
    j = good();
    j["set"] = {{"contact.friction", 0.4}};
    expect_refused(j, "/parameters/0/path", "also set");
    // a unit that is not the case key's
    j = good();
    j["parameters"][1]["unit"] = "kg";
    expect_refused(j, "/parameters/1/unit", "is in Pa");
    j["parameters"][1]["unit"] = "Pa";
    EXPECT_EQ(error_of(j), "");
    // a base case that is a calibration file
    j = good();
    j["base_case"] = std::string(SHEARLAB_DATA_DIR) + "/calibrations/enschede_loose_dense.json";
    expect_refused(j, "/base_case", "expected a shear case file");
    // a path that is no key of the case is named as such, not asked its unit
    j = good();
    j["parameters"][0]["path"] = "contact.frictionn";
    expect_refused(j, "/parameters/0/path", "expected a number key of the base case");
}

TEST(CalibrationDefinition, BadEntriesNameTheFileAndPath) {
    {
        nlohmann::json j = good();
        j["tpyo"] = 1;
        const std::string m = error_of(j);
        EXPECT_NE(m.find("cal.json"), std::string::npos) << m;
        EXPECT_NE(m.find("tpyo"), std::string::npos) << m;
    }
    {
        nlohmann::json j = good();
        j["parameters"][0]["max"] = 0.1;  // below min
        const std::string m = error_of(j);
        EXPECT_NE(m.find("/parameters/0/max"), std::string::npos) << m;
    }
    {
        nlohmann::json j = good();
        j["parameters"][0]["path"] = "sample.seed";
        EXPECT_NE(error_of(j).find("/parameters/0/path"), std::string::npos);
    }
    {
        nlohmann::json j = good();
        j["parameters"][1]["min"] = -1.0;  // log scale needs > 0
        EXPECT_NE(error_of(j).find("/parameters/1/min"), std::string::npos);
    }
    {
        nlohmann::json j = good();
        j["tests"][0].erase("normal_load");  // a CSV does not give it
        const std::string m = error_of(j);
        EXPECT_NE(m.find("/tests/0/normal_load"), std::string::npos) << m;
    }
    {
        nlohmann::json j = good();
        j["tests"][0]["columns"]["shear_force"] = "force";  // no such column
        const std::string m = error_of(j);
        EXPECT_NE(m.find("/tests/0/file"), std::string::npos) << m;
        EXPECT_NE(m.find("lab.csv"), std::string::npos) << m;
    }
    {
        nlohmann::json j = good();
        j["budget"]["points"] = 5;  // less than 8 design points + 3 replicates
        EXPECT_NE(error_of(j).find("/budget/points"), std::string::npos);
        // 8 design points and 3 replicates fit, the calibrator's 3 refinement
        // steps do not: refused here, with the path, not later by the calibrator
        j["budget"]["points"] = 13;
        const std::string e = error_of(j);
        EXPECT_NE(e.find("/budget/points"), std::string::npos) << e;
        EXPECT_NE(e.find("14 points"), std::string::npos) << e;
        j["budget"]["points"] = 14;
        EXPECT_EQ(error_of(j), "");
    }
    {
        nlohmann::json j = good();
        j["parameters"][0]["max"] = 5.0;
        j["parameters"][0]["path"] = "contact.restitution";  // a bound the case refuses
        j["parameters"][0]["unit"] = "-";
        j["parameters"][0]["min"] = 0.1;
        EXPECT_NE(error_of(j).find("/parameters"), std::string::npos);
    }
    {
        nlohmann::json j = good();
        j["tests"][0]["held_out"] = true;  // nothing left to fit
        EXPECT_NE(error_of(j).find("/tests"), std::string::npos);
    }
    {
        nlohmann::json j = good();
        j["seeds"] = {{"first", 1}, {"pool", 2}};  // fewer seeds than replicates
        EXPECT_NE(error_of(j).find("/seeds"), std::string::npos);
    }
}

}  // namespace
}  // namespace shearlab

namespace shearlab {
namespace {

// The shipped dense calibration reads (it names the measured Enschede files,
// which are not part of the repository: skipped, saying so, where they are
// absent), and every test's target is its file's: mass / (2650 kg/m^3 x 3600
// mm^2 x height) of 159.99 g / 28 mm, 147.09 g / 25 mm, 143.55 g / 24 mm,
// 148.0 g / 25.5 mm.
TEST(CalibrationDefinition, ShippedDenseEnschedeCalibrationTakesItsFractionsFromTheFiles) {
    const std::string measured = std::string(SHEARLAB_SOURCE_DIR) + "/../shared/research/measured/enschede_sand_utwente_ASM";
    if (!std::filesystem::exists(measured))
        GTEST_SKIP() << "the measured Enschede files are not at " << measured
                     << " (../shared/research/measured is not part of the repository)";
    const CalibrationDefinition d =
        load_calibration(std::string(SHEARLAB_DATA_DIR) + "/calibrations/enschede_loose_dense.json");
    const double expected[] = {0.59894, 0.61673, 0.62697, 0.60838};
    ASSERT_EQ(d.tests.size(), 4u);
    for (std::size_t i = 0; i < 4; ++i) {
        ASSERT_TRUE(d.tests[i].solid_fraction) << d.tests[i].name;
        EXPECT_TRUE(d.tests[i].solid_fraction_from_file);
        EXPECT_NEAR(*d.tests[i].solid_fraction, expected[i], 1e-5) << d.tests[i].name;
    }
}

// Every shipped calibration file reads and validates, with the cases it
// builds (the finer-sphere and solid-fraction-offset ones use the step as a
// Rayleigh fraction and the offset key).
TEST(CalibrationDefinition, EveryShippedCalibrationReads) {
    const std::string measured = std::string(SHEARLAB_SOURCE_DIR) + "/../shared/research/measured/enschede_sand_utwente_ASM";
    if (!std::filesystem::exists(measured))
        GTEST_SKIP() << "the measured Enschede files are not at " << measured
                     << " (../shared/research/measured is not part of the repository)";
    std::size_t n = 0;
    for (const auto& e : std::filesystem::directory_iterator(std::string(SHEARLAB_DATA_DIR) + "/calibrations")) {
        if (e.path().extension() != ".json") continue;
        const nlohmann::json doc = load_json_file(e.path().string());
        if (doc.contains("effects")) continue;  // a loop: LoopDefinition.* reads those
        EXPECT_NO_THROW((void)load_calibration(e.path().string())) << e.path();
        ++n;
    }
    EXPECT_GE(n, 4u);
}

// lab.ini with `from` replaced by `to`, written as `name` in the scratch dir.
std::string ini_variant(const std::string& name, const std::string& from, const std::string& to,
                        const std::string& appended = "") {
    std::ifstream in(scratch() / "lab.ini");
    std::stringstream ss;
    ss << in.rdbuf();
    std::string text = ss.str();
    if (!from.empty()) text.replace(text.rfind(from), from.size(), to);
    std::ofstream(scratch() / name) << text << appended;
    return name;
}

TEST(CalibrationDefinition, AStageIsNamedAndContradictoryLoadsNeedTheUsersLoad) {
    nlohmann::json j = good();
    // a restarted test: refused without "stage", read with it; a csv takes none
    std::ostringstream xs, fs_;
    for (int i = 0; i < 30; ++i) {
        xs << (i ? "," : "") << 0.05 * i;
        fs_ << (i ? "," : "") << 250.0 * 0.05 * i / (1.0 + 0.0025 * i * i);
    }
    const std::string restarted = ini_variant("restarted.ini", "", "",
                                              "\n[Shearing Stage1]\nWeight Applied=45.000000\nHorizontal Displacement=\"" +
                                                  xs.str() + "\"\nForce=\"" + fs_.str() + "\"\n");
    j["tests"] = {{{"name", "ini"}, {"file", restarted}, {"format", "dst1_ini"}}};
    std::string e = error_of(j);
    EXPECT_NE(e.find("/tests/0/file"), std::string::npos) << e;
    EXPECT_NE(e.find("more than one shearing stage"), std::string::npos) << e;
    j["tests"][0]["stage"] = "Shearing Stage1";
    const CalibrationDefinition d = read(j);
    EXPECT_EQ(d.tests[0].measured.stage, "Shearing Stage1");
    EXPECT_EQ(d.tests[0].measured.size(), 30u);
    nlohmann::json c = good();
    c["tests"][0]["stage"] = "Shearing Stage1";
    expect_refused(c, "/tests/0/stage", "only a dst1_ini test");
    // the shearing stage's 90 kg against the consolidation's 45 kg and 122.6 kPa
    j = good();
    j["tests"] = {{{"name", "ini"}, {"file", ini_variant("heavy.ini", "Weight Applied=45.000000", "Weight Applied=90.000000")},
                   {"format", "dst1_ini"}}};
    expect_refused(j, "/tests/0/normal_load", "states it differently");
    j["tests"][0]["normal_load"] = 441.45;
    const CalibrationDefinition h = read(j);
    EXPECT_DOUBLE_EQ(h.tests[0].normal_load, 441.45);
    ASSERT_FALSE(h.tests[0].measured.notes.empty());
    EXPECT_NE(h.tests[0].measured.notes.back().find("/normal_load 441.45 N is used"), std::string::npos)
        << h.tests[0].measured.notes.back();
    // a load given that replaces an agreeing file's: noted
    j = good();
    j["tests"] = {{{"name", "ini"}, {"file", "lab.ini"}, {"format", "dst1_ini"}, {"normal_load", 883.0}}};
    const CalibrationDefinition o = read(j);
    ASSERT_FALSE(o.tests[0].measured.notes.empty());
    EXPECT_NE(o.tests[0].measured.notes.back().find("replaces the file's 441.45 N"), std::string::npos)
        << o.tests[0].measured.notes.back();
}

TEST(CalibrationDefinition, ThePreparationIsCheckedAgainstTheRecordWhereItWasGiven) {
    // lab.csv: 60 points over 2.95 mm
    nlohmann::json j = good();
    j["preparation"] = {{"resample_step", 1.5e-3}};  // 2 points
    expect_refused(j, "/preparation/resample_step", "20 to 100000 points");
    j["preparation"] = {{"resample_step", 1e-12}};  // 3e9 points
    expect_refused(j, "/preparation/resample_step", "2.95e+09 points");
    j.erase("preparation");
    j["tests"][0]["preparation"] = {{"resample_step", 1e-3}};  // the test's own: named there
    expect_refused(j, "/tests/0/preparation/resample_step", "3 points");
    j["tests"][0]["preparation"] = {{"resample_step", 0.1e-3}};  // 30 points: read
    EXPECT_EQ(read(j).tests[0].measured.size(), 30u);
    j["tests"][0]["preparation"] = {{"zero_force_points", 61}};
    expect_refused(j, "/tests/0/preparation/zero_force_points", "at most the record's 60 points");
}

TEST(CalibrationDefinition, OneFileTwiceAndABatchPastTheBudgetAreRefused) {
    nlohmann::json j = good();
    j["tests"].push_back(j["tests"][0]);
    j["tests"][1]["name"] = "lab_again";
    expect_refused(j, "/tests/1/file", "is test \"lab\" already");
    // the same file with other columns (a lab's file of several tests side by side) is two tests
    std::ofstream(scratch() / "two.csv") << [] {
        std::ostringstream os;
        os << "d_mm,F_N,G_N\n";
        for (int i = 0; i < 60; ++i) os << 0.05 * i << "," << 300.0 * 0.05 * i / (1.0 + 0.0025 * i * i) << ","
                                        << 250.0 * 0.05 * i / (1.0 + 0.0025 * i * i) << "\n";
        return os.str();
    }();
    j = good();
    j["tests"][0]["file"] = "two.csv";
    j["tests"].push_back(j["tests"][0]);
    j["tests"][1]["name"] = "lab_g";
    j["tests"][1]["columns"]["shear_force"] = "G_N";
    EXPECT_EQ(error_of(j), "");
    j = good();
    j["budget"] = {{"points", 20}, {"batch", 13}, {"replicates", 3}};  // 8 design points: 12 left
    expect_refused(j, "/budget/batch", "at most the points left for the search");
    j["budget"]["batch"] = 12;
    EXPECT_EQ(error_of(j), "");
}

TEST(CalibrationDefinition, AnErrorIsNamedWhereTheUserWroteIt) {
    // a misspelt path with its unit given: at the path, not at /parameters
    nlohmann::json j = good();
    j["parameters"][0]["path"] = "contact.frictoin";
    j["parameters"][0]["unit"] = "-";
    expect_refused(j, "/parameters/0/path", "expected a number key of the base case, got 'contact.frictoin'");
    // a value "set" gives that the case refuses: at its key in "set", not the base case's file
    j = good();
    j["set"] = {{"contact.restitution", "0.5"}};
    const std::string e = error_of(j);
    EXPECT_NE(e.find("cal.json: /set/contact.restitution: makes the base case invalid (/contact/restitution)"),
              std::string::npos)
        << e;
    EXPECT_EQ(e.find("enschede_sand.json"), std::string::npos) << e;
}

// A folder made from another definition is refused before any run, naming
// what differs; so is a definition.json that cannot be read.
TEST(CalibrationDefinition, AFolderOfAnotherCalibrationIsRefusedBeforeAnyRun) {
    const CalibrationDefinition d = read(good());
    const fs::path dir = scratch() / "identity";
    fs::create_directories(dir);
    nlohmann::json id = calibration_identity(d);
    EXPECT_EQ(id["calibrator_revision"].get<int>(), k_calibrator_revision);
    EXPECT_EQ(id["budget"]["points"].get<int>(), 20);
    id["budget"]["points"] = 21;
    id["calibrator_revision"] = k_calibrator_revision - 1;
    std::ofstream(dir / "definition.json") << id.dump(1);
    DemCalibrationOptions o;
    o.out_dir = dir.string();
    for (const bool write : {true, false}) {
        o.write_results = write;
        try {
            (void)run_dem_calibration(d, o);
            ADD_FAILURE() << "another calibration's folder was taken";
        } catch (const StudyDirectoryMismatch& e) {
            const std::string w = e.what();
            EXPECT_NE(w.find("/budget"), std::string::npos) << w;
            EXPECT_NE(w.find("the search's revision"), std::string::npos) << w;
            EXPECT_NE(w.find(write ? "resume only with the definition" : "name another --from"), std::string::npos)
                << w;
        }
    }
    EXPECT_FALSE(fs::exists(dir / "runs"));  // nothing was run or made
    // another test record (the same names, other forces): named
    id = calibration_identity(d);
    id["tests"][0]["record"] = "0000000000000000";
    std::ofstream(dir / "definition.json") << id.dump(1);
    o.write_results = true;
    try {
        (void)run_dem_calibration(d, o);
        ADD_FAILURE() << "a folder of another record was taken";
    } catch (const StudyDirectoryMismatch& e) {
        EXPECT_NE(std::string(e.what()).find("the record of test lab"), std::string::npos) << e.what();
    }
    std::ofstream(dir / "definition.json") << "{ truncated";
    EXPECT_THROW((void)run_dem_calibration(d, o), StudyDirectoryMismatch);
    // a folder made before definition.json existed, resumed with another
    // definition: refused by its first batch, and not given this one's
    // definition.json (a resume with the right one would be refused after)
    const fs::path legacy = scratch() / "legacy";
    fs::create_directories(legacy / "runs" / "batch_000");
    std::ofstream(legacy / "runs" / "batch_000" / "study.json") << R"({"study": {"description": "another"}})" << "\n";
    o.out_dir = legacy.string();
    EXPECT_THROW((void)run_dem_calibration(d, o), StudyDirectoryMismatch);
    EXPECT_FALSE(fs::exists(legacy / "definition.json"));
    // a description is not part of it, nor where the files lie (the same
    // record under another name)
    nlohmann::json j = good();
    j["description"] = "another note";
    EXPECT_EQ(calibration_identity(read(j)), calibration_identity(d));
    j["tests"][0]["file"] = "lab_copy.csv";
    j["base_case"] = std::string(SHEARLAB_DATA_DIR) + "/cases/../cases/enschede_sand.json";
    EXPECT_EQ(calibration_identity(read(j)), calibration_identity(d));
    // nor how it is spelt: "paths" for "path", a default written out, a value
    // moved from "set" into the base case's values
    j = good();
    j["parameters"][0].erase("path");
    j["parameters"][0]["paths"] = {"contact.friction"};
    j["budget"]["initial_points"] = 0;
    EXPECT_EQ(calibration_identity(read(j)), calibration_identity(d));
    // what changes the runs is: another bound, another record's preparation
    j["parameters"][0]["max"] = 0.8;
    EXPECT_NE(calibration_identity(read(j)), calibration_identity(d));
    j = good();
    j["preparation"] = {{"resample_step", 1e-4}};
    EXPECT_NE(calibration_identity(read(j))["tests"][0]["record"], calibration_identity(d)["tests"][0]["record"]);
}

}  // namespace
}  // namespace shearlab
