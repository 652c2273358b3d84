// Mutation test over every input the program reads: the case, scene, study,
// calibration and loop JSON, the measured CSV and the DST-1 .ini files. Each
// valid input is mutated (fixed seed) and read in-process: every mutation
// must give a clean error (an exception whose message names the file, and for
// a JSON value changed in place the JSON path of the problem) or be accepted
// and read right; never a crash, another exception, or a read slower than its
// time bound. What "read right" means for a measured file depends on the
// mutation: a number replaced by NaN or text, a name changed, a line
// doubled or a separator removed must be refused or leave the curve as it was
// (the change was outside the data); a file cut short must be refused or
// give the first points of the curve; any accepted curve is finite, strictly
// increasing in displacement and at least 20 points long. Named mutations of
// the measured files (too few points, a column missing or extra, a missing
// [Shearing Stage], a huge file, ...) have their stated outcome. A few
// whole-program runs check the exit code and the message. The tally is
// printed and stated in docs/reliability.md.
#include <gtest/gtest.h>

#include <sys/wait.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <algorithm>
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
    int path_own = 0, path_other = 0;   // JSON errors naming the mutated path (or its parent), another path
    int accepted_same = 0;              // measured: accepted, the curve unchanged (or its first points)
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

// Reads `file` with `read`; a clean error names the file. Returns the error
// message, "" when the file was accepted.
std::string expect_clean(const std::function<void()>& read, const std::string& file, const std::string& what) {
    ++tally().mutations;
    const auto t0 = Clock::now();
    std::string m;
    try {
        read();
        ++tally().accepted;
    } catch (const std::exception& e) {
        m = e.what();
        if (m.empty()) m = "(empty message)";
        const std::string name = fs::path(file).filename().string();
        EXPECT_NE(m.find(name), std::string::npos) << what << ": the message does not name the file: " << m;
        ++tally().errors;
    } catch (...) {
        ADD_FAILURE() << what << ": an exception that is not a std::exception";
        m = "(not a std::exception)";
    }
    const double s = std::chrono::duration<double>(Clock::now() - t0).count();
    EXPECT_LT(s, k_time_bound_s) << what;
    return m;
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
struct JsonMutation {
    std::string text;
    json::json_pointer path;
    int kind = 0;  // 0..10 a value changed in place, 11.. the text broken
};

std::vector<JsonMutation> mutate_json(const json& doc, int n, std::mt19937_64& rng) {
    std::vector<json::json_pointer> paths;
    paths_of(doc, json::json_pointer(), paths);
    std::vector<JsonMutation> out;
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
        out.push_back({t, p, kind});
    }
    return out;
}

// An error about a value changed in place names a JSON path ("FILE: /a/b:
// ..."): the changed one, its parent (a key deleted) or another one (a check
// across values).
void expect_json_path(const std::string& msg, const JsonMutation& m, const std::string& what) {
    if (msg.empty() || m.kind > 10) return;
    const std::string own = m.path.to_string(), parent = m.path.parent_pointer().to_string();
    if (msg.find(own) != std::string::npos || (!parent.empty() && msg.find(parent + ":") != std::string::npos) ||
        (!parent.empty() && msg.find(parent + "/") != std::string::npos))
        ++tally().path_own;
    else if (msg.find(": /") != std::string::npos)
        ++tally().path_other;
    else
        ADD_FAILURE() << what << " (" << own << "): the message names no JSON path: " << msg;
}

