// Scene files: every validation rule names the file and the JSON path; a
// valid scene builds the expected simulation; generation is deterministic and
// non-overlapping; particle files in the three accepted layouts; the CLI exit
// code; and two shipped scenes reproduce their analytic results.
#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string>

#include <sys/wait.h>

#include <nlohmann/json.hpp>

#include "core/exec/parallel.hpp"
#include "tests/temp_dir.hpp"
#include "study/io/scene.hpp"
#include "study/protocol/scene_runner.hpp"

namespace shearlab {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

// A fresh directory of its own for the running test (unique per process, so
// two test runs on one machine never delete each other's files).
test::TempDir test_dir() {
    const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
    return test::TempDir(std::string("scene_") + info->test_suite_name() + "_" + info->name());
}

void write_file(const fs::path& p, const std::string& text) {
    std::ofstream out(p);
    out << text;
}

// A small valid scene: two materials, two spheres, a floor, one stage.
json base_scene() {
    return json::parse(R"({
      "materials": [
        {"name": "soil", "shear_modulus": 1.0e7, "poisson_ratio": 0.25, "density": 2000},
        {"name": "steel", "shear_modulus": 7.9e10, "poisson_ratio": 0.3, "density": 7800}
      ],
      "interactions": [
        {"materials": ["soil", "soil"], "restitution": 0.5, "friction": 0.4, "rolling_friction": 0.1},
        {"materials": ["soil", "steel"], "restitution": 0.6, "friction": 0.3}
      ],
      "particles": [
        {"id": 7, "material": "soil", "radius": 0.002, "position": [0, 0, 0.01], "velocity": [0, 0, -1]},
        {"material": "soil", "radius": 0.003, "position": [0.01, 0, 0.01], "angular_velocity": [0, 2, 0]}
      ],
      "walls": [{"name": "floor", "type": "plane", "material": "steel", "point": [0, 0, 0], "normal": [0, 0, 1],
                 "velocity": [0.1, 0, 0]}],
      "gravity": [0, 0, -9.81],
      "time_step": {"fixed": 1.0e-6},
      "skin": 0.0005,
      "stages": [{"name": "a", "duration": 1.0e-4}, {"steps": 25}],
      "outputs": {"time_series_every": 10, "snapshot_every": 0}
    })");
}

// Parses and builds `j` as "scene.json" and expects a SpecError at `path`
// whose message contains `expect`.
void expect_error(const json& j, const std::string& path, const std::string& expect) {
    try {
        (void)build_scene(parse_scene(j, "scene.json"));
        FAIL() << "no error for " << path;
    } catch (const SpecError& e) {
        const std::string msg = e.what();
        EXPECT_EQ(e.file(), "scene.json");
        EXPECT_EQ(e.path(), path) << msg;
        EXPECT_EQ(msg.rfind("scene.json: " + path + ": ", 0), 0u) << msg;
        EXPECT_NE(msg.find(expect), std::string::npos) << msg;
    }
}

TEST(Scene, ValidSceneBuildsTheExpectedSimulation) {
    const Scene s = build_scene(parse_scene(base_scene(), "scene.json"));
    const Simulation& sim = s.sim;
    ASSERT_EQ(sim.materials.size(), 2);
    EXPECT_EQ(sim.materials.material(1).name, "steel");
    EXPECT_DOUBLE_EQ(sim.materials.interaction(0, 0).rolling_friction, 0.1);
    EXPECT_DOUBLE_EQ(sim.materials.interaction(1, 0).restitution, 0.6);
    EXPECT_DOUBLE_EQ(sim.materials.interaction(0, 1).rolling_friction, 0.0);  // default
    ASSERT_EQ(sim.particles.size(), 2u);
    EXPECT_EQ(sim.particles.id[0], 7);
    EXPECT_EQ(sim.particles.id[1], 8);  // counts up from the largest given id
    EXPECT_DOUBLE_EQ(sim.particles.radius[1], 0.003);
    EXPECT_DOUBLE_EQ(sim.particles.mass[0], 2000.0 * 4.0 / 3.0 * k_pi * 8e-9);
    EXPECT_EQ(sim.particles.v[0], Vec3(0, 0, -1));
    EXPECT_EQ(sim.particles.omega[1], Vec3(0, 2, 0));
    EXPECT_EQ(sim.gravity, Vec3(0, 0, -9.81));
    ASSERT_EQ(sim.walls.size(), 1u);
    EXPECT_EQ(sim.walls[0].name, "floor");
    EXPECT_EQ(sim.walls[0].kind, WallKind::plane);
    EXPECT_EQ(sim.walls[0].material, 1);
    EXPECT_EQ(sim.walls[0].velocity, Vec3(0.1, 0, 0));
    EXPECT_DOUBLE_EQ(sim.skin, 0.0005);
    EXPECT_DOUBLE_EQ(sim.dt(), 1.0e-6);
    EXPECT_EQ(sim.contact_model().name(), "hertz/mindlin/none");
    ASSERT_EQ(s.plan.stages.size(), 2u);
    EXPECT_EQ(s.plan.stages[0].name, "a");
    EXPECT_EQ(s.plan.stages[0].steps, 100u);  // 1e-4 s / 1e-6 s
    EXPECT_EQ(s.plan.stages[1].name, "stage1");
    EXPECT_EQ(s.plan.stages[1].steps, 25u);
    EXPECT_EQ(s.plan.outputs.time_series_every, 10);
    EXPECT_EQ(s.time_step_mode, "fixed");
    const TimeStepReport r = sim.time_step_report();
    EXPECT_NEAR(r.fraction, 1e-6 / r.rayleigh, 1e-15);
}

