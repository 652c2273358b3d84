// Output writers: the VTK and CSV snapshots and the time series parse back to
// exactly what was written (shortest round-trip numbers), files appear only
// when complete, and run_scene writes the run summary with the time step report.
#include <gtest/gtest.h>

#include <unistd.h>

#include <cctype>
#include <cmath>
#include <filesystem>
#include <map>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "contact/registry.hpp"
#include "core/exec/parallel.hpp"
#include "tests/temp_dir.hpp"
#include "study/io/output.hpp"
#include "study/io/scene.hpp"
#include "study/protocol/scene_runner.hpp"

namespace shearlab {
namespace {

namespace fs = std::filesystem;

// A fresh directory of its own for the running test (unique per process, so
// two test runs on one machine never delete each other's files).
test::TempDir test_dir() {
    const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
    return test::TempDir(std::string("output_") + info->test_suite_name() + "_" + info->name());
}

std::vector<std::string> read_lines(const fs::path& p) {
    std::ifstream in(p);
    std::vector<std::string> out;
    std::string line;
    while (std::getline(in, line)) out.push_back(line);
    return out;
}

std::vector<std::string> split(const std::string& s, char sep) {
    std::vector<std::string> f;
    std::string cur;
    std::istringstream ss(s);
    while (std::getline(ss, cur, sep)) f.push_back(cur);
    return f;
}

// Three particles with awkward numbers; the middle one is inactive.
Simulation small_sim() {
    Simulation sim;
    const int a = sim.materials.add({"sand", 1e7, 0.25, 2000.0});
    const int b = sim.materials.add({"glass", 2e10, 0.2, 2800.0});
    sim.materials.set_interaction(a, a, InteractionProps{});
    sim.materials.set_interaction(a, b, InteractionProps{});
    sim.materials.set_interaction(b, b, InteractionProps{});
    sim.set_contact_model(make_contact_model(LawSpec{}));
    sim.particles.add(11, a, 0.1 / 3.0, 2000.0, Vec3(1e-7, -2.5, 1.0 / 7.0), Vec3(0.1, 0.2, 0.3), Vec3(-1, 0, 1e-300));
    sim.particles.add(12, a, 0.002, 2000.0, Vec3(5, 5, 5));
    sim.particles.add(13, b, 0.003, 2800.0, Vec3(0.5, 0.25, -0.125), Vec3(-3, 0, 0), Vec3(0, 7, 0));
    sim.particles.active[1] = 0;
    sim.particles.f[0] = Vec3(1.5, -2.25, 1e-12);
    sim.particles.f[2] = Vec3(0, 0, -9.81);
    return sim;
}

// A minimal legacy-VTK reader: the POINTS block and each named POINT_DATA array.
struct Vtk {
    std::string version, dataset;
    double time = -1.0;
    std::vector<Vec3> points;
    std::size_t vertices = 0;
    std::map<std::string, std::vector<double>> scalars;
    std::map<std::string, std::vector<Vec3>> vectors;
};

Vtk read_vtk(const fs::path& p) {
    std::ifstream in(p);
    Vtk v;
    std::string line, word;
    std::getline(in, v.version);
    std::getline(in, line);  // title
    std::getline(in, line);
    EXPECT_EQ(line, "ASCII");
    while (in >> word) {
        if (word == "DATASET") {
            in >> v.dataset;
        } else if (word == "FIELD") {
            std::string name;
            int n = 0;
            in >> name >> n;
            std::string arr, type;
            int comps = 0, tuples = 0;
            in >> arr >> comps >> tuples >> type;
            EXPECT_EQ(arr, "TIME");
            in >> v.time;
        } else if (word == "POINTS") {
            std::size_t n = 0;
            std::string type;
            in >> n >> type;
            v.points.resize(n);
            for (auto& x : v.points) in >> x[0] >> x[1] >> x[2];
        } else if (word == "VERTICES") {
            std::size_t n = 0, size = 0;
            in >> n >> size;
            EXPECT_EQ(size, 2 * n);
            for (std::size_t k = 0; k < n; ++k) {
                std::size_t one = 0, idx = 0;
                in >> one >> idx;
                EXPECT_EQ(one, 1u);
                EXPECT_EQ(idx, k);
            }
            v.vertices = n;
        } else if (word == "POINT_DATA") {
            std::size_t n = 0;
            in >> n;
            EXPECT_EQ(n, v.points.size());
        } else if (word == "SCALARS") {
            std::string name, type, lut, def;
            int comps = 0;
            in >> name >> type >> comps >> lut >> def;
            EXPECT_EQ(lut, "LOOKUP_TABLE");
            auto& a = v.scalars[name];
            a.resize(v.points.size());
            for (double& x : a) in >> x;
        } else if (word == "VECTORS") {
            std::string name, type;
            in >> name >> type;
            auto& a = v.vectors[name];
            a.resize(v.points.size());
            for (auto& x : a) in >> x[0] >> x[1] >> x[2];
        } else {
            ADD_FAILURE() << "unexpected VTK token '" << word << "'";
            break;
        }
        EXPECT_FALSE(in.fail()) << "after " << word;
    }
    return v;
}

// A temporary of NAME (NAME.tmp.<pid>.<n>) exists in dir.
bool has_temporary(const fs::path& dir, const std::string& name) {
    for (const auto& e : fs::directory_iterator(dir))
        if (e.path().filename().string().rfind(name + ".tmp.", 0) == 0) return true;
    return false;
}

TEST(Output, VtkSnapshotParsesBackExactly) {
    const test::TempDir tmp = test_dir();
    const fs::path& d = tmp.path();
    const Simulation sim = small_sim();
    write_vtk_particles((d / "p.vtk").string(), sim.particles, 0.125);
    EXPECT_FALSE(has_temporary(d, "p.vtk"));
    const Vtk v = read_vtk(d / "p.vtk");
    EXPECT_EQ(v.version, "# vtk DataFile Version 3.0");
    EXPECT_EQ(v.dataset, "POLYDATA");
    EXPECT_EQ(v.time, 0.125);
    ASSERT_EQ(v.points.size(), 2u);  // the inactive particle is left out
    EXPECT_EQ(v.vertices, 2u);
    const std::size_t src[2] = {0, 2};
    for (std::size_t k = 0; k < 2; ++k) {
        const std::size_t i = src[k];
        EXPECT_EQ(v.points[k], sim.particles.x[i]);  // bit for bit
        EXPECT_EQ(v.scalars.at("radius")[k], sim.particles.radius[i]);
        EXPECT_EQ(v.scalars.at("id")[k], static_cast<double>(sim.particles.id[i]));
        EXPECT_EQ(v.scalars.at("material")[k], sim.particles.material[i]);
        EXPECT_EQ(v.vectors.at("velocity")[k], sim.particles.v[i]);
        EXPECT_EQ(v.vectors.at("angular_velocity")[k], sim.particles.omega[i]);
        EXPECT_EQ(v.vectors.at("force")[k], sim.particles.f[i]);
    }
}

TEST(Output, CsvSnapshotParsesBackExactly) {
    const test::TempDir tmp = test_dir();
    const fs::path& d = tmp.path();
    const Simulation sim = small_sim();
    write_csv_particles((d / "p.csv").string(), sim.particles, sim.materials);
    const auto lines = read_lines(d / "p.csv");
    ASSERT_EQ(lines.size(), 3u);
    EXPECT_EQ(lines[0],
              "id,material,radius_m,x_m,y_m,z_m,vx_m_per_s,vy_m_per_s,vz_m_per_s,"
              "wx_rad_per_s,wy_rad_per_s,wz_rad_per_s,fx_N,fy_N,fz_N,fixed");
    const std::size_t src[2] = {0, 2};
    for (std::size_t k = 0; k < 2; ++k) {
        const auto f = split(lines[k + 1], ',');
        ASSERT_EQ(f.size(), 16u) << lines[k + 1];
        const std::size_t i = src[k];
        EXPECT_EQ(std::stoll(f[0]), sim.particles.id[i]);
        EXPECT_EQ(f[1], sim.materials.material(sim.particles.material[i]).name);
        EXPECT_EQ(std::stod(f[2]), sim.particles.radius[i]);
        for (int a = 0; a < 3; ++a) {
            EXPECT_EQ(std::strtod(f[static_cast<std::size_t>(3 + a)].c_str(), nullptr), sim.particles.x[i][a]);
            EXPECT_EQ(std::strtod(f[static_cast<std::size_t>(6 + a)].c_str(), nullptr), sim.particles.v[i][a]);
            EXPECT_EQ(std::strtod(f[static_cast<std::size_t>(9 + a)].c_str(), nullptr), sim.particles.omega[i][a]);
            EXPECT_EQ(std::strtod(f[static_cast<std::size_t>(12 + a)].c_str(), nullptr), sim.particles.f[i][a]);
        }
        EXPECT_EQ(f[15], "0");
    }
}

TEST(Output, TimeSeriesAppearsOnlyWhenClosed) {
    const test::TempDir tmp = test_dir();
    const fs::path& d = tmp.path();
    Simulation sim = small_sim();
    sim.walls.push_back(make_plane("lid", 0, Vec3::Zero(), Vec3::UnitZ()));
    sim.walls[0].force = Vec3(1, -2, 3.5);
    sim.walls[0].torque = Vec3(0, 0.25, 0);
    TimeSeries ts;
    ts.add_standard(sim);
    ts.add("extra_m", [](const Simulation&) { return 0.1; });
    const fs::path path = d / "ts.csv";
    ts.open(path.string());
    ts.sample(sim);
    ts.sample(sim);
    EXPECT_FALSE(fs::exists(path));  // still being written
    EXPECT_TRUE(has_temporary(d, "ts.csv"));
    ts.close();
    EXPECT_TRUE(fs::exists(path));
    EXPECT_FALSE(has_temporary(d, "ts.csv"));
    const auto lines = read_lines(path);
    ASSERT_EQ(lines.size(), 3u);
    const auto head = split(lines[0], ',');
    const std::vector<std::string> expect = {"time_s", "step", "contacts", "kinetic_energy_J", "max_speed_m_per_s",
                                             "lid_fx_N", "lid_fy_N", "lid_fz_N", "lid_tx_N_m", "lid_ty_N_m",
                                             "lid_tz_N_m", "lid_x_m", "lid_y_m", "lid_z_m", "extra_m"};
    EXPECT_EQ(head, expect);
    const auto row = split(lines[1], ',');
    ASSERT_EQ(row.size(), expect.size());
    EXPECT_EQ(std::stod(row[3]), sim.particles.kinetic_energy());
    EXPECT_EQ(std::stod(row[5]), 1.0);
    EXPECT_EQ(std::stod(row[7]), 3.5);
    EXPECT_EQ(std::stod(row[9]), 0.25);
    EXPECT_EQ(row[14], "0.1");
}

TEST(Output, AtomicFileWithoutCommitLeavesNothingAndErrorsNameTheFile) {
    const test::TempDir tmp = test_dir();
    const fs::path& d = tmp.path();
    {
        AtomicFile f((d / "x.txt").string());
        f.stream() << "partial";
    }
    EXPECT_FALSE(fs::exists(d / "x.txt"));
    EXPECT_FALSE(has_temporary(d, "x.txt"));
    const std::string bad = (d / "missing_dir" / "y.txt").string();
    try {
        write_text_atomic(bad, "z");
        FAIL();
    } catch (const std::runtime_error& e) {
        EXPECT_NE(std::string(e.what()).find(bad), std::string::npos) << e.what();
    }
}

// Temporary names: PATH.tmp.<host>.<pid>.<random>.<n>, so writers on two
// cluster nodes sharing a file system (same pid, other host), in two
// containers with the same host name and pid (other random part), and two
// writers of one process (other n) never share a temporary file.
TEST(Output, TemporaryNamesNameHostProcessRandomAndWriter) {
    char buf[256] = {};
    ASSERT_EQ(::gethostname(buf, sizeof buf - 1), 0);
    std::string host(buf);
    if (host.size() > 32) host.resize(32);
    for (char& ch : host)
        if (!std::isalnum(static_cast<unsigned char>(ch)) && ch != '-') ch = '_';
    const std::string path = "/some/dir/curve.csv";
    const std::string a = temporary_name(path), b = temporary_name(path);
    const std::string prefix = path + ".tmp.";
    ASSERT_EQ(a.rfind(prefix, 0), 0u) << a;
    ASSERT_EQ(b.rfind(prefix, 0), 0u) << b;
    const auto fa = split(a.substr(prefix.size()), '.'), fb = split(b.substr(prefix.size()), '.');
    ASSERT_EQ(fa.size(), 4u) << a;
    ASSERT_EQ(fb.size(), 4u) << b;
    EXPECT_EQ(fa[0], host);
    EXPECT_EQ(fa[1], std::to_string(static_cast<long>(::getpid())));
    EXPECT_EQ(fa[2].size(), 16u) << "64 random bits as hex";
    EXPECT_EQ(fa[2].find_first_not_of("0123456789abcdef"), std::string::npos) << fa[2];
    EXPECT_EQ(fa[2], fb[2]);  // drawn once per process
    EXPECT_NE(fa[3], fb[3]);  // the writer counter
    EXPECT_NE(a, b);
    // AtomicFile writes to such a name, beside the final file
    const test::TempDir tmp = test_dir();
    AtomicFile f((tmp / "x.txt").string());
    EXPECT_EQ(f.temporary_path().rfind((tmp / "x.txt").string() + ".tmp." + host + ".", 0), 0u) << f.temporary_path();
    EXPECT_TRUE(fs::exists(f.temporary_path()));
}

TEST(Output, RunSceneWritesTheSummaryAndSnapshots) {
    const test::TempDir tmp = test_dir();
    const fs::path& d = tmp.path();
    set_thread_count(1);
    const nlohmann::json j = nlohmann::json::parse(R"({
      "materials": [{"name": "m", "shear_modulus": 1e8, "poisson_ratio": 0.25, "density": 2500}],
      "interactions": [{"materials": ["m", "m"], "restitution": 0.5, "friction": 0.5}],
      "particles": [{"material": "m", "radius": 0.005, "position": [0, 0, 0.0052]}],
      "walls": [{"name": "floor", "type": "plane", "material": "m", "point": [0, 0, 0], "normal": [0, 0, 1]}],
      "gravity": [0, 0, -9.81],
      "time_step": {"rayleigh_fraction": 0.1},
      "stages": [{"name": "s1", "steps": 30}, {"name": "s2", "steps": 20}],
      "outputs": {"time_series_every": 10, "snapshot_every": 25}
    })");
    Scene s = build_scene(parse_scene(j, "mem.json"));
    RunOptions o;
    o.out_dir = (d / "out").string();
    const RunSummary r = run_scene(s, o);
    EXPECT_EQ(r.steps, 50u);
    const fs::path out = d / "out";
    for (const char* f : {"snapshots/particles_000000000.vtk", "snapshots/particles_000000025.csv",
                          "snapshots/particles_000000050.vtk", "particles_final.vtk", "particles_final.csv"})
        EXPECT_TRUE(fs::exists(out / f)) << f;
    // rows at steps 0, 10, 20, 30 (stage end), 40, 50
    const auto ts = read_lines(out / "time_series.csv");
    ASSERT_EQ(ts.size(), 7u);
    EXPECT_EQ(split(ts[4], ',')[1], "30");
    EXPECT_EQ(split(ts[4], ',').back(), "0");  // stage index at the end of s1
    EXPECT_EQ(split(ts[5], ',').back(), "1");
    std::ifstream in(out / "run.json");
    const auto summary = nlohmann::json::parse(in);
    EXPECT_EQ(summary["time_step"]["mode"], "rayleigh_fraction");
    EXPECT_NEAR(summary["time_step"]["fraction_of_rayleigh"].get<double>(), 0.1, 1e-12);
    EXPECT_EQ(summary["time_step"]["dt_s"].get<double>(), r.time_step.dt);
    EXPECT_EQ(summary["stages"].size(), 2u);
    EXPECT_EQ(summary["snapshots"]["count"].get<int>(), 3);
    const auto log = read_lines(out / "run.log");
    bool has_rayleigh = false;
    for (const auto& l : log) has_rayleigh = has_rayleigh || l.find("x Rayleigh step") != std::string::npos;
    EXPECT_TRUE(has_rayleigh);
}

TEST(Output, NonFiniteStateStopsTheRunWithAClearError) {
    const test::TempDir tmp = test_dir();
    const fs::path& d = tmp.path();
    set_thread_count(1);
    // |v|^2 overflows: the kinetic energy is infinite from the start
    const nlohmann::json j = nlohmann::json::parse(R"({
      "materials": [{"name": "m", "shear_modulus": 1e8, "poisson_ratio": 0.25, "density": 2500}],
      "interactions": [{"materials": ["m", "m"], "restitution": 1.0, "friction": 0.0}],
      "particles": [{"material": "m", "radius": 0.001, "position": [0, 0, 0], "velocity": [1e200, 0, 0]}],
      "time_step": {"rayleigh_fraction": 0.1},
      "stages": [{"steps": 20}],
      "outputs": {"time_series_every": 5}
    })");
    Scene s = build_scene(parse_scene(j, "mem.json"));
    RunOptions o;
    o.out_dir = (d / "out").string();
    try {
        (void)run_scene(s, o);
        FAIL() << "no error";
    } catch (const std::runtime_error& e) {
        EXPECT_NE(std::string(e.what()).find("unstable at step 0"), std::string::npos) << e.what();
    }
    const auto log = read_lines(d / "out" / "run.log");
    ASSERT_FALSE(log.empty());
    EXPECT_EQ(log.back().rfind("FAILED: ", 0), 0u);
    EXPECT_FALSE(fs::exists(d / "out" / "time_series.csv"));  // never a half-written file
}

}  // namespace
}  // namespace shearlab
