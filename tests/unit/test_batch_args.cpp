// The batch options every batch command shares (study/app/args.hpp): what
// each option sets in the BatchExecution, that --shard and --slurm exclude
// each other, and the exit codes of run_batch_command (usage 2, run error 1).
#include <gtest/gtest.h>

#include <cstdlib>
#include <stdexcept>
#include <string>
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
    EXPECT_FALSE(ran);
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

}  // namespace
}  // namespace shearlab::app
