// shearlab study STUDY.json --out DIR [--jobs N] [--threads T] [--shard K/N]
//                [--cache DIR | --no-cache] [--quiet] [--progress-every S]
// Exit codes: 0 every case of the share finished; 1 bad input, failed cases
// or interrupted (finished cases are kept); 2 usage error.
// shearlab study collect DIR [SHARD_DIR...] [--quiet]
#include <csignal>
#include <cstdio>
#include <iostream>
#include <stdexcept>

#include "study/app/args.hpp"
#include "study/app/commands.hpp"
#include "study/io/json_reader.hpp"
#include "study/protocol/study_runner.hpp"

namespace shearlab::app {

namespace {

const char* k_usage =
    "usage: shearlab study STUDY.json --out DIR [--jobs N] [--threads T] [--shard K/N] [--cache DIR | --no-cache] "
    "[--quiet] [--progress-every S]\n"
    "       shearlab study collect DIR [SHARD_DIR...] [--quiet]\n";

extern "C" void on_stop_signal(int sig) {
    request_study_stop();
    std::signal(sig, SIG_DFL);  // a second signal ends the process at once
}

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
    std::string study_file;
    StudyRunOptions o;
    o.cache_dir = default_cache_dir();
    try {
        ArgReader r(args);
        while (r.next()) {
            if (r.is("--out")) o.out_dir = r.value();
            else if (r.is("--jobs")) o.jobs = static_cast<int>(r.integer(1, 4096));
            else if (r.is("--threads")) o.threads = static_cast<int>(r.integer(1, 4096));
            else if (r.is("--shard")) {
                int k = 1, n = 1;
                parse_shard(r.value(), k, n);
                o.shard = k - 1;
                o.shards = n;
            } else if (r.is("--cache")) o.cache_dir = r.value();
            else if (r.is("--no-cache")) o.cache_dir.clear();
            else if (r.is("--quiet")) o.quiet = true;
            else if (r.is("--progress-every")) o.progress_interval_s = r.number_positive();
            else if (study_file.empty()) study_file = r.positional();
            else throw std::invalid_argument("more than one study file given ('" + study_file + "', '" + r.current() + "')");
        }
        if (study_file.empty()) throw std::invalid_argument("no study file given");
        if (o.out_dir.empty()) throw std::invalid_argument("--out DIR is required");
    } catch (const std::exception& e) {
        std::cerr << "shearlab study: " << e.what() << "\n" << k_usage;
        return 2;
    }
    try {
        const Study s = load_study(study_file);
        std::signal(SIGINT, on_stop_signal);
        std::signal(SIGTERM, on_stop_signal);
        const StudyRunReport r = run_study(s, o);
        std::printf("%zu of %zu case(s) in this run's share finished (%zu earlier, %zu now, %zu failed)%s -> %s\n",
                    r.already_done + r.ran - r.failed, r.selected, r.already_done, r.ran, r.failed,
                    r.interrupted ? "; interrupted" : "", o.out_dir.c_str());
        return r.failed || r.interrupted ? 1 : 0;
    } catch (const std::exception& e) {
        std::cerr << "shearlab study: " << e.what() << "\n";
        return 1;
    }
}

}  // namespace shearlab::app
