// The batch options every batch command shares (study/app/args.hpp): what
// each option sets in the BatchExecution, that --shard and --slurm exclude
// each other, and the exit codes of run_batch_command (usage 2, run error 1).
#include <gtest/gtest.h>

#include <sys/wait.h>
#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include "study/app/args.hpp"

namespace shearlab::app {
namespace {

BatchExecution parse(const std::vector<std::string>& args) {
    BatchExecution e;
    ArgReader r(args);
    while (r.next())
        if (!batch_option(r, e)) throw std::invalid_argument("not a batch option: " + r.current());
    return e;
}

TEST(BatchArgs, EachOptionSetsItsField) {
    const BatchExecution e = parse({"--jobs", "3", "--threads", "2", "--cache", "/c", "--quiet", "--progress-every",
                                    "0.5", "--shard-wait", "7"});
    EXPECT_EQ(e.mode, BatchMode::local);
    EXPECT_EQ(e.jobs, 3);
    EXPECT_EQ(e.threads, 2);
    EXPECT_EQ(e.cache_dir, "/c");
    EXPECT_TRUE(e.quiet);
    EXPECT_EQ(e.progress_interval_s, 0.5);
    EXPECT_EQ(e.wait_s, 7.0);
    EXPECT_TRUE(parse({"--cache", "/c", "--no-cache"}).cache_dir.empty());
}

TEST(BatchArgs, ShardAndSlurmChooseTheMode) {
    const BatchExecution s = parse({"--shard", "2/3"});
    EXPECT_EQ(s.mode, BatchMode::shard);
    EXPECT_EQ(s.shard, 1);
    EXPECT_EQ(s.shards, 3);
    EXPECT_EQ(parse({"--shard", "1/1"}).mode, BatchMode::local);  // one share is the whole batch

    ::setenv("SHEARLAB_SBATCH_ARGS", " --time=01:00:00   -p short ", 1);
    const BatchExecution l = parse({"--slurm", "16"});
    ::unsetenv("SHEARLAB_SBATCH_ARGS");
    EXPECT_EQ(l.mode, BatchMode::slurm);
    EXPECT_EQ(l.slurm.array, 16);
    EXPECT_EQ(l.slurm.sbatch_args, (std::vector<std::string>{"--time=01:00:00", "-p", "short"}));

    EXPECT_THROW(parse({"--slurm", "2", "--shard", "1/2"}), std::invalid_argument);
    EXPECT_THROW(parse({"--shard", "1/2", "--slurm", "2"}), std::invalid_argument);
    EXPECT_THROW(parse({"--slurm", "0"}), std::invalid_argument);
    EXPECT_THROW(parse({"--slurm", "2x"}), std::invalid_argument);
}

TEST(BatchArgs, CommandExitCodes) {
    const auto body_ok = [] { return 0; };
    BatchCommand c;
    // usage errors: 2, and the body never runs
    bool ran = false;
    const auto body = [&] {
        ran = true;
        return 0;
    };
    EXPECT_EQ(run_batch_command("t", "usage\n", "study", {"f.json"}, c, nullptr, body), 2);  // no --out
    BatchCommand c2;
    EXPECT_EQ(run_batch_command("t", "usage\n", "study", {"--out", "d"}, c2, nullptr, body), 2);  // no file
    BatchCommand c3;
    EXPECT_EQ(run_batch_command("t", "usage\n", "study", {"a.json", "b.json", "--out", "d"}, c3, nullptr, body), 2);
    BatchCommand c4;
    EXPECT_EQ(run_batch_command("t", "usage\n", "study", {"a.json", "--out", "d", "--bogus"}, c4, nullptr, body), 2);
    // --shard-wait with nothing to wait for; --cache naming a file
    BatchCommand c4w;
    EXPECT_EQ(run_batch_command("t", "usage\n", "study", {"a.json", "--out", "d", "--shard-wait", "5"}, c4w, nullptr,
                                body),
              2);
    const std::string file = (std::filesystem::temp_directory_path() / "shearlab_cache_is_a_file").string();
    std::ofstream(file) << "x";
    BatchCommand c4c;
    EXPECT_EQ(run_batch_command("t", "usage\n", "study", {"a.json", "--out", "d", "--cache", file}, c4c, nullptr, body),
              2);
    std::filesystem::remove(file);
    EXPECT_FALSE(ran);
    BatchCommand c4s;
    EXPECT_EQ(run_batch_command("t", "usage\n", "study", {"a.json", "--out", "d", "--shard", "1/2", "--shard-wait", "5"},
                                c4s, nullptr, body_ok),
              0);
    // a file optional, an own option, a run error: 1
    BatchCommand c5;
    std::string from;
    const auto own = [&](ArgReader& r) {
        if (!r.is("--from")) return false;
        from = r.value();
        return true;
    };
    EXPECT_EQ(run_batch_command("t", "usage\n", "study", {"--out", "d", "--from", "x", "--jobs", "2"}, c5, own,
                                body_ok, true),
              0);
    EXPECT_EQ(from, "x");
    EXPECT_EQ(c5.out_dir, "d");
    EXPECT_EQ(c5.run.jobs, 2);
    BatchCommand c6;
    EXPECT_EQ(run_batch_command("t", "usage\n", "study", {"a.json", "--out", "d"}, c6, nullptr,
                                []() -> int { throw std::runtime_error("bad input"); }),
              1);
    std::signal(SIGINT, SIG_DFL);
    std::signal(SIGTERM, SIG_DFL);
}

// An argument starting with "-" that no option matches is an unknown option,
// listing the options the command asked about, also after the file (it was
// taken for a second file).
TEST(BatchArgs, UnknownOptionListsTheOptions) {
    const std::vector<std::string> args = {"a.json", "--out", "d", "--frobnicate"};
    ArgReader r(args);
    std::string file, out;
    try {
        while (r.next()) {
            if (r.is("--out")) out = r.value();
            else if (r.is("--quiet")) continue;
            else if (const std::string& f = r.positional(); file.empty()) file = f;
            else throw std::invalid_argument("more than one file");
        }
        ADD_FAILURE() << "accepted";
    } catch (const std::invalid_argument& e) {
        EXPECT_EQ(std::string(e.what()), "unknown option '--frobnicate' (options: --out, --quiet)");
    }
    BatchCommand c;
    testing::internal::CaptureStderr();
    EXPECT_EQ(run_batch_command("t", "usage\n", "study", args, c, nullptr, [] { return 0; }), 2);
    const std::string err = testing::internal::GetCapturedStderr();
    EXPECT_NE(err.find("t: unknown option '--frobnicate' (options: --shard, --shard-wait, --out, --jobs, --threads, "
                       "--cache, --no-cache, --quiet, --progress-every, --slurm)"),
              std::string::npos)
        << err;
}

// Runs `line` in a shell; its standard output into `out`; the wait status.
int shell(const std::string& line, std::string& out) {
    FILE* p = ::popen(line.c_str(), "r");
    if (p == nullptr) return -1;
    char buf[512];
    while (std::fgets(buf, sizeof buf, p)) out += buf;
    return ::pclose(p);
}

// Every command of the program: exit 2 and the unknown option named with the
// command's options (shear, run, study, calibrate, explain after a file;
// bench and verify, which take none).
TEST(BatchArgs, EveryCommandReportsAnUnknownOption) {
    const std::string bin = SHEARLAB_BINARY;
    const std::string data = SHEARLAB_DATA_DIR;
    for (const auto& [cmd, option] : std::vector<std::pair<std::string, std::string>>{
             {"shear " + data + "/cases/calibrated.json --out /nonexistent/x", "--set"},
             {"run " + data + "/scenes/two_sphere_impact.json --out /nonexistent/x", "--threads"},
             {"study " + data + "/studies/tiny.json --out /nonexistent/x", "--jobs"},
             {"calibrate " + data + "/calibrations/enschede_loose.json --out /nonexistent/x", "--jobs"},
             {"explain " + data + "/calibrations/enschede_loose_loop.json --out /nonexistent/x", "--from"},
             {"study collect /nonexistent/x", "--quiet"},
             {"bench", "--packing"},
             {"verify", "--case"}}) {
        std::string out;
        const int rc = shell("timeout 20 " + bin + " " + cmd + " --frobnicate 2>&1", out);
        EXPECT_TRUE(WIFEXITED(rc) && WEXITSTATUS(rc) == 2) << cmd << ": " << rc << "\n" << out;
        EXPECT_NE(out.find("unknown option '--frobnicate' (options: "), std::string::npos) << cmd << ": " << out;
        EXPECT_NE(out.find(option), std::string::npos) << cmd << ": " << out;
        EXPECT_EQ(out.find("more than one"), std::string::npos) << cmd << ": " << out;
    }
}

// explain --from only reads: an --out inside the calibration, or a --from that
// is not a finished calibration, is refused before anything is made.
TEST(BatchArgs, ExplainFromOnlyReadsAndMakesNothingWhenRefused) {
    const std::string bin = SHEARLAB_BINARY;
    const std::string data = SHEARLAB_DATA_DIR;
    if (!std::filesystem::exists(data + "/../../shared/research/measured"))
        GTEST_SKIP() << "the measured curves (../shared/research/measured) are absent: the loop file cannot be read";
    namespace fs = std::filesystem;
    const fs::path tmp = fs::temp_directory_path() / ("shearlab_from_" + std::to_string(::getpid()));
    fs::create_directories(tmp / "cal");
    fs::create_directories(tmp / "empty");
    std::ofstream(tmp / "cal" / "calibration.json") << "{}\n";
    const std::string loop = data + "/calibrations/enschede_loose_loop.json";
    std::string out;
    int rc = shell(bin + " explain " + loop + " --out " + (tmp / "cal" / "x").string() + " --from " +
                       (tmp / "cal").string() + " --quiet 2>&1",
                   out);
    EXPECT_TRUE(WIFEXITED(rc) && WEXITSTATUS(rc) == 1) << out;
    EXPECT_NE(out.find("is inside the calibration named by --from"), std::string::npos) << out;
    EXPECT_FALSE(fs::exists(tmp / "cal" / "x"));
    rc = shell(bin + " explain " + loop + " --out " + (tmp / "out2").string() + " --from " + (tmp / "empty").string() +
                   " --quiet 2>&1",
               out);
    EXPECT_TRUE(WIFEXITED(rc) && WEXITSTATUS(rc) == 1) << out;
    EXPECT_NE(out.find("not a finished calibration (no calibration.json)"), std::string::npos) << out;
    EXPECT_FALSE(fs::exists(tmp / "out2"));
    std::error_code ec;
    fs::remove_all(tmp, ec);
}

// --help (or -h) after any command: its usage on stdout, exit 0, nothing run.
TEST(BatchArgs, EveryCommandPrintsItsUsageOnHelp) {
    const std::string bin = SHEARLAB_BINARY;
    for (const std::string cmd : {"shear", "run", "study", "calibrate", "explain", "bench", "verify"}) {
        for (const char* flag : {"--help", "-h"}) {
            std::string out;
            const int rc = shell("timeout 20 " + bin + " " + cmd + " " + flag + " 2>/dev/null", out);
            EXPECT_TRUE(WIFEXITED(rc) && WEXITSTATUS(rc) == 0) << cmd << " " << flag << ": " << rc << "\n" << out;
            EXPECT_EQ(out.rfind("usage: shearlab " + cmd, 0), 0u) << cmd << " " << flag << ": " << out;
        }
    }
}

}  // namespace
}  // namespace shearlab::app