TEST(Scene, AWallMayTurnWithAReach) {
    json j = base_scene();
    j["walls"][0]["angular_velocity"] = {0, 0, 3};
    j["walls"][0]["reach"] = 0.05;
    const Scene s = build_scene(parse_scene(j, "scene.json"));
    EXPECT_EQ(s.sim.walls[0].angular_velocity, Vec3(0, 0, 3));
    EXPECT_DOUBLE_EQ(s.sim.walls[0].reach, 0.05);
    // a turning wall needs its reach (the neighbour list follows its surface with it)
    j["walls"][0].erase("reach");
    expect_error(j, "/walls/0/reach", "> 0 m (needed when angular_velocity is not zero)");
    j["walls"][0]["reach"] = -1.0;
    expect_error(j, "/walls/0/reach", ">= 0 (m)");
}

TEST(Scene, RayleighFractionSetsTheStepFromTheSmallestParticle) {
    json j = base_scene();
    j["time_step"] = {{"rayleigh_fraction", 0.2}};
    const Scene s = build_scene(parse_scene(j, "scene.json"));
    // t_R = pi R sqrt(rho/G) / (0.1631 nu + 0.8766) for R = 2 mm, METHOD.md
    const double t_r = k_pi * 0.002 * std::sqrt(2000.0 / 1.0e7) / (0.1631 * 0.25 + 0.8766);
    EXPECT_NEAR(s.sim.dt(), 0.2 * t_r, 1e-12 * t_r);
    EXPECT_NEAR(s.sim.time_step_report().fraction, 0.2, 1e-12);
}

TEST(Scene, UnknownKeysAreRejectedWithASuggestion) {
    json j = base_scene();
    j["materail"] = 1;
    expect_error(j, "/materail", "(did you mean 'materials'?), got unknown key 'materail'");
    j = base_scene();
    j["materials"][0]["poison_ratio"] = 0.3;
    expect_error(j, "/materials/0/poison_ratio", "did you mean 'poisson_ratio'");
    j = base_scene();
    j["walls"][0]["radius"] = 0.3;  // a cylinder key on a plane
    expect_error(j, "/walls/0/radius", "unknown key 'radius'");
    j = base_scene();
    j["outputs"]["vtk_every"] = 3;
    expect_error(j, "/outputs/vtk_every", "unknown key");
}

TEST(Scene, WrongTypesAreRejected) {
    json j = base_scene();
    j["materials"][0]["shear_modulus"] = "1e7";
    expect_error(j, "/materials/0/shear_modulus", "expected a number > 0 (Pa), got string \"1e7\"");
    j = base_scene();
    j["particles"][0]["radius"] = true;
    expect_error(j, "/particles/0/radius", "got boolean true");
    j = base_scene();
    j["particles"][0]["position"] = json::array({0, 0});
    expect_error(j, "/particles/0/position", "expected an array of 3 numbers");
    j = base_scene();
    j["particles"][0]["position"][2] = "up";
    expect_error(j, "/particles/0/position/2", "got string \"up\"");
    j = base_scene();
    j["stages"][1]["steps"] = 2.5;
    expect_error(j, "/stages/1/steps", "expected an integer");
    j = base_scene();
    j["materials"] = json::object();
    expect_error(j, "/materials", "expected an array");
    j = base_scene();
    j["outputs"]["vtk"] = 1;
    expect_error(j, "/outputs/vtk", "expected a boolean");
}

