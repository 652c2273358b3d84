// `study collect` (collect_study, study/protocol/study_runner.cpp) with shards
// that are missing, partly finished or from another study. The output
// directories are written here as the runner writes them (study.json with the
// resolved study, cases/<id>.json, curves/<id>.csv), with made-up metrics, so
// no case is simulated:
//   * a missing shard is an error naming it, and nothing is merged;
//   * a partly finished shard gives what it has: its finished cases (ok and
//     failed, with the error) are merged, the others are reported missing by
//     id, a half-written result (a temporary, a curve without its record, a
//     record without its curve) is not taken for one;
//   * a shard of another study (another definition) is an error naming both
//     study files, and nothing of it is merged; a record made from another
//     case input (its key) is never merged;
//   * a record of another shear revision (or of a build that named none) is
//     not finished for a run: a resume runs it again (a collect tabulates it
//     and counts it); a record of another build of the same revision is kept,
//     and the runner counts it.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "study/io/study_definition.hpp"
#include "study/protocol/direct_shear.hpp"
#include "study/protocol/packing.hpp"
#include "study/protocol/study_runner.hpp"
#include "tests/temp_dir.hpp"

namespace shearlab {
namespace {

using nlohmann::json;
namespace fs = std::filesystem;

// 2 x 2 grid, one seed: 4 cases.
json study_doc(double second_modulus = 3e7) {
    return {{"base_case", "cases/calibrated.json"},
            {"design", "grid"},
            {"seeds", {1}},
            {"parameters",
             {{{"name", "shear_modulus"}, {"path", "material.shear_modulus"}, {"values", {1e7, second_modulus}}},
              {{"name", "bond_radius"}, {"path", "bond.radius"}, {"values", {0.5e-3, 1.5e-3}}}}}};
}
// The same design on another base (a lighter load): the same case ids, other keys.
json lighter_study_doc() {
    json d = study_doc();
    d["set"] = {{"protocol.normal_load", 300.0}};
    return d;
}

Study read(const json& d) { return read_study(d, "study.json", SHEARLAB_DATA_DIR); }

std::string slurp(const fs::path& p) {
    std::ifstream in(p, std::ios::binary);
    std::stringstream ss;
    ss << in.rdbuf();
    return ss.str();
}

void write(const fs::path& p, const std::string& text) {
    fs::create_directories(p.parent_path());
    std::ofstream(p, std::ios::binary) << text;
}

// An output directory of `s` as run_study leaves it before any case finished.
void make_study_dir(const fs::path& dir, const Study& s) {
    fs::create_directories(dir / "cases");
    fs::create_directories(dir / "curves");
    write(dir / "study.json", json({{"format", 1}, {"study", s.resolved()}}).dump(2) + "\n");
}

std::string curve_text(const StudyCase& c) { return "shear_displacement_mm,shear_force_N\n0,0\n0.1," + c.id + "\n"; }

// The engine a record names: this build and revision unless told.
json engine(const std::string& build = engine_build_id(), int revision = k_shear_revision) {
    return {{"version", SHEARLAB_VERSION}, {"build", build}, {"shear_revision", revision}};
}

// A finished case: its curve, then its record (the runner's order).
void finish_ok(const fs::path& dir, const StudyCase& c, double peak, const json& made_by = engine()) {
    write(dir / "curves" / (c.id + ".csv"), curve_text(c));
    const json r = {{"id", c.id},         {"seed", c.seed},
                    {"key", c.key},       {"status", "ok"},
                    {"metrics", {{"peak_shear_force_N", peak}}},
                    {"box_area_m2", 2.8e-3}, {"summary", {{"normal_force_target_N", 400.0}}},
                    {"engine", made_by}};
    write(dir / "cases" / (c.id + ".json"), r.dump(1) + "\n");
}

void finish_failed(const fs::path& dir, const StudyCase& c, const std::string& error, const json& made_by = engine()) {
    const json r = {{"id", c.id}, {"seed", c.seed}, {"key", c.key}, {"status", "failed"}, {"error", error},
                    {"engine", made_by}};
    write(dir / "cases" / (c.id + ".json"), r.dump(1) + "\n");
}

std::map<std::string, std::string> status_by_case(const fs::path& dir) {
    std::ifstream in(dir / "results.csv");
    std::string line;
    std::getline(in, line);
    std::map<std::string, std::string> out;
    while (std::getline(in, line)) {
        const auto a = line.find(','), b = line.find(',', a + 1);
        out[line.substr(0, a)] = line.substr(a + 1, b - a - 1);
    }
    return out;
}

TEST(StudyCollect, MissingShardIsAnErrorNamingIt) {
    const Study s = read(study_doc());
    ASSERT_EQ(s.cases.size(), 4u);
    const test::TempDir tmp("collect_missing");
    const fs::path out = tmp / "out", gone = tmp / "shard_never_written";
    make_study_dir(out, s);
    finish_ok(out, s.cases[0], 100.0);
    try {
        (void)collect_study(out.string(), {gone.string()}, true);
        ADD_FAILURE() << "a missing shard was accepted";
    } catch (const std::runtime_error& e) {
        EXPECT_NE(std::string(e.what()).find(gone.string()), std::string::npos) << e.what();
        EXPECT_NE(std::string(e.what()).find("not found"), std::string::npos) << e.what();
    }
    EXPECT_FALSE(fs::exists(out / "results.csv"));  // no tables from a merge that did not happen
    // with no study.json of its own, the first shard gives it: missing, the
    // same error (not a file-system error about a copy), and nothing created
    const fs::path fresh = tmp / "fresh";
    try {
        (void)collect_study(fresh.string(), {gone.string()}, true);
        ADD_FAILURE() << "a missing first shard was accepted";
    } catch (const std::runtime_error& e) {
        EXPECT_NE(std::string(e.what()).find(gone.string()), std::string::npos) << e.what();
        EXPECT_NE(std::string(e.what()).find("not found"), std::string::npos) << e.what();
    }
    EXPECT_FALSE(fs::exists(fresh / "study.json"));
}

TEST(StudyCollect, PartialShardGivesWhatItHasAndNamesTheRest) {
    const Study s = read(study_doc());
    const test::TempDir tmp("collect_partial");
    const fs::path a = tmp / "a", b = tmp / "b";
    make_study_dir(a, s);
    make_study_dir(b, s);
    // share a: cases 0 and 2, both finished
    finish_ok(a, s.cases[0], 101.0);
    finish_ok(a, s.cases[2], 103.0);
    // share b: case 1 finished, case 3 failed, and the leftovers of a killed
    // writer: a temporary of case 3's record and a curve of case 2 without
    // its record (case 2 is a's)
    finish_ok(b, s.cases[1], 102.0);
    finish_failed(b, s.cases[3], "the lid force did not settle");
    write(b / "cases" / (s.cases[3].id + ".json.tmp.host.1.2.3"), "{\"id\": \"" + s.cases[3].id);
    write(b / "curves" / (s.cases[2].id + ".csv"), "truncated");

    const CollectReport r = collect_study(a.string(), {b.string()}, true);
    EXPECT_EQ(r.ok, 3u);
    EXPECT_EQ(r.failed, 1u);
    EXPECT_EQ(r.missing, 0u);
    EXPECT_TRUE(r.missing_ids.empty());
    EXPECT_EQ(slurp(a / "curves" / (s.cases[1].id + ".csv")), curve_text(s.cases[1]));
    EXPECT_EQ(slurp(a / "curves" / (s.cases[2].id + ".csv")), curve_text(s.cases[2]));  // a's own, kept
    const auto st = status_by_case(a);
    EXPECT_EQ(st.at(s.cases[0].id), "ok");
    EXPECT_EQ(st.at(s.cases[1].id), "ok");
    EXPECT_EQ(st.at(s.cases[2].id), "ok");
    EXPECT_EQ(st.at(s.cases[3].id), "failed");  // not lost as "missing"
    EXPECT_NE(slurp(a / "results.csv").find("the lid force did not settle"), std::string::npos);

    // a share that has not finished everything: its unfinished cases are
    // reported missing by id, the tables written from the rest
    const fs::path c = tmp / "c", d = tmp / "d";
    make_study_dir(c, s);
    make_study_dir(d, s);
    finish_ok(c, s.cases[0], 101.0);
    finish_ok(d, s.cases[1], 102.0);
    write(d / "curves" / (s.cases[3].id + ".csv"), curve_text(s.cases[3]));  // curve written, record not yet
    finish_ok(d, s.cases[2], 103.0);
    fs::remove(d / "curves" / (s.cases[2].id + ".csv"));  // a record whose curve is gone (a partial copy)
    const CollectReport p = collect_study(c.string(), {d.string()}, true);
    EXPECT_EQ(p.ok, 2u);
    EXPECT_EQ(p.failed, 0u);
    EXPECT_EQ(p.missing, 2u);
    EXPECT_EQ(p.missing_ids, (std::vector<std::string>{s.cases[2].id, s.cases[3].id}));
    const auto sp = status_by_case(c);
    EXPECT_EQ(sp.at(s.cases[2].id), "missing");
    EXPECT_EQ(sp.at(s.cases[3].id), "missing");
    EXPECT_FALSE(fs::exists(c / "cases" / (s.cases[3].id + ".json")));
    EXPECT_FALSE(fs::exists(c / "cases" / (s.cases[2].id + ".json")));
}

TEST(StudyCollect, ADescriptionIsNotADifferentStudy) {
    // The same cases under another description (a calibration writes the
    // path of its file there, as the user typed it): merged, not refused.
    json d = study_doc();
    d["description"] = "as typed: ./calibration.json";
    const Study s = read(study_doc());
    const Study same = read(d);
    const test::TempDir tmp("collect_description");
    const fs::path a = tmp / "a", b = tmp / "b";
    make_study_dir(a, s);
    make_study_dir(b, same);
    finish_ok(a, s.cases[0], 101.0);
    finish_ok(b, same.cases[1], 102.0);
    const CollectReport r = collect_study(a.string(), {b.string()}, true);
    EXPECT_EQ(r.ok, 2u);
    // anything else that differs still makes it another study
    json e = study_doc();
    e["seeds"] = {1, 3};
    const fs::path c = tmp / "c";
    make_study_dir(c, read(e));
    EXPECT_THROW((void)collect_study(a.string(), {c.string()}, true), std::runtime_error);
}

TEST(StudyCollect, ForeignShardIsAnErrorAndNothingIsMerged) {
    const Study s = read(study_doc());
    const Study other = read(study_doc(2e7));  // another definition: another modulus level
    const test::TempDir tmp("collect_foreign");
    const fs::path a = tmp / "a", b = tmp / "b", f = tmp / "foreign";
    make_study_dir(a, s);
    make_study_dir(b, s);
    make_study_dir(f, other);
    finish_ok(a, s.cases[0], 101.0);
    finish_ok(b, s.cases[1], 102.0);
    for (const StudyCase& c : other.cases) finish_ok(f, c, 200.0);
    try {
        (void)collect_study(a.string(), {b.string(), f.string()}, true);
        ADD_FAILURE() << "a shard of another study was accepted";
    } catch (const std::runtime_error& e) {
        const std::string w = e.what();
        EXPECT_NE(w.find((f / "study.json").string()), std::string::npos) << w;
        EXPECT_NE(w.find((a / "study.json").string()), std::string::npos) << w;
        EXPECT_NE(w.find("different study"), std::string::npos) << w;
    }
    // nothing of the foreign shard is merged (b, before it, is this study's
    // and may be): none of its cases, and a's own record of the case id the
    // two studies share is a's
    for (const StudyCase& c : other.cases)
        if (c.values[0] == 2e7) {
            EXPECT_FALSE(fs::exists(a / "cases" / (c.id + ".json"))) << c.id;
        }
    std::ifstream own(a / "cases" / (s.cases[0].id + ".json"));
    EXPECT_EQ(json::parse(own)["metrics"]["peak_shear_force_N"].get<double>(), 101.0);
    EXPECT_FALSE(fs::exists(a / "results.csv"));  // no tables from an aborted collect

    // a shard of the same study holding a record made from another case input
    // (by a study of the same design on a lighter load: same id, another key)
    // is not merged
    const Study lighter = read(lighter_study_doc());
    const fs::path g = tmp / "g";
    make_study_dir(g, s);
    const StudyCase* twin = &lighter.cases[0];
    ASSERT_EQ(twin->id, s.cases[0].id);
    ASSERT_NE(twin->key, s.cases[0].key);
    const fs::path h = tmp / "h";
    make_study_dir(h, s);
    finish_ok(g, *twin, 999.0);
    const CollectReport r = collect_study(h.string(), {g.string()}, true);
    EXPECT_EQ(r.ok, 0u);
    EXPECT_EQ(r.missing, 4u);
    EXPECT_FALSE(fs::exists(h / "cases" / (s.cases[0].id + ".json")));
}

TEST(StudyCollect, ARecordOfAnotherShearRevisionIsRunAgain) {
    const Study s = read(study_doc());
    const test::TempDir tmp("collect_revision");
    const fs::path a = tmp / "a";
    make_study_dir(a, s);
    finish_ok(a, s.cases[0], 101.0);                                   // this build
    finish_ok(a, s.cases[1], 102.0, engine("0123456789abcdef"));        // another build, same revision
    finish_ok(a, s.cases[2], 103.0, engine(engine_build_id(), k_shear_revision - 1));  // an older revision
    finish_failed(a, s.cases[3], "diverged", engine(engine_build_id(), k_shear_revision + 1));
    // the tables take every finished record, the older revision's too (a
    // collect of a study made before must not empty them), and count it
    const CollectReport r = collect_study(a.string(), {}, true);
    EXPECT_EQ(r.ok, 3u);
    EXPECT_EQ(r.other_revision, 1u);
    EXPECT_EQ(r.failed, 0u);
    EXPECT_EQ(r.missing, 1u);
    // a run of the study runs the older revision's case again, and the other revision's failure
    const std::vector<std::size_t> todo = unfinished_cases(s, a.string());
    EXPECT_EQ(todo, (std::vector<std::size_t>{2, 3}));
    // a record that names no engine (made before revisions were recorded)
    json old = json::parse(slurp(a / "cases" / (s.cases[0].id + ".json")));
    old.erase("engine");
    write(a / "cases" / (s.cases[0].id + ".json"), old.dump(1) + "\n");
    EXPECT_EQ(unfinished_cases(s, a.string()), (std::vector<std::size_t>{0, 2, 3}));
}

TEST(StudyCollect, TheRunnerCountsTheFinishedCasesOfAnotherBuild) {
    // every case finished, one by another build: nothing is simulated, the
    // report counts it, and the tables take all four
    const Study s = read(study_doc());
    const test::TempDir tmp("collect_other_build");
    const fs::path a = tmp / "a";
    make_study_dir(a, s);
    for (std::size_t i = 0; i < s.cases.size(); ++i)
        finish_ok(a, s.cases[i], 100.0 + static_cast<double>(i), i == 2 ? engine("0123456789abcdef") : engine());
    StudyRunOptions o;
    o.out_dir = a.string();
    o.quiet = true;
    const StudyRunReport rep = run_study(s, o);
    EXPECT_EQ(rep.already_done, 4u);
    EXPECT_EQ(rep.other_build, 1u);
    EXPECT_EQ(rep.ran, 0u);
    EXPECT_TRUE(rep.aggregated);
}

// A run into the folder of another study is refused before any case, naming
// the study's keys that differ.
TEST(StudyCollect, ARunIntoAnotherStudysFolderNamesWhatDiffers) {
    const Study s = read(study_doc());
    const test::TempDir tmp("collect_names_difference");
    const fs::path a = tmp / "a";
    make_study_dir(a, s);
    StudyRunOptions o;
    o.out_dir = a.string();
    o.quiet = true;
    try {
        (void)run_study(read(lighter_study_doc()), o);
        ADD_FAILURE() << "a run into another study's folder was taken";
    } catch (const StudyDirectoryMismatch& e) {
        const std::string w = e.what();
        EXPECT_NE(w.find("holds a different study (it differs in /base)"), std::string::npos) << w;
    }
    EXPECT_FALSE(fs::exists(a / "results.csv"));
}

}  // namespace
}  // namespace shearlab
