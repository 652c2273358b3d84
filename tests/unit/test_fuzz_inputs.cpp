// Mutation test over every input the program reads: the case, scene, study,
// calibration and loop JSON, the measured CSV and the DST-1 .ini files. Each
// valid input is mutated (fixed seed) and read in-process: every mutation
// must give a clean error (an exception whose message names the file) or be
// accepted; never a crash, another exception, or a read slower than its time
// bound. A few whole-program runs check the exit code and the message. The
// tally is printed and stated in docs/reliability.md.
#include <gtest/gtest.h>

#include <sys/wait.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <functional>
#include <map>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "study/calibration/explain.hpp"
#include "study/io/calibration_definition.hpp"
#include "study/io/measured_curve.hpp"
#include "study/io/scene.hpp"
#include "study/io/shear_case.hpp"
#include "study/io/study_definition.hpp"
#include "tests/temp_dir.hpp"

namespace shearlab {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;
using Clock = std::chrono::steady_clock;

const std::string k_data = SHEARLAB_DATA_DIR;
constexpr double k_time_bound_s = 5.0;  // one read; the slowest seen is the huge file, ~0.3 s

struct Tally {
    int inputs = 0, mutations = 0, errors = 0, accepted = 0;
    std::map<std::string, int> per_input;
};
Tally& tally() {
    static Tally t;
    return t;
}

void write(const fs::path& p, const std::string& text) {
    std::ofstream out(p, std::ios::binary);
    out << text;
}

// Reads `file` with `read`; a clean error names the file.
void expect_clean(const std::function<void()>& read, const std::string& file, const std::string& what) {
    ++tally().mutations;
    const auto t0 = Clock::now();
    try {
        read();
        ++tally().accepted;
    } catch (const std::exception& e) {
        const std::string m = e.what();
        const std::string name = fs::path(file).filename().string();
        EXPECT_NE(m.find(name), std::string::npos) << what << ": the message does not name the file: " << m;
        ++tally().errors;
    } catch (...) {
        ADD_FAILURE() << what << ": an exception that is not a std::exception";
    }
    const double s = std::chrono::duration<double>(Clock::now() - t0).count();
    EXPECT_LT(s, k_time_bound_s) << what;
}

// Every JSON path of a document (objects and arrays too).
void paths_of(const json& j, const json::json_pointer& at, std::vector<json::json_pointer>& out) {
    out.push_back(at);
    if (j.is_object())
        for (auto it = j.begin(); it != j.end(); ++it) paths_of(it.value(), at / it.key(), out);
    else if (j.is_array())
        for (std::size_t k = 0; k < j.size(); ++k) paths_of(j[k], at / std::to_string(k), out);
}

// `n` mutations of `doc`: a key deleted, a value of the wrong type, 1e300,
// -1e300, 1e-300, 0, -1, an empty list or object, an unknown key, the text
// cut short, NaN and Infinity written into the text (not JSON), a byte broken.
std::vector<std::string> mutate_json(const json& doc, int n, std::mt19937_64& rng) {
    std::vector<json::json_pointer> paths;
    paths_of(doc, json::json_pointer(), paths);
    std::vector<std::string> out;
    const std::string text = doc.dump(2);
    for (int k = 0; k < n; ++k) {
        const auto& p = paths[1 + rng() % (paths.size() - 1)];
        json m = doc;
        const int kind = static_cast<int>(rng() % 14);
        switch (kind) {
            case 0: m.at(p.parent_pointer()).is_object() ? (void)m.at(p.parent_pointer()).erase(p.back())
                                                         : (void)m.at(p.parent_pointer()).erase(std::stoul(p.back()));
                break;
            case 1: m.at(p) = "text"; break;
            case 2: m.at(p) = true; break;
            case 3: m.at(p) = 1e300; break;
            case 4: m.at(p) = -1e300; break;
            case 5: m.at(p) = 1e-300; break;
            case 6: m.at(p) = 0; break;
            case 7: m.at(p) = -1; break;
            case 8: m.at(p) = json::array(); break;
            case 9: m.at(p) = json::object(); break;
            case 10:
                if (m.at(p).is_object()) m.at(p)["unknown_key"] = 1;
                else m.at(p) = {{"unknown_key", 1}};
                break;
            default: break;
        }
        std::string t = m.dump(2);
        if (kind == 11) t = text.substr(0, rng() % text.size());
        if (kind == 12) {
            const std::string num = m.at(p).is_number() ? m.at(p).dump() : "";
            const std::size_t at = num.empty() ? std::string::npos : t.find(": " + num);
            t = at == std::string::npos ? t + "NaN" : t.substr(0, at + 2) + ((rng() & 1) ? "NaN" : "-Infinity") +
                                                          t.substr(at + 2 + num.size());
        }
        if (kind == 13) t[rng() % t.size()] = static_cast<char>(rng() % 256);
        out.push_back(t);
    }
    return out;
}

void fuzz_json(const std::string& name, const json& doc, int n, const fs::path& dir,
               const std::function<void(const std::string&)>& read) {
    ++tally().inputs;
    std::mt19937_64 rng(20261218 + tally().inputs);
    const std::vector<std::string> ms = mutate_json(doc, n, rng);
    const fs::path valid = dir / (name + "_valid.json");
    write(valid, doc.dump(2));
    read(valid.string());  // the valid document reads
    for (std::size_t k = 0; k < ms.size(); ++k) {
        const fs::path p = dir / (name + "_m" + std::to_string(k) + ".json");
        write(p, ms[k]);
        expect_clean([&] { read(p.string()); }, p.string(), name + " mutation " + std::to_string(k));
        tally().per_input[name]++;
    }
}

json load(const std::string& path) {
    std::ifstream in(path);
    return json::parse(in);
}

// A measured curve of n points in CSV (mm, N).
std::string csv_text(int n) {
    std::ostringstream os;
    os << "horizontal_displacement_mm,shear_force_N,vertical_displacement_mm\n";
    for (int i = 0; i < n; ++i) os << 0.05 * i << "," << 100.0 * (1.0 - std::exp(-0.2 * i)) << "," << -0.001 * i << "\n";
    return os.str();
}

std::string ini_text(int n) {
    std::ostringstream x, f, v;
    for (int i = 0; i < n; ++i) {
        const char* sep = i == 0 ? "" : ",";
        x << sep << 0.011415 * i;
        f << sep << 2.0 * i;
        v << sep << -0.001 * i;
    }
    std::ostringstream os;
    os << "[Test Data]\nMachine=\"DST-1\"\n\n[Physical Properties]\nSample Height=25.000000\n"
       << "\n[Apparatus Sizes]\nBox Area=3600.000000\nLever Ratio=10.000000\n\n[Consolidation Stage]\n"
       << "Stress Applied=122.625000\nWeight Applied=45.000000\n\n[Shearing Stage]\nRate of Shear Displacement=0.028578\n"
       << "Weight Applied=45.000000\nHorizontal Displacement=\"" << x.str() << "\"\nForce=\"" << f.str()
       << "\"\nVertical Displacement=\"" << v.str() << "\"\n";
    return os.str();
}

// Text mutations of a measured file: cut short, a column renamed, a field
// NaN, text, empty, a row with fewer fields, the displacement going back, a
// line duplicated, a byte broken.
std::vector<std::string> mutate_text(const std::string& text, int n, std::mt19937_64& rng) {
    std::vector<std::string> out;
    const char* bad[] = {"NaN", "nan", "inf", "-Infinity", "x7", "", "1e400", "--1", "0x10", "\"", ",,"};
    for (int k = 0; k < n; ++k) {
        std::string t = text;
        const int kind = static_cast<int>(rng() % 6);
        const std::size_t at = rng() % t.size();
        if (kind == 0) {
            t = t.substr(0, at);
        } else if (kind == 1) {  // a number replaced by a bad token
            std::size_t s = t.find_first_of("0123456789", at);
            if (s == std::string::npos) s = t.find_first_of("0123456789");
            std::size_t e = t.find_first_not_of("0123456789.e-", s);
            t = t.substr(0, s) + bad[rng() % std::size(bad)] + t.substr(e == std::string::npos ? t.size() : e);
        } else if (kind == 2) {  // a name (header or key) changed
            const std::size_t s = t.find_first_of("abcdefghijklmnopqrstuvwxyzADFHVRSW", at);
            if (s != std::string::npos) t[s] = 'Q';
        } else if (kind == 3) {  // a line duplicated (the displacement goes back)
            const std::size_t s = t.rfind('\n', at), e = t.find('\n', at);
            if (s != std::string::npos && e != std::string::npos) t.insert(e, t.substr(s, e - s));
        } else if (kind == 4) {  // a separator removed
            const std::size_t s = t.find(',', at);
            if (s != std::string::npos) t.erase(s, 1);
        } else {
            t[at] = static_cast<char>(rng() % 256);
        }
        out.push_back(t);
    }
    return out;
}

void fuzz_text(const std::string& name, const std::string& ext, const std::string& text, int n, const fs::path& dir,
               const std::function<void(const std::string&)>& read) {
    ++tally().inputs;
    std::mt19937_64 rng(20261218 + tally().inputs);
    const fs::path good = dir / (name + "_valid." + ext);
    write(good, text);
    read(good.string());  // the valid file reads
    const std::vector<std::string> ms = mutate_text(text, n, rng);
    for (std::size_t k = 0; k < ms.size(); ++k) {
        const fs::path p = dir / (name + "_m" + std::to_string(k) + "." + ext);
        write(p, ms[k]);
        expect_clean([&] { read(p.string()); }, p.string(), name + " mutation " + std::to_string(k));
        tally().per_input[name]++;
    }
}

class Fuzz : public ::testing::Test {
protected:
    static void TearDownTestSuite() {
        const Tally& t = tally();
        std::printf("fuzz tally: %d inputs, %d mutations: %d clean errors, %d accepted\n", t.inputs, t.mutations,
                    t.errors, t.accepted);
        for (const auto& [k, v] : t.per_input) std::printf("  %s: %d\n", k.c_str(), v);
    }
};

TEST_F(Fuzz, CaseSceneAndStudyJson) {
    const test::TempDir tmp("fuzz_json");
    const json case_doc = load(k_data + "/cases/calibrated.json");
    fuzz_json("case", case_doc, 150, tmp.path(), [](const std::string& p) { (void)load_shear_case(p); });
    for (const char* s : {"two_sphere_impact", "sphere_drop_plane"}) {
        const json scene = load(k_data + "/scenes/" + s + ".json");
        fuzz_json(std::string("scene_") + s, scene, 100, tmp.path(), [](const std::string& p) { (void)load_scene(p); });
    }
    json study = load(k_data + "/studies/tiny.json");
    study["base_case"] = k_data + "/cases/calibrated.json";
    fuzz_json("study", study, 100, tmp.path(), [&](const std::string& p) {
        (void)read_study(load_json_file(p), p, (k_data + "/studies").c_str());
    });
}

TEST_F(Fuzz, CalibrationAndLoopJson) {
    const test::TempDir tmp("fuzz_calibration");
    write(tmp.path() / "t1.csv", csv_text(60));
    write(tmp.path() / "t2.ini", ini_text(60));
    json cal = load(k_data + "/calibrations/enschede_loose.json");
    cal["base_case"] = k_data + "/cases/enschede_sand.json";
    cal["tests"] = json::array({json{{"name", "t1"}, {"file", "t1.csv"}, {"format", "csv"}, {"normal_load", 180.0},
                                     {"columns", {{"vertical_displacement", "vertical_displacement_mm"}}}},
                                json{{"name", "t2"}, {"file", "t2.ini"}, {"format", "dst1_ini"}}});
    const std::string base = tmp.path().string();
    fuzz_json("calibration", cal, 100, tmp.path(),
              [&](const std::string& p) { (void)read_calibration(load_json_file(p), p, base); });
    json loop = load(k_data + "/calibrations/enschede_loose_loop.json");
    loop["base_case"] = cal["base_case"];
    loop["tests"] = cal["tests"];
    fuzz_json("loop", loop, 100, tmp.path(), [&](const std::string& p) { (void)read_loop(load_json_file(p), p, base); });
}

TEST_F(Fuzz, MeasuredCsvAndIni) {
    const test::TempDir tmp("fuzz_measured");
    CsvReadOptions co;
    co.columns.vertical_displacement = "vertical_displacement_mm";
    co.normal_load_N = 180.0;
    fuzz_text("csv", "csv", csv_text(60), 150, tmp.path(), [&](const std::string& p) { (void)read_measured_csv(p, co); });
    fuzz_text("ini", "ini", ini_text(60), 150, tmp.path(), [](const std::string& p) { (void)read_measured_dst1(p); });
    // non-increasing displacement: refused or read, never silently reordered
    std::string back = csv_text(60);
    const std::size_t row10 = [&] {
        std::size_t at = 0;
        for (int k = 0; k < 11; ++k) at = back.find('\n', at) + 1;
        return at;
    }();
    back.insert(row10, "0.1,50,0\n");
    write(tmp.path() / "back.csv", back);
    expect_clean([&] { (void)read_measured_csv((tmp.path() / "back.csv").string(), co); },
                 (tmp.path() / "back.csv").string(), "displacement going back");
    // a huge file: 400,000 rows (12 MB), read within the time bound
    ++tally().inputs;
    write(tmp.path() / "huge.csv", csv_text(400000));
    expect_clean([&] { (void)read_measured_csv((tmp.path() / "huge.csv").string(), co); },
                 (tmp.path() / "huge.csv").string(), "huge csv");
    tally().per_input["csv_huge"]++;
}

// Whole-program runs of mutated inputs with a timeout: exit code 1 and the
// file named on stderr.
TEST_F(Fuzz, WholeProgramRunsExitCleanly) {
    const test::TempDir tmp("fuzz_cli");
    json scene = load(k_data + "/scenes/two_sphere_impact.json");
    const std::vector<std::pair<std::string, std::function<void(json&)>>> cases = {
        {"nan_radius", [](json& j) { j["particles"][0]["radius"] = "NaN"; }},
        {"huge_duration", [](json& j) { j["stages"][0] = {{"duration", 1e300}}; }},
        {"unknown_key", [](json& j) { j["gravty"] = json::array({0, 0, -9.81}); }},
    };
    for (const auto& [name, mutate] : cases) {
        json j = scene;
        mutate(j);
        const fs::path p = tmp.path() / (name + ".json");
        write(p, j.dump());
        const std::string err = (tmp.path() / (name + ".err")).string();
        const std::string cmd = "timeout 20 " + std::string(SHEARLAB_BINARY) + " run " + p.string() + " --out " +
                                (tmp.path() / name).string() + " --quiet 2>" + err;
        const int rc = std::system(cmd.c_str());
        EXPECT_TRUE(WIFEXITED(rc) && WEXITSTATUS(rc) == 1) << name << ": " << rc;
        std::ifstream in(err);
        std::stringstream ss;
        ss << in.rdbuf();
        EXPECT_NE(ss.str().find(p.filename().string()), std::string::npos) << name << ": " << ss.str();
        ++tally().mutations;
        ++tally().errors;
    }
}

}  // namespace
}  // namespace shearlab