TEST(Scene, OutOfRangeValuesAreRejectedWithTheirUnits) {
    json j = base_scene();
    j["particles"][1]["radius"] = -0.001;
    expect_error(j, "/particles/1/radius", "expected a number > 0 (m), got -0.001");
    for (double nu : {0.5, -1.0, 0.7}) {
        j = base_scene();
        j["materials"][1]["poisson_ratio"] = nu;
        expect_error(j, "/materials/1/poisson_ratio", "expected a number in (-1, 0.5)");
    }
    for (double e : {0.0, 1.2, -0.5}) {
        j = base_scene();
        j["interactions"][1]["restitution"] = e;
        expect_error(j, "/interactions/1/restitution", "expected a number in (0, 1]");
    }
    j = base_scene();
    j["interactions"][0]["friction"] = -0.1;
    expect_error(j, "/interactions/0/friction", "expected a number >= 0");
    j = base_scene();
    j["materials"][0]["density"] = 0;
    expect_error(j, "/materials/0/density", "expected a number > 0 (kg/m^3), got 0");
    j = base_scene();
    j["time_step"] = {{"fixed", 1.0}};  // far above the Rayleigh step
    expect_error(j, "/time_step/fixed", "Rayleigh step");
    j = base_scene();
    j["time_step"]["rayleigh_fraction"] = 0.1;  // both keys
    expect_error(j, "/time_step", "exactly one of the keys fixed, rayleigh_fraction");
}

TEST(Scene, AStepAboveRayleighIsAcceptedWhenAllowed) {
    json j = base_scene();
    j["time_step"] = {{"fixed", 1.0e-3}, {"allow_above_rayleigh", true}};
    const Scene s = build_scene(parse_scene(j, "scene.json"));
    EXPECT_GT(s.sim.time_step_report().fraction, 1.0);
}

TEST(Scene, MissingKeysAndUnknownNamesAreRejected) {
    json j = base_scene();
    j["materials"][0].erase("density");
    expect_error(j, "/materials/0/density", "got nothing (required key is missing)");
    j = base_scene();
    j["particles"][0]["material"] = "sand";
    expect_error(j, "/particles/0/material", "the name of a material in /materials (soil, steel)");
    j = base_scene();
    j["interactions"][1]["materials"][1] = "stel";
    expect_error(j, "/interactions/1/materials/1", "got string \"stel\"");
    j = base_scene();
    j["walls"][0]["material"] = "glass";
    expect_error(j, "/walls/0/material", "the name of a material");
    j = base_scene();
    j["interactions"].erase(1);  // no soil-steel interaction for the floor
    expect_error(j, "/interactions", "wall 'floor'");
    j = base_scene();
    j["particles"][1]["id"] = 7;
    expect_error(j, "/particles/1/id", "unique particle id, got 7 already used by /particles/0");
}

TEST(Scene, UnknownContactLawsAreRejected) {
    json j = base_scene();
    j["contact_law"] = {{"normal", "hooke"}};
    expect_error(j, "/contact_law/normal", "expected one of hertz, linear, got string \"hooke\"");
    j = base_scene();
    j["contact_law"] = {{"normal", "hertz"}, {"tangential", "linear"}};  // valid words, not compiled
    expect_error(j, "/contact_law", "compiled");
    j = base_scene();
    j["contact_law"] = {{"normal", "linear"}, {"tangential", "linear"}};  // needs stiffnesses
    expect_error(j, "/interactions/0/normal_stiffness", "contact_law.normal is linear");
    for (auto& in : j["interactions"]) {
        in["normal_stiffness"] = 1e5;
        in["tangential_stiffness"] = 5e4;
    }
    const Scene s = build_scene(parse_scene(j, "scene.json"));
    EXPECT_EQ(s.sim.contact_model().name(), "linear/linear/none");
}

TEST(Scene, MissingParticleFileIsNamed) {
    const test::TempDir tmp = test_dir();
    const fs::path& d = tmp.path();
    json j = base_scene();
    j["particles"] = {{"file", {{"path", "no_such_packing.txt"}, {"material", "soil"}}}};
    const fs::path scene = d / "scene.json";
    write_file(scene, j.dump(2));
    try {
        (void)load_scene(scene.string());
        FAIL() << "no error";
    } catch (const SpecError& e) {
        const std::string msg = e.what();
        EXPECT_EQ(e.path(), "/particles/file/path");
        EXPECT_EQ(msg.rfind(scene.string() + ": /particles/file/path: expected an existing particle file", 0), 0u)
            << msg;
        EXPECT_NE(msg.find("no_such_packing.txt"), std::string::npos) << msg;
    }
}

