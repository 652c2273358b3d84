// Implausible but well-typed input is refused before running, naming the JSON
// path, the bound and its unit; bond counts are reported; a stopped run leaves
// no summary, only its reason.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

#include <nlohmann/json.hpp>

#include "study/io/scene.hpp"
#include "study/io/shear_case.hpp"
#include "study/protocol/scene_runner.hpp"
#include "tests/temp_dir.hpp"

namespace shearlab {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

std::string error_of_case(const std::vector<std::string>& overrides) {
    try {
        (void)load_shear_case(std::string(SHEARLAB_DATA_DIR) + "/cases/calibrated.json", overrides);
    } catch (const SpecError& e) {
        return e.what();
    }
    return "";
}

// The two values of the issue: refused, naming the path, the step count, the
// bound and its unit; the override key lets a user run them anyway.
TEST(Plausibility, ShearCaseStepCountsAboveTheBoundAreRefused) {
    EXPECT_EQ(error_of_case({}), "");
    const std::string a = error_of_case({"protocol.reequilibrate_time=1e300"});
    EXPECT_NE(a.find("/protocol/reequilibrate_time: gives 2e+305 steps"), std::string::npos) << a;
    EXPECT_NE(a.find("/protocol/max_steps = 1e+07 steps per stage"), std::string::npos) << a;
    const std::string b = error_of_case({"protocol.shear_speed=1e-300"});
    EXPECT_NE(b.find("/protocol/shear_speed: gives 3e+303 steps"), std::string::npos) << b;
    EXPECT_NE(b.find("max_displacement / (shear_speed x time_step)"), std::string::npos) << b;
    const std::string c = error_of_case({"protocol.time_step=1e-300"});
    EXPECT_NE(c.find("/protocol/reequilibrate_time: gives"), std::string::npos) << c;
    EXPECT_EQ(error_of_case({"protocol.shear_speed=1e-6", "protocol.max_steps=1e12"}), "");
    EXPECT_NE(error_of_case({"protocol.shear_speed=1e-6"}).find("/protocol/shear_speed"), std::string::npos);
}

// A ring that moves more than 1 % of the smallest radius a step is refused
// when the case is read, with the step the run computes (also from a
// rayleigh_fraction); the speeds the shipped cases and studies use read.
TEST(Plausibility, ShearSpeedAboveOnePercentOfARadiusPerStepIsRefused) {
    const std::string a = error_of_case({"protocol.shear_speed=1e3"});
    EXPECT_NE(a.find("calibrated.json: /protocol/shear_speed: moves the ring 5 mm per time step"), std::string::npos) << a;
    EXPECT_NE(a.find("more than 1 % of the smallest sphere's radius (/sample/radius/min 1.33 mm)"), std::string::npos) << a;
    EXPECT_NE(a.find("expected a shear_speed <= 2.66 m/s"), std::string::npos) << a;
    EXPECT_EQ(error_of_case({"protocol.shear_speed=2.6"}), "");
    EXPECT_NE(error_of_case({"protocol.shear_speed=2.7"}).find("/protocol/shear_speed"), std::string::npos);
    // a step from the material: 0.5 of the Rayleigh step (25 us) lets 0.53 m/s through, not 0.6
    EXPECT_EQ(error_of_case({"protocol.time_step={\"rayleigh_fraction\": 0.5}", "protocol.shear_speed=0.5"}), "");
    const std::string b = error_of_case({"protocol.time_step={\"rayleigh_fraction\": 0.5}", "protocol.shear_speed=0.6"});
    EXPECT_NE(b.find("/protocol/shear_speed: moves the ring 0.01503 mm per time step"), std::string::npos) << b;
    EXPECT_NE(b.find("with time_step 2.505e-05 s"), std::string::npos) << b;
}

// A sample of more than 5e6 particles (a height over a wide box, or a count)
// is refused when the case is read, with the estimate and the keys that make
// it; a box of 1e6 m died of std::bad_alloc.
TEST(Plausibility, SampleOfTooManyParticlesIsRefused) {
    const std::string file = std::string(SHEARLAB_DATA_DIR) + "/cases/enschede_sand.json";
    const auto error_of = [&](const std::vector<std::string>& overrides) {
        try {
            (void)load_shear_case(file, overrides);
        } catch (const SpecError& e) {
            return std::string(e.what());
        }
        return std::string();
    };
    const std::string a = error_of({"box.width=1e6"});
    EXPECT_NE(a.find("enschede_sand.json: /sample/height: gives about 3.02e+17 particles (/sample/height 25 mm x the "
                     "area of /box/width 1e+09 mm x /sample/solid_fraction_guess 0.6 / the mean volume of "
                     "/sample/radius, 1.8-2.7 mm), above the bound of 5e+06 particles"),
              std::string::npos)
        << a;
    EXPECT_NE(a.find("a narrower /box/width"), std::string::npos) << a;
    // 0.5 m square: 1.5e6 particles, allowed
    EXPECT_EQ(error_of({"box.width=0.5", "protocol.max_displacement=0.005"}), "");
    const std::string b = error_of_case({"sample.radius={\"distribution\": \"constant\", \"value\": 1e-5}"});
    EXPECT_NE(b.find("calibrated.json: /sample/height: gives about 6.75e+09 particles"), std::string::npos) << b;
    EXPECT_NE(b.find("/sample/radius, 0.01 mm)"), std::string::npos) << b;
    json doc = load_json_file(file);
    doc["sample"].erase("height");
    doc["sample"]["count"] = 6000000;
    try {
        (void)read_shear_case(doc, "case.json");
        ADD_FAILURE() << "accepted";
    } catch (const SpecError& e) {
        EXPECT_NE(std::string(e.what()).find("case.json: /sample/count: expected an integer in [1, 5000000]"),
                  std::string::npos)
            << e.what();
    }
}

json scene(double gap, double max_overlap = -1.0) {
    json j = json::parse(R"({
      "materials": [{"name": "soil", "shear_modulus": 1.0e7, "poisson_ratio": 0.25, "density": 2000}],
      "interactions": [{"materials": ["soil", "soil"], "restitution": 0.5, "friction": 0.4}],
      "particles": [
        {"id": 1, "material": "soil", "radius": 0.002, "position": [0, 0, 0]},
        {"id": 2, "material": "soil", "radius": 0.001, "position": [0.003, 0, 0]}
      ],
      "time_step": {"rayleigh_fraction": 0.2},
      "stages": [{"steps": 200}],
      "outputs": {"time_series_every": 50, "vtk": false, "csv": false}
    })");
    j["particles"][1]["position"][0] = 0.003 + gap;
    if (max_overlap >= 0.0) j["max_initial_overlap"] = max_overlap;
    return j;
}

