// The study runner end to end on data/studies/tiny.json (2 parameters x 2
// values, 91 spheres, 3 mm of shear: a few seconds per case): a full run
// writes every table; shards plus collect give the same tables as one run;
// a run killed in the middle resumes without redoing its finished cases; bad
// input fails before any case runs.
#include <gtest/gtest.h>

#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <csignal>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "study/protocol/study_runner.hpp"
#include "tests/temp_dir.hpp"

namespace shearlab {
namespace {

namespace fs = std::filesystem;

const std::string k_tiny = std::string(SHEARLAB_DATA_DIR) + "/studies/tiny.json";

// The scratch root of this test process (unique: two test runs on one machine
// never share it), removed at exit.
const fs::path& scratch() {
    static const test::TempDir d("study");
    return d.path();
}

fs::path fresh_dir(const std::string& name) {
    const fs::path d = scratch() / name;
    fs::remove_all(d);
    return d;
}

std::string slurp(const fs::path& p) {
    std::ifstream in(p, std::ios::binary);
    std::stringstream ss;
    ss << in.rdbuf();
    return ss.str();
}

// results.csv without the wall_time_s column (the only one that may differ)
std::vector<std::string> results_without_time(const fs::path& dir) {
    std::ifstream in(dir / "results.csv");
    std::vector<std::string> rows;
    std::size_t skip = 0;
    for (std::string line; std::getline(in, line);) {
        std::vector<std::string> f;
        std::stringstream ss(line);
        for (std::string x; std::getline(ss, x, ',');) f.push_back(x);
        if (rows.empty())
            for (std::size_t i = 0; i < f.size(); ++i)
                if (f[i] == "wall_time_s") skip = i;
        std::string out;
        for (std::size_t i = 0; i < f.size(); ++i)
            if (i != skip) out += f[i] + ",";
        rows.push_back(out);
    }
    return rows;
}

StudyRunOptions options(const fs::path& out, const fs::path& cache) {
    StudyRunOptions o;
    o.out_dir = out.string();
    o.cache_dir = cache.string();
    o.jobs = 2;
    o.quiet = true;
    return o;
}

TEST(Study, FullRunAndShardsPlusCollectGiveTheSameTables) {
    const Study s = load_study(k_tiny);
    ASSERT_EQ(s.cases.size(), 4u);
    const fs::path cache = fresh_dir("cache1"), a = fresh_dir("full"), b1 = fresh_dir("shard1"),
                   b2 = fresh_dir("shard2");
    const StudyRunReport ra = run_study(s, options(a, cache));
    EXPECT_EQ(ra.ran, 4u);
    EXPECT_EQ(ra.failed, 0u);
    EXPECT_TRUE(ra.aggregated);
    const auto rows = results_without_time(a);
    ASSERT_EQ(rows.size(), 5u);  // header + 4 cases
    for (std::size_t i = 1; i < rows.size(); ++i) EXPECT_NE(rows[i].find(",ok,"), std::string::npos) << rows[i];
    for (const StudyCase& c : s.cases) EXPECT_TRUE(fs::exists(a / "curves" / (c.id + ".csv"))) << c.id;
    // sensitivity rows for both parameters; a stiffer particle raises the peak of this sample
    // (1e7 vs 3e7 Pa: measured 92 -> 151 N and 101 -> 167 N)
    const std::string sens = slurp(a / "sensitivity.csv");
    EXPECT_NE(sens.find("shear_modulus,Pa,peak_shear_force_N"), std::string::npos);
    EXPECT_NE(sens.find("bond_radius,m,peak_shear_force_N"), std::string::npos);
    EXPECT_TRUE(fs::exists(a / "fits.json"));
    {
        // the effect itself, from results.csv: at each bond radius (the same
        // packing seed, so the pair differs only in the modulus) the peak at
        // 3e7 Pa exceeds the one at 1e7 Pa by more than 30 % (measured +64 %
        // and +65 %; a modulus that did not reach the contacts gives +0 %)
        std::ifstream in(a / "results.csv");
        std::vector<std::vector<std::string>> table;
        for (std::string line; std::getline(in, line);) {
            std::vector<std::string> f;
            std::stringstream ss(line);
            for (std::string x; std::getline(ss, x, ',');) f.push_back(x);
            table.push_back(f);
        }
        ASSERT_EQ(table.size(), 5u);
        std::size_t col_g = 0, col_r = 0, col_peak = 0;
        for (std::size_t i = 0; i < table[0].size(); ++i) {
            if (table[0][i].rfind("shear_modulus", 0) == 0) col_g = i;
            if (table[0][i].rfind("bond_radius", 0) == 0) col_r = i;
            if (table[0][i] == "peak_shear_force_N") col_peak = i;
        }
        ASSERT_TRUE(col_g && col_r && col_peak) << "results.csv header lacks a parameter or the peak column";
        std::map<std::string, std::map<double, double>> peak;  // bond radius -> modulus -> peak
        for (std::size_t r = 1; r < table.size(); ++r)
            peak[table[r][col_r]][std::stod(table[r][col_g])] = std::stod(table[r][col_peak]);
        ASSERT_EQ(peak.size(), 2u);
        for (const auto& [radius, by_g] : peak) {
            ASSERT_EQ(by_g.size(), 2u) << radius;
            EXPECT_GT(by_g.rbegin()->second, 1.3 * by_g.begin()->second)
                << "bond radius " << radius << ": peak " << by_g.begin()->second << " N at 1e7 Pa, "
                << by_g.rbegin()->second << " N at 3e7 Pa";
        }
    }

    // two shares in separate directories, merged by collect
    StudyRunOptions o1 = options(b1, cache), o2 = options(b2, cache);
    o1.shards = o2.shards = 2;
    o1.shard = 0;
    o2.shard = 1;
    const StudyRunReport r1 = run_study(s, o1);
    EXPECT_EQ(r1.selected, 2u);
    EXPECT_FALSE(r1.aggregated);  // half the cases are elsewhere
    (void)run_study(s, o2);
    const CollectReport col = collect_study(b1.string(), {b2.string()}, true);
    EXPECT_EQ(col.ok, 4u);
    EXPECT_EQ(col.missing, 0u);
    EXPECT_EQ(results_without_time(b1), rows);
    for (const StudyCase& c : s.cases)
        EXPECT_EQ(slurp(b1 / "curves" / (c.id + ".csv")), slurp(a / "curves" / (c.id + ".csv"))) << c.id;
    EXPECT_EQ(slurp(b1 / "sensitivity.csv"), sens);

    // the figures script draws from the tables (skipped without Debian's matplotlib)
    if (std::system("/usr/bin/python3 -c 'import matplotlib' 2>/dev/null") == 0) {
        const fs::path figs = a / "figures";
        const std::string cmd = "/usr/bin/python3 " + std::string(SHEARLAB_SOURCE_DIR) + "/scripts/plot_study.py " +
                                a.string() + " --out " + figs.string() + " > /dev/null";
        EXPECT_EQ(std::system(cmd.c_str()), 0) << cmd;
        EXPECT_TRUE(fs::exists(figs / "curves_shear_modulus.png"));
        EXPECT_TRUE(fs::exists(figs / "curves_bond_radius.png"));
    }

    // a rerun finds everything done and redoes nothing
    const StudyRunReport again = run_study(s, options(a, cache));
    EXPECT_EQ(again.already_done, 4u);
    EXPECT_EQ(again.ran, 0u);
}

// Runs `shearlab study` in a child process; returns its pid.
pid_t spawn_study(const fs::path& out, const fs::path& cache) {
    const pid_t pid = fork();
    if (pid == 0) {
        const std::string o = out.string(), c = cache.string();
        execl(SHEARLAB_BINARY, SHEARLAB_BINARY, "study", k_tiny.c_str(), "--out", o.c_str(), "--cache", c.c_str(),
              "--jobs", "1", "--quiet", static_cast<char*>(nullptr));
        _exit(127);
    }
    return pid;
}

std::size_t finished_cases(const fs::path& out) {
    std::size_t n = 0;
    if (!fs::exists(out / "cases")) return 0;
    for (const auto& e : fs::directory_iterator(out / "cases"))
        if (e.path().extension() == ".json") ++n;
    return n;
}

// Starts `shearlab study` on tiny.json, sends `sig` as soon as its first case
// has finished, and returns the child's wait status.
int signal_after_first_case(const fs::path& out, const fs::path& cache, int sig) {
    const pid_t pid = spawn_study(out, cache);
    EXPECT_GT(pid, 0);
    const auto t0 = std::chrono::steady_clock::now();
    while (finished_cases(out) < 1 && std::chrono::steady_clock::now() - t0 < std::chrono::minutes(3))
        std::this_thread::sleep_for(std::chrono::milliseconds(50));
    kill(pid, sig);
    int status = 0;
    waitpid(pid, &status, 0);
    return status;
}

TEST(Study, KilledInTheMiddleResumesWithoutRedoingFinishedCases) {
    const fs::path cache = fresh_dir("cache2"), out = fresh_dir("killed");
    // killed hard after the first finished case: no chance to tidy up
    (void)signal_after_first_case(out, cache, SIGKILL);
    const std::size_t before = finished_cases(out);
    ASSERT_GE(before, 1u);
    ASSERT_LT(before, 4u) << "the study finished before it could be killed";
    // the finished results, as they were before the restart
    std::map<std::string, std::string> kept;
    for (const auto& e : fs::directory_iterator(out / "cases")) kept[e.path().string()] = slurp(e.path());

    const StudyRunReport r = run_study(load_study(k_tiny), options(out, cache));
    EXPECT_EQ(r.already_done, before);
    EXPECT_EQ(r.ran, 4u - before);
    EXPECT_EQ(r.failed, 0u);
    EXPECT_TRUE(r.aggregated);
    for (const auto& [path, text] : kept) EXPECT_EQ(slurp(path), text) << path << " was rewritten";
    // no temporary left behind by the killed writer is mistaken for a result
    EXPECT_EQ(finished_cases(out), 4u);
}

// SIGTERM (a cluster's time limit, Ctrl-C) stops the dispatch of new cases:
// the running case finishes and is kept, the run says it was interrupted, and
// a rerun does the rest. Deterministic: the signal is raised from the hook
// that runs when the first case has finished (one job, so nothing else is
// running), into a handler that does what the command's does.
void on_test_sigterm(int) { request_study_stop(); }

TEST(Study, TerminatedStopsCleanlyAndResumes) {
    const fs::path cache = fresh_dir("cache4"), out = fresh_dir("terminated");
    const auto previous = std::signal(SIGTERM, on_test_sigterm);
    StudyRunOptions o = options(out, cache);
    o.jobs = 1;
    std::vector<std::string> finished;
    o.on_case_finished = [&](const std::string& id) {
        finished.push_back(id);
        if (finished.size() == 1) std::raise(SIGTERM);
    };
    const StudyRunReport r = run_study(load_study(k_tiny), o);
    std::signal(SIGTERM, previous);
    EXPECT_TRUE(r.interrupted);
    EXPECT_EQ(r.ran, 1u);
    EXPECT_EQ(finished.size(), 1u);
    EXPECT_EQ(finished_cases(out), 1u);  // the case that was running when the signal came, kept
    EXPECT_FALSE(r.aggregated);
    EXPECT_TRUE(fs::exists(out / "results.csv"));  // the tables of what finished
    const StudyRunReport again = run_study(load_study(k_tiny), options(out, cache));
    EXPECT_FALSE(again.interrupted);
    EXPECT_EQ(again.already_done, 1u);
    EXPECT_EQ(again.ran, 3u);
    EXPECT_TRUE(again.aggregated);
}

// A case that fails at run time (here: a load stage far too short for the
// servo) is reported with its error; the other cases still run and count.
TEST(Study, AFailedCaseIsReportedAndTheOthersGoOn) {
    nlohmann::json d = nlohmann::json::parse(slurp(k_tiny));
    d["base_case"] = std::string(SHEARLAB_DATA_DIR) + "/cases/calibrated.json";
    d["design"] = "grid";
    d["parameters"] = {{{"name", "load_max_time"}, {"path", "protocol.load_max_time"}, {"unit", "s"},
                        {"values", {1e-4, 1.0}}}};
    const Study s = read_study(d, "fail.json", ".");
    ASSERT_EQ(s.cases.size(), 2u);
    const fs::path cache = fresh_dir("cache3"), out = fresh_dir("failing");
    const StudyRunReport r = run_study(s, options(out, cache));
    EXPECT_EQ(r.ran, 2u);
    EXPECT_EQ(r.failed, 1u);
    std::ifstream in(out / "results.csv");
    std::string head, row1, row2;
    std::getline(in, head);
    std::getline(in, row1);
    std::getline(in, row2);
    EXPECT_NE(row1.find(",failed,"), std::string::npos) << row1;
    EXPECT_NE(row1.find("did not settle"), std::string::npos) << row1;  // the error, in the row
    EXPECT_NE(row2.find(",ok,"), std::string::npos) << row2;
    // a rerun retries the failed case only
    const StudyRunReport again = run_study(s, options(out, cache));
    EXPECT_EQ(again.already_done, 1u);
    EXPECT_EQ(again.ran, 1u);
    EXPECT_EQ(again.failed, 1u);
}

TEST(Study, CommandLineRejectsBadInputBeforeAnyCaseRuns) {
    const fs::path dir = fresh_dir("bad");
    fs::create_directories(dir);
    nlohmann::json d = nlohmann::json::parse(slurp(k_tiny));
    d["base_case"] = std::string(SHEARLAB_DATA_DIR) + "/cases/calibrated.json";
    d["parameters"][1]["values"][1] = true;  // a boolean where a radius is expected
    std::ofstream(dir / "bad.json") << d.dump();
    const std::string cmd = std::string(SHEARLAB_BINARY) + " study " + (dir / "bad.json").string() + " --out " +
                            (dir / "out").string() + " --quiet 2> " + (dir / "err.txt").string();
    const int rc = std::system(cmd.c_str());
    EXPECT_NE(rc, 0);
    const std::string err = slurp(dir / "err.txt");
    EXPECT_NE(err.find("bad.json: /parameters/1/values/1"), std::string::npos) << err;
    EXPECT_FALSE(fs::exists(dir / "out" / "cases")) << "a case ran";
}

}  // namespace
}  // namespace shearlab