TEST(Scene, MissingSceneAndBadJsonAreNamed) {
    const test::TempDir tmp = test_dir();
    const fs::path& d = tmp.path();
    try {
        (void)load_scene((d / "absent.json").string());
        FAIL();
    } catch (const SpecError& e) {
        EXPECT_NE(std::string(e.what()).find("absent.json: /: expected a readable JSON file"), std::string::npos);
    }
    write_file(d / "bad.json", "{\n  \"materials\": [\n    {\"name\": \"a\",}\n  ]\n}\n");
    try {
        (void)load_scene((d / "bad.json").string());
        FAIL();
    } catch (const SpecError& e) {
        EXPECT_NE(std::string(e.what()).find("syntax error at line 3"), std::string::npos) << e.what();
    }
}

TEST(Scene, ParticleFilesInThreeLayouts) {
    const test::TempDir tmp = test_dir();
    const fs::path& d = tmp.path();
    write_file(d / "plain.txt", "# id radius x y z\n1 0.002 0 0 0.01\n2 0.0025 0.01 0 0.01\n");
    write_file(d / "header.csv", "x,y,z,radius,id\n0,0,0.01,0.002,5\n0.01,0,0.01,0.0025,6\n");
    write_file(d / "dump.txt",
               "ITEM: TIMESTEP\n0\nITEM: NUMBER OF ATOMS\n2\nITEM: BOX BOUNDS ff ff ff\n-1 1\n-1 1\n-1 1\n"
               "ITEM: ATOMS id type radius x y z\n3 1 0.002 0 0 0.01\n4 1 0.0025 0.01 0 0.01\n");
    for (const char* name : {"plain.txt", "header.csv", "dump.txt"}) {
        const auto rows = read_sphere_file((d / name).string());
        ASSERT_EQ(rows.size(), 2u) << name;
        EXPECT_DOUBLE_EQ(rows[1].radius, 0.0025) << name;
        EXPECT_EQ(rows[1].x, Vec3(0.01, 0, 0.01)) << name;
    }
    EXPECT_EQ(read_sphere_file((d / "header.csv").string())[0].id, 5);
    EXPECT_EQ(read_sphere_file((d / "dump.txt").string())[1].id, 4);

    // through a scene: ids kept, path relative to the scene file
    json j = base_scene();
    j["particles"] = {{"file", {{"path", "dump.txt"}, {"material", "soil"}, {"velocity", {0, 0, -0.5}}}}};
    write_file(d / "scene.json", j.dump());
    const Scene s = load_scene((d / "scene.json").string());
    ASSERT_EQ(s.sim.particles.size(), 2u);
    EXPECT_EQ(s.sim.particles.id[0], 3);
    EXPECT_EQ(s.sim.particles.v[1], Vec3(0, 0, -0.5));

    write_file(d / "broken.txt", "1 0.002 0 0 0.01\n2 -0.002 0 0 0.02\n");
    j["particles"]["file"]["path"] = "broken.txt";
    write_file(d / "scene.json", j.dump());
    try {
        (void)load_scene((d / "scene.json").string());
        FAIL();
    } catch (const SpecError& e) {
        EXPECT_EQ(e.path(), "/particles/file/path");
        EXPECT_NE(std::string(e.what()).find("broken.txt:2: expected a radius > 0 (m), got -0.002"),
                  std::string::npos)
            << e.what();
    }
}

json generate_scene(std::uint64_t seed, const json& count_or_fill) {
    json j = base_scene();
    json g = {{"material", "soil"},
              {"radius", {{"distribution", "uniform"}, {"min", 0.001}, {"max", 0.002}}},
              {"region", {{"cylinder", {{"centre", {0, 0, 0}}, {"radius", 0.02}, {"zmin", 0.0}, {"zmax", 0.03}}}}},
              {"seed", seed}};
    g.update(count_or_fill);
    j["particles"] = {{"list", json::array({base_scene()["particles"][0]})}, {"generate", json::array({g})}};
    return j;
}