json bonded(json j, double contact_gap) {
    j["bonds"] = json::parse(R"({"pairs": [{"materials": ["soil", "soil"], "radius_scale": 0.5,
        "normal_stiffness": 1e11, "shear_stiffness": 5e10, "normal_strength": 1e7, "shear_strength": 1e7}]})");
    j["bonds"]["contact_gap"] = contact_gap;
    return j;
}

std::string run(const json& j, const fs::path& out) {
    try {
        Scene s = build_scene(parse_scene(j, "scene.json"));
        RunOptions o;
        o.out_dir = out.string();
        (void)run_scene(s, o);
    } catch (const std::exception& e) {
        return e.what();
    }
    return "";
}

std::string slurp(const fs::path& p) {
    std::ifstream in(p);
    std::stringstream ss;
    ss << in.rdbuf();
    return ss.str();
}

// 0.2 of the smaller radius overlap (0.2 mm on 1 mm) is refused (bound 0.05),
// naming both particles, the bound and the override key; with
// max_initial_overlap 0.3 it runs (and the spheres are pushed apart). The
// refused run leaves FAILED and no run.json; the finished one the reverse.
TEST(Plausibility, InitialOverlapAboveTheBoundIsRefused) {
    const test::TempDir tmp("plausibility_overlap");
    const std::string e = run(scene(-2e-4), tmp.path() / "a");
    EXPECT_NE(e.find("scene.json: /max_initial_overlap: particles 1 and 2 overlap by 0.2 of the smaller radius"),
              std::string::npos)
        << e;
    EXPECT_NE(e.find("above the bound 0.05"), std::string::npos) << e;
    EXPECT_TRUE(fs::exists(tmp.path() / "a" / "FAILED"));
    EXPECT_FALSE(fs::exists(tmp.path() / "a" / "run.json"));
    EXPECT_NE(slurp(tmp.path() / "a" / "run.log").find("FAILED: "), std::string::npos);
    EXPECT_EQ(run(scene(-2e-4, 0.3), tmp.path() / "a"), "");
    EXPECT_FALSE(fs::exists(tmp.path() / "a" / "FAILED"));
    const json rj = json::parse(slurp(tmp.path() / "a" / "run.json"));
    EXPECT_EQ(rj["status"], "ok");
    EXPECT_NEAR(rj["checks"]["initial_overlap_fraction"].get<double>(), 0.2, 1e-9);
    EXPECT_EQ(run(scene(1e-5), tmp.path() / "b"), "");  // apart: runs
}

