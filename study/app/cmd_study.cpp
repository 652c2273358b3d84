// shearlab study [STUDY.json] --out DIR [--jobs N] [--threads T]
//                [--shard K/N | --slurm N] [--cache DIR | --no-cache] [--quiet]
//                [--progress-every S]
// Without STUDY.json: the study of DIR/study.json (resume; the tasks of a
// Slurm array run this way). --slurm N: the cases as a job array of N tasks,
// waited for (study/protocol/batch_executor.hpp).
// Exit codes: 0 every case of the share finished; 1 bad input, failed cases
// or interrupted (finished cases are kept); 2 usage error.
// shearlab study collect DIR [SHARD_DIR...] [--quiet]
#include <cstdio>
#include <iostream>
#include <stdexcept>

#include "study/app/args.hpp"
#include "study/app/commands.hpp"
#include "study/io/json_reader.hpp"
#include "study/protocol/batch_executor.hpp"
#include "study/protocol/study_runner.hpp"

namespace shearlab::app {

namespace {

const char* k_usage =
    "usage: shearlab study [STUDY.json] --out DIR [--jobs N] [--threads T] [--shard K/N | --slurm N] "
    "[--cache DIR | --no-cache] [--quiet] [--progress-every S]\n"
    "       shearlab study collect DIR [SHARD_DIR...] [--quiet]\n";

int cmd_collect(const std::vector<std::string>& args) {
    std::vector<std::string> dirs;
    bool quiet = false;
    try {
        ArgReader r(args);
        while (r.next()) {
            if (r.is("--quiet")) quiet = true;
            else dirs.push_back(r.positional());
        }
    } catch (const std::invalid_argument& e) {
        std::cerr << "shearlab study collect: " << e.what() << "\n" << k_usage;
        return 2;
    }
    if (dirs.empty()) {
        std::cerr << "shearlab study collect: no output directory given\n" << k_usage;
        return 2;
    }
    try {
        const CollectReport r = collect_study(dirs.front(), {dirs.begin() + 1, dirs.end()}, quiet);
        std::printf("%zu case(s) finished, %zu failed, %zu missing -> %s\n", r.ok, r.failed, r.missing,
                    dirs.front().c_str());
        for (const std::string& id : r.missing_ids) std::printf("missing: %s\n", id.c_str());
        return r.missing || r.failed ? 1 : 0;
    } catch (const std::exception& e) {
        std::cerr << "shearlab study collect: " << e.what() << "\n";
        return 1;
    }
}

}  // namespace

int cmd_study(const std::vector<std::string>& args) {
    if (!args.empty() && args[0] == "collect") return cmd_collect({args.begin() + 1, args.end()});
    BatchCommand c;
    c.run.cache_dir = default_cache_dir();
    return run_batch_command(
        "shearlab study", k_usage, "study", args, c, nullptr,
        [&] {
            // without a study file: the study DIR/study.json holds (resume, or a task of a Slurm array)
            const Study s = c.file.empty() ? load_study_dir(c.out_dir) : load_study(c.file);
            const auto lock = lock_batch_output(c);  // one writer per output directory (a batch's shares together)
            const BatchReport b = run_batch(s, c.out_dir, c.run);
            const StudyRunReport& r = b.run;
            if (c.run.mode == BatchMode::slurm) {
                std::printf("%zu of %zu case(s) have a result (%zu failed), %zu Slurm job(s) submitted%s -> %s\n",
                            b.complete ? r.total : r.total - cases_without_record(s, c.out_dir).size(), r.total,
                            r.failed, b.submissions, b.interrupted ? "; stopped waiting" : "", c.out_dir.c_str());
                return r.failed || !b.complete ? 1 : 0;
            }
            std::printf("%zu of %zu case(s) in this run's share finished (%zu earlier, %zu now, %zu failed)%s -> %s\n",
                        r.already_done + r.ran - r.failed, r.selected, r.already_done, r.ran, r.failed,
                        r.interrupted ? "; interrupted" : "", c.out_dir.c_str());
            return r.failed || r.interrupted ? 1 : 0;
        },
        true);
}

}  // namespace shearlab::app