TEST(Scene, GenerationIsDeterministicNonOverlappingAndInside) {
    const Scene a = build_scene(parse_scene(generate_scene(42, {{"count", 400}}), "scene.json"));
    const Scene b = build_scene(parse_scene(generate_scene(42, {{"count", 400}}), "scene.json"));
    const Scene c = build_scene(parse_scene(generate_scene(43, {{"count", 400}}), "scene.json"));
    const Particles& p = a.sim.particles;
    ASSERT_EQ(p.size(), 401u);  // the explicit sphere + 400
    ASSERT_EQ(b.sim.particles.size(), 401u);
    bool differs = false;
    for (std::size_t i = 0; i < p.size(); ++i) {
        EXPECT_EQ(p.x[i], b.sim.particles.x[i]);  // bit for bit
        EXPECT_EQ(p.radius[i], b.sim.particles.radius[i]);
        differs = differs || p.x[i] != c.sim.particles.x[i];
    }
    EXPECT_TRUE(differs);
    EXPECT_EQ(p.id[1], 8);  // after the explicit id 7
    for (std::size_t i = 1; i < p.size(); ++i) {
        EXPECT_GE(p.radius[i], 0.001);
        EXPECT_LE(p.radius[i], 0.002);
        const double rho = std::hypot(p.x[i].x(), p.x[i].y());
        EXPECT_LE(rho + p.radius[i], 0.02 + 1e-15);
        EXPECT_GE(p.x[i].z() - p.radius[i], 0.0);  // also clear of the floor
        EXPECT_LE(p.x[i].z() + p.radius[i], 0.03 + 1e-15);
    }
    for (std::size_t i = 0; i < p.size(); ++i)
        for (std::size_t k = i + 1; k < p.size(); ++k)
            ASSERT_GE((p.x[i] - p.x[k]).norm(), p.radius[i] + p.radius[k]) << i << " " << k;
}

TEST(Scene, FillFractionAndDiscreteRadii) {
    json j = generate_scene(7, {{"fill_fraction", 0.2}});
    j["particles"]["generate"][0]["radius"] = {{"distribution", "discrete"}, {"values", {0.001, 0.0015}},
                                               {"weights", {3, 1}}};
    const Scene s = build_scene(parse_scene(j, "scene.json"));
    const Particles& p = s.sim.particles;
    double v = 0.0, small = 0;
    for (std::size_t i = 1; i < p.size(); ++i) {
        EXPECT_TRUE(p.radius[i] == 0.001 || p.radius[i] == 0.0015);
        v += 4.0 / 3.0 * k_pi * std::pow(p.radius[i], 3);
        small += p.radius[i] == 0.001;
    }
    const double v_region = k_pi * 0.02 * 0.02 * 0.03;
    EXPECT_GE(v / v_region, 0.2);
    // one sphere past the target at most
    EXPECT_LT(v / v_region, 0.2 + 4.0 / 3.0 * k_pi * std::pow(0.0015, 3) / v_region + 1e-12);
    // weights 3:1 -> 75 % small; ~1000 draws, 5 sigma ~ 7 %
    EXPECT_NEAR(small / static_cast<double>(p.size() - 1), 0.75, 0.07);
}

TEST(Scene, GenerationReportsARegionThatCannotHoldTheCount) {
    expect_error(generate_scene(1, {{"count", 20000}}), "/particles/generate/0", "cannot exceed about 0.38");
    json j = generate_scene(1, {{"fill_fraction", 0.45}});
    j["particles"]["generate"][0]["max_attempts"] = 200;
    expect_error(j, "/particles/generate/0", "found no free place in 200 attempts");
    j = generate_scene(1, {{"count", 1}});
    j["particles"]["generate"][0]["radius"] = 0.0155;  // taller than the 30 mm region
    expect_error(j, "/particles/generate/0", "region too small");
    j = generate_scene(1, {{"count", 3}, {"fill_fraction", 0.1}});
    expect_error(j, "/particles/generate/0", "exactly one of the keys count, fill_fraction");
}