void fuzz_json(const std::string& name, const json& doc, int n, const fs::path& dir,
               const std::function<void(const std::string&)>& read) {
    ++tally().inputs;
    std::mt19937_64 rng(20261218 + tally().inputs);
    const std::vector<JsonMutation> ms = mutate_json(doc, n, rng);
    const fs::path valid = dir / (name + "_valid.json");
    write(valid, doc.dump(2));
    read(valid.string());  // the valid document reads
    for (std::size_t k = 0; k < ms.size(); ++k) {
        const fs::path p = dir / (name + "_m" + std::to_string(k) + ".json");
        write(p, ms[k].text);
        const std::string what = name + " mutation " + std::to_string(k);
        expect_json_path(expect_clean([&] { read(p.string()); }, p.string(), what), ms[k], what);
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
    os.precision(10);
    os << "horizontal_displacement_mm,shear_force_N,vertical_displacement_mm\n";
    for (int i = 0; i < n; ++i) os << 0.05 * i << "," << 100.0 * (1.0 - std::exp(-0.2 * i)) << "," << -0.001 * i << "\n";
    return os.str();
}

std::string ini_text(int n) {
    std::ostringstream x, f, v;
    x.precision(10);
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
struct TextMutation {
    std::string text;
    int kind = 0;  // 0 cut, 1 bad number, 2 name, 3 line doubled, 4 separator, 5 byte
};

std::vector<TextMutation> mutate_text(const std::string& text, int n, std::mt19937_64& rng) {
    std::vector<TextMutation> out;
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
            while (s > 0 && std::string("0123456789.e-").find(t[s - 1]) != std::string::npos) --s;  // the whole number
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
        out.push_back({t, kind});
    }
    return out;
}

bool same_curve(const MeasuredTest& a, const MeasuredTest& b) {
    return a.displacement_m == b.displacement_m && a.shear_force_N == b.shear_force_N &&
           a.vertical_displacement_m == b.vertical_displacement_m;
}

// The first a.size() points of b.
bool first_points_of(const MeasuredTest& a, const MeasuredTest& b) {
    const auto pre = [&](const std::vector<double>& x, const std::vector<double>& y) {
        return x.size() <= y.size() && std::equal(x.begin(), x.end(), y.begin());
    };
    return pre(a.displacement_m, b.displacement_m) && pre(a.shear_force_N, b.shear_force_N) &&
           (a.vertical_displacement_m.empty() || pre(a.vertical_displacement_m, b.vertical_displacement_m));
}

// What any accepted curve must be: finite, strictly increasing in
// displacement, the arrays as long, at least the readers' 20 points.
void expect_valid_curve(const MeasuredTest& t, const std::string& what) {
    EXPECT_GE(t.size(), 20u) << what;
    EXPECT_EQ(t.shear_force_N.size(), t.size()) << what;
    EXPECT_TRUE(t.vertical_displacement_m.empty() || t.vertical_displacement_m.size() == t.size()) << what;
    for (std::size_t i = 0; i < t.size(); ++i) {
        EXPECT_TRUE(std::isfinite(t.displacement_m[i]) && std::isfinite(t.shear_force_N[i])) << what << " point " << i;
        if (i > 0) {
            EXPECT_GT(t.displacement_m[i], t.displacement_m[i - 1]) << what << " point " << i;
        }
    }
    for (double v : t.vertical_displacement_m) EXPECT_TRUE(std::isfinite(v)) << what;
}

// An accepted mutation of kind `kind` read right: the curve as it was
// (kinds 1-4: the change was outside the data), its first points (cut
// short; an .ini cut before its Vertical Displacement keeps x and F and says
// so in a note), or at least a valid curve (a byte broken may make another
// valid number).
void expect_read_right(const MeasuredTest& got, const MeasuredTest& orig, int kind, const std::string& what) {
    expect_valid_curve(got, what);
    const bool lost_vertical = got.vertical_displacement_m.empty() && !orig.vertical_displacement_m.empty();
    if (lost_vertical) {  // a cut before it or its key renamed: x and F kept, and a note
        bool noted = false;
        for (const std::string& n : got.notes) noted = noted || n.find("Vertical Displacement") != std::string::npos;
        EXPECT_TRUE(noted) << what << ": the dilation was lost without a note";
    }
    if (kind >= 1 && kind <= 4) {
        EXPECT_TRUE(lost_vertical ? got.displacement_m == orig.displacement_m && got.shear_force_N == orig.shear_force_N
                                  : same_curve(got, orig))
            << what << ": accepted with another curve";
        ++tally().accepted_same;
    } else if (kind == 0) {
        EXPECT_TRUE(first_points_of(got, orig)) << what << ": cut short and accepted with other values";
        ++tally().accepted_same;
    }
}

// The mutated text around its first difference from the original.
std::string around_change(const std::string& a, const std::string& b) {
    std::size_t i = 0;
    while (i < a.size() && i < b.size() && a[i] == b[i]) ++i;
    const std::size_t from = i > 30 ? i - 30 : 0;
    return "... " + a.substr(from, 60) + " ... became ... " + b.substr(from, 60) + " ...";
}

void fuzz_text(const std::string& name, const std::string& ext, const std::string& text, int n, const fs::path& dir,
               const std::function<MeasuredTest(const std::string&)>& read) {
    ++tally().inputs;
    std::mt19937_64 rng(20261218 + tally().inputs);
    const fs::path good = dir / (name + "_valid." + ext);
    write(good, text);
    const MeasuredTest orig = read(good.string());  // the valid file reads
    const std::vector<TextMutation> ms = mutate_text(text, n, rng);
    for (std::size_t k = 0; k < ms.size(); ++k) {
        const fs::path p = dir / (name + "_m" + std::to_string(k) + "." + ext);
        write(p, ms[k].text);
        const std::string what = name + " mutation " + std::to_string(k) + " (kind " + std::to_string(ms[k].kind) +
                                 ", " + around_change(text, ms[k].text) + ")";
        MeasuredTest got;
        if (expect_clean([&] { got = read(p.string()); }, p.string(), what).empty())
            expect_read_right(got, orig, ms[k].kind, what);
        tally().per_input[name]++;
    }
}

// A named mutation of a measured file with its stated outcome: refused, or
// accepted with the same curve as `orig` (or one the first points of the other).
enum class Outcome { refused, same, first_points };

void named_case(const std::string& input, const std::string& what, const fs::path& p, const std::string& text,
                Outcome want, const std::function<MeasuredTest(const std::string&)>& read, const MeasuredTest& orig,
                const std::string& says = "") {
    write(p, text);
    MeasuredTest got;
    const std::string msg = expect_clean([&] { got = read(p.string()); }, p.string(), input + ": " + what);
    tally().per_input[input + "_named"]++;
    if (want == Outcome::refused) {
        EXPECT_FALSE(msg.empty()) << input << ": " << what << ": accepted";
        if (!says.empty()) {
            EXPECT_NE(msg.find(says), std::string::npos) << input << ": " << what << ": " << msg;
        }
        return;
    }
    EXPECT_EQ(msg, "") << input << ": " << what;
    if (!msg.empty()) return;
    expect_valid_curve(got, input + ": " + what);
    if (want == Outcome::same) {
        EXPECT_TRUE(same_curve(got, orig)) << input << ": " << what;
    } else {
        EXPECT_TRUE(first_points_of(got, orig) || first_points_of(orig, got)) << input << ": " << what;
    }
    ++tally().accepted_same;
}

class Fuzz : public ::testing::Test {
protected:
    static void TearDownTestSuite() {
        const Tally& t = tally();
        std::printf("fuzz tally: %d inputs, %d mutations: %d clean errors, %d accepted\n", t.inputs, t.mutations,
                    t.errors, t.accepted);
        std::printf("  JSON errors of a value changed in place: %d name its path (or parent), %d another path\n",
                    t.path_own, t.path_other);
        std::printf("  measured files accepted with the curve unchanged (or its first points): %d\n", t.accepted_same);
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
    const auto csv = [&](const std::string& p) { return read_measured_csv(p, co); };
    const auto ini = [](const std::string& p) { return read_measured_dst1(p); };
    fuzz_text("csv", "csv", csv_text(60), 150, tmp.path(), csv);
    fuzz_text("ini", "ini", ini_text(60), 150, tmp.path(), ini);

    // named mutations of the CSV
    const std::string c60 = csv_text(60);
    write(tmp.path() / "c60.csv", c60);
    const MeasuredTest corig = csv((tmp.path() / "c60.csv").string());
    const auto row_start = [&](const std::string& t, int row) {  // row 0 = the header
        std::size_t at = 0;
        for (int k = 0; k < row; ++k) at = t.find('\n', at) + 1;
        return at;
    };
    const auto replace_row = [&](int row, const std::string& line) {
        std::string t = c60;
        const std::size_t a = row_start(t, row), e = t.find('\n', a);
        return t.replace(a, e - a, line);
    };
    const auto each_row = [&](const std::function<std::string(const std::string&)>& f) {
        std::istringstream in(c60);
        std::string out, line;
        while (std::getline(in, line)) out += f(line) + "\n";
        return out;
    };
    const auto field = [](const std::string& line, int k) {
        std::vector<std::string> f;
        std::stringstream ss(line);
        for (std::string x; std::getline(ss, x, ',');) f.push_back(x);
        std::string out;
        for (int i = 0; i < static_cast<int>(f.size()); ++i)
            if (i != k) out += (out.empty() ? "" : ",") + f[static_cast<std::size_t>(i)];
        return out;
    };
    ++tally().inputs;
    const fs::path cp = tmp.path() / "named.csv";
    named_case("csv", "too few points (10)", cp, csv_text(10), Outcome::refused, csv, corig, "looks aborted");
    named_case("csv", "the force column missing", cp, each_row([&](const std::string& l) { return field(l, 1); }),
               Outcome::refused, csv, corig, "no shear force column");
    named_case("csv", "an extra column", cp,
               each_row([](const std::string& l) { return l + (l[0] == 'h' ? ",temperature_C" : ",21.5"); }),
               Outcome::same, csv, corig);
    named_case("csv", "the force column renamed", cp,
               std::string(c60).replace(c60.find("shear_force_N"), 13, "force_N"), Outcome::refused, csv, corig,
               "no shear force column");
    named_case("csv", "a row with a field too few", cp, replace_row(30, "1.45,99.0"), Outcome::refused, csv, corig,
               "a missing column");
    named_case("csv", "NaN in a row", cp, replace_row(30, "1.45,nan,-0.029"), Outcome::refused, csv, corig);
    named_case("csv", "text in a number", cp, replace_row(30, "1.45,99.0abc,-0.029"), Outcome::refused, csv, corig);
    named_case("csv", "the displacement going back", cp, replace_row(30, "1.0,99.0,-0.029"), Outcome::refused, csv,
               corig, "must increase strictly");
    named_case("csv", "the displacement standing still", cp, replace_row(30, "1.4,99.0,-0.029"), Outcome::refused,
               csv, corig, "must increase strictly");
    named_case("csv", "cut inside the last number", cp, c60.substr(0, c60.size() - 3), Outcome::refused, csv, corig,
               "looks truncated");
    named_case("csv", "cut at the end of row 40", cp, c60.substr(0, row_start(c60, 41)), Outcome::first_points, csv,
               corig);
    named_case("csv", "cut at the end of row 10", cp, c60.substr(0, row_start(c60, 11)), Outcome::refused, csv, corig,
               "looks aborted");
    named_case("csv", "an empty file", cp, "", Outcome::refused, csv, corig, "empty");
    named_case("csv", "the header only", cp, c60.substr(0, row_start(c60, 1)), Outcome::refused, csv, corig);
    named_case("csv", "CRLF line ends", cp, each_row([](const std::string& l) { return l + "\r"; }), Outcome::same,
               csv, corig);
    // a huge file: 400,000 rows (12 MB), read within the time bound; its
    // 20 m of travel is no laboratory test, and is refused as such
    const std::string huge = csv_text(400000);
    write(cp, huge);
    named_case("csv", "400,000 rows (12 MB)", cp, huge, Outcome::refused, csv, corig, "expected at most 500 mm of travel");

    // named mutations of the .ini
    const std::string i60 = ini_text(60);
    write(tmp.path() / "i60.ini", i60);
    const MeasuredTest iorig = ini((tmp.path() / "i60.ini").string());
    const auto line_with = [&](const std::string& t, const std::string& key) {
        const std::size_t a = t.find(key), e = t.find('\n', a);
        return std::make_pair(a, e);
    };
    const auto without_line = [&](const std::string& key) {
        std::string t = i60;
        const auto [a, e] = line_with(t, key);
        return t.erase(a, e - a + 1);
    };
    const auto array_value = [&](const std::string& key, int k, const std::string& v) {
        std::string t = i60;
        auto [a, e] = line_with(t, key + "=\"");
        std::size_t s = a + key.size() + 2;
        for (int i = 0; i < k; ++i) s = t.find(',', s) + 1;
        const std::size_t end = t.find_first_of(",\"", s);
        return t.replace(s, end - s, v);
    };
    ++tally().inputs;
    const fs::path ip = tmp.path() / "named.ini";
    named_case("ini", "no [Shearing Stage] (renamed [Shearing])", ip,
               std::string(i60).replace(i60.find("[Shearing Stage]"), 16, "[Shearing]"), Outcome::refused, ini, iorig,
               "no section [Shearing Stage]");
    named_case("ini", "no [Shearing Stage] (cut before it)", ip, i60.substr(0, i60.find("[Shearing Stage]")),
               Outcome::refused, ini, iorig, "no section [Shearing Stage]");
    named_case("ini", "too few points (10)", ip, ini_text(10), Outcome::refused, ini, iorig, "looks aborted");
    named_case("ini", "NaN in Force", ip, array_value("Force", 30, "nan"), Outcome::refused, ini, iorig);
    named_case("ini", "text in a number", ip, array_value("Force", 30, "6x0"), Outcome::refused, ini, iorig);
    named_case("ini", "an empty value in the array", ip, array_value("Force", 30, ""), Outcome::refused, ini, iorig);
    named_case("ini", "the displacement going back", ip, array_value("Horizontal Displacement", 30, "0.1"),
               Outcome::refused, ini, iorig, "must increase strictly");
    named_case("ini", "Force one value longer", ip, array_value("Force", 30, "60,61"), Outcome::refused, ini, iorig,
               "must be as long");
    named_case("ini", "no Force", ip, without_line("Force="), Outcome::refused, ini, iorig);
    named_case("ini", "no Horizontal Displacement", ip, without_line("Horizontal Displacement="), Outcome::refused, ini,
               iorig);
    named_case("ini", "cut inside Force", ip, i60.substr(0, i60.find("Force=") + 40), Outcome::refused, ini, iorig,
               "looks truncated");
    named_case("ini", "a key twice", ip, i60 + "Force=\"1,2\"\n", Outcome::refused, ini, iorig, "second time");
    named_case("ini", "an extra key", ip, std::string(i60).insert(i60.find("Force="), "Temperature=21.5\n"),
               Outcome::same, ini, iorig);
    named_case("ini", "no line end at the end (as the apparatus writes it)", ip, i60.substr(0, i60.size() - 1),
               Outcome::same, ini, iorig);
    {
        // no Vertical Displacement: x and F read, a note says the dilation was not
        write(ip, without_line("Vertical Displacement="));
        const MeasuredTest t = ini(ip.string());
        EXPECT_EQ(t.displacement_m, iorig.displacement_m);
        EXPECT_TRUE(t.vertical_displacement_m.empty());
        ASSERT_FALSE(t.notes.empty());
        EXPECT_NE(t.notes.back().find("no Vertical Displacement"), std::string::npos) << t.notes.back();
        ++tally().mutations;
        ++tally().accepted;
        ++tally().accepted_same;
        tally().per_input["ini_named"]++;
    }
    const std::string ihuge = ini_text(200000);
    write(ip, ihuge);
    named_case("ini", "200,000 points (5 MB)", ip, ihuge, Outcome::refused, ini, iorig, "expected at most 500 mm of travel");
}

// Whole-program runs of mutated inputs with a timeout: exit code 1 and the
// file named on stderr (run, calibrate, explain, study).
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
    // calibrate and explain on a measured file with NaN in a row, a study with
    // a value out of range: exit 1 naming the file (and for JSON the path)
    std::string bad = csv_text(60);
    const std::size_t row = [&] {
        std::size_t at = 0;
        for (int k = 0; k < 31; ++k) at = bad.find('\n', at) + 1;
        return at;
    }();
    bad.replace(row, bad.find(',', row) - row, "NaN");
    write(tmp.path() / "bad.csv", bad);
    json cal = load(k_data + "/calibrations/enschede_loose.json");
    cal["base_case"] = k_data + "/cases/enschede_sand.json";
    cal["tests"] = json::array({json{{"name", "t1"}, {"file", "bad.csv"}, {"format", "csv"}, {"normal_load", 180.0}}});
    write(tmp.path() / "cal.json", cal.dump());
    json loop = load(k_data + "/calibrations/enschede_loose_loop.json");
    loop["base_case"] = cal["base_case"];
    loop["tests"] = cal["tests"];
    write(tmp.path() / "loop.json", loop.dump());
    json study = load(k_data + "/studies/tiny.json");
    study["base_case"] = k_data + "/cases/calibrated.json";
    study["set"]["protocol.time_step"] = -1;
    write(tmp.path() / "study.json", study.dump());
    for (const auto& [cmd, names] : std::vector<std::pair<std::string, std::vector<std::string>>>{
             {"calibrate cal.json", {"bad.csv"}},
             {"explain loop.json", {"bad.csv"}},
             {"study study.json", {"study.json", "/protocol/time_step"}}}) {
        const std::string err = (tmp.path() / "cli.err").string();
        const std::string line = "cd " + tmp.path().string() + " && timeout 20 " + std::string(SHEARLAB_BINARY) + " " +
                                 cmd + " --out " + (tmp.path() / "out").string() + " --quiet 2>" + err;
        const int rc = std::system(line.c_str());
        EXPECT_TRUE(WIFEXITED(rc) && WEXITSTATUS(rc) == 1) << cmd << ": " << rc;
        std::ifstream in(err);
        std::stringstream ss;
        ss << in.rdbuf();
        for (const std::string& n : names) {
            EXPECT_NE(ss.str().find(n), std::string::npos) << cmd << ": " << ss.str();
        }
        EXPECT_FALSE(fs::exists(tmp.path() / "out" / "cases")) << cmd;  // nothing ran
        ++tally().mutations;
        ++tally().errors;
    }
}

}  // namespace
}  // namespace shearlab