// Stages longer than /max_steps are refused before running.
TEST(Plausibility, SceneStepCountAboveTheBoundIsRefused) {
    json j = scene(1e-5);
    j["stages"] = json::array({json{{"steps", 100}}, json{{"duration", 1e3}}});
    try {
        (void)build_scene(parse_scene(j, "scene.json"));
        FAIL() << "accepted";
    } catch (const SpecError& err) {
        const std::string m = err.what();
        EXPECT_EQ(err.path(), "/stages/1/duration") << m;
        EXPECT_NE(m.find("above the bound /max_steps = 1e+08 steps"), std::string::npos) << m;
    }
    j["max_steps"] = 1e30;
    j["stages"] = json::array({json{{"steps", 10}}});
    EXPECT_NO_THROW((void)build_scene(parse_scene(j, "scene.json")));
}

// Bonds that form at the first step are counted in the t = 0 row of the time
// series, in run.log and run.json; zero bonds where bonds were asked for is a
// warning in run.log and run.json (the run goes on: a sweep over the install
// gap may reach zero on purpose).
TEST(Plausibility, BondCountsAreReportedFromTheFirstRow) {
    const test::TempDir tmp("plausibility_bonds");
    ASSERT_EQ(run(bonded(scene(1e-6), 1e-5), tmp.path() / "b"), "");
    const std::string ts = slurp(tmp.path() / "b" / "time_series.csv");
    std::istringstream rows(ts);
    std::string header, first;
    std::getline(rows, header);
    std::getline(rows, first);
    // the column of intact bonds
    int col = 0, at = -1;
    std::istringstream h(header);
    for (std::string c; std::getline(h, c, ','); ++col)
        if (c.find("bonds_intact") == 0) at = col;
    ASSERT_GE(at, 0) << header;
    std::istringstream f(first);
    std::string v;
    for (int k = 0; k <= at; ++k) std::getline(f, v, ',');
    EXPECT_EQ(std::stod(v), 1.0) << first;
    const json rj = json::parse(slurp(tmp.path() / "b" / "run.json"));
    EXPECT_EQ(rj["bonds"]["bonds_installed"], 1);
    EXPECT_EQ(rj["bonds"]["bonds_intact_at_end"], 1);
    EXPECT_TRUE(rj["warnings"].empty());
    EXPECT_NE(slurp(tmp.path() / "b" / "run.log").find("bonds: 1 installed at t = 0"), std::string::npos);

    ASSERT_EQ(run(bonded(scene(1e-4), 1e-5), tmp.path() / "z"), "");  // 0.1 mm apart, gap 0.01 mm
    const json rz = json::parse(slurp(tmp.path() / "z" / "run.json"));
    EXPECT_EQ(rz["bonds"]["bonds_installed"], 0);
    ASSERT_EQ(rz["warnings"].size(), 1u);
    EXPECT_NE(rz["warnings"][0].get<std::string>().find("none was installed"), std::string::npos);
    EXPECT_NE(slurp(tmp.path() / "z" / "run.log").find("warning: bonds were asked for"), std::string::npos);
}

}  // namespace
}  // namespace shearlab