// Chung & Ooi (2011) test 1 through the shipped scene file: with e = 1 the
// Hertz contact is conservative, so each sphere leaves at the 10 m/s it came
// in with. Velocity Verlet at 0.01 t_R (~300 steps per contact) conserves the
// energy of the contact to ~1e-6 (measured 3e-7); 1e-5 leaves margin.
TEST(Scene, ShippedTwoSphereSceneReboundsElastically) {
    set_thread_count(1);
    Scene s = load_scene(std::string(SHEARLAB_DATA_DIR) + "/scenes/two_sphere_impact.json");
    s.sim.initialize();
    s.sim.run(s.plan.total_steps());
    ASSERT_EQ(s.sim.particles.size(), 2u);
    EXPECT_NEAR(s.sim.particles.v[0].x(), -10.0, 1e-4);
    EXPECT_NEAR(s.sim.particles.v[1].x(), 10.0, 1e-4);
    EXPECT_EQ(s.sim.contacts(), 0u);  // separated again at the end
}

// The shipped drop scene ends at rest at the Hertz static overlap
// delta = (3 m g / (4 E* sqrt(R)))^(2/3) (Johnson 1985 eq. 4.23 with Fn = m g);
// measured agreement 1e-12 relative, asserted to 1e-6.
TEST(Scene, ShippedDropSceneRestsAtTheHertzOverlap) {
    set_thread_count(1);
    Scene s = load_scene(std::string(SHEARLAB_DATA_DIR) + "/scenes/sphere_drop_plane.json");
    s.sim.initialize();
    s.sim.run(s.plan.total_steps());
    const Material& rock = s.sim.materials.material(0);
    const Material& steel = s.sim.materials.material(1);
    const double e_star = 1.0 / ((1 - rock.poisson_ratio * rock.poisson_ratio) / rock.youngs_modulus() +
                                 (1 - steel.poisson_ratio * steel.poisson_ratio) / steel.youngs_modulus());
    const double R = s.sim.particles.radius[0];
    const double delta = std::pow(3.0 * s.sim.particles.mass[0] * 9.81 / (4.0 * e_star * std::sqrt(R)), 2.0 / 3.0);
    EXPECT_NEAR((R - s.sim.particles.x[0].z()) / delta, 1.0, 1e-6);
}

std::string run_command(const std::string& cmd, int& status) {
    std::string out;
    FILE* pipe = popen((cmd + " 2>&1").c_str(), "r");
    if (!pipe) {
        status = -1;
        return out;
    }
    std::array<char, 512> buf{};
    while (fgets(buf.data(), static_cast<int>(buf.size()), pipe)) out += buf.data();
    const int rc = pclose(pipe);
    status = WIFEXITED(rc) ? WEXITSTATUS(rc) : -1;
    return out;
}

TEST(SceneCli, BadSceneExitsNonZeroWithThePath) {
    const test::TempDir tmp = test_dir();
    const fs::path& d = tmp.path();
    json j = base_scene();
    j["materials"][0]["poisson_ratio"] = 0.6;
    write_file(d / "bad.json", j.dump(2));
    int status = 0;
    const std::string out = run_command(std::string(SHEARLAB_BINARY) + " run " + (d / "bad.json").string() +
                                            " --out " + (d / "out").string() + " --quiet",
                                        status);
    EXPECT_EQ(status, 1) << out;
    EXPECT_NE(out.find((d / "bad.json").string() + ": /materials/0/poisson_ratio: expected a number in (-1, 0.5)"),
              std::string::npos)
        << out;
    // a usage error is exit 2
    run_command(std::string(SHEARLAB_BINARY) + " run " + (d / "bad.json").string(), status);
    EXPECT_EQ(status, 2);
}

TEST(SceneCli, GoodSceneWritesItsOutputs) {
    const test::TempDir tmp = test_dir();
    const fs::path& d = tmp.path();
    int status = 0;
    const std::string out = run_command(std::string(SHEARLAB_BINARY) + " run " + SHEARLAB_DATA_DIR +
                                            "/scenes/two_sphere_impact.json --out " + (d / "out").string() +
                                            " --threads 1",
                                        status);
    EXPECT_EQ(status, 0) << out;
    EXPECT_NE(out.find("x Rayleigh step"), std::string::npos) << out;
    for (const char* f : {"run.log", "run.json", "time_series.csv", "particles_final.vtk", "particles_final.csv"})
        EXPECT_TRUE(fs::exists(d / "out" / f)) << f;
    std::ifstream in(d / "out" / "run.json");
    const json r = json::parse(in);
    EXPECT_DOUBLE_EQ(r["time_step"]["fraction_of_rayleigh"].get<double>(), 0.01);
    EXPECT_GT(r["time_step"]["rayleigh_s"].get<double>(), 0.0);
    EXPECT_EQ(r["final"]["steps"].get<int>(), 465);
}

}  // namespace
}  // namespace shearlab
