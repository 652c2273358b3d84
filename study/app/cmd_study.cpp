// shearlab study STUDY.json --out DIR [--jobs N] [--threads T] [--shard K/N]
//                [--cache DIR | --no-cache] [--quiet]
// shearlab study collect DIR [SHARD_DIR...] [--quiet]
#include <csignal>
#include <cstdio>
#include <iostream>
#include <stdexcept>

#include "study/app/commands.hpp"
#include "study/spec_util.hpp"
#include "study/study_runner.hpp"

namespace shearlab::app {

namespace {

const char* k_usage =
    "usage: shearlab study STUDY.json --out DIR [--jobs N] [--threads T] [--shard K/N] [--cache DIR | --no-cache] "
    "[--quiet]\n"
    "       shearlab study collect DIR [SHARD_DIR...] [--quiet]\n";

extern "C" void on_stop_signal(int sig) {
    request_study_stop();
    std::signal(sig, SIG_DFL);  // a second signal ends the process at once
}

void parse_shard(const std::string& s, int& k, int& n) {
    const auto slash = s.find('/');
    try {
        if (slash == std::string::npos) throw std::invalid_argument("");
        std::size_t a = 0, b = 0;
        k = std::stoi(s.substr(0, slash), &a);
        n = std::stoi(s.substr(slash + 1), &b);
        if (a != slash || b != s.size() - slash - 1) throw std::invalid_argument("");
    } catch (const std::exception&) {
        throw std::invalid_argument("--shard expects K/N with integers 1 <= K <= N, got '" + s + "'");
    }
    if (n < 1 || k < 1 || k > n)
        throw std::invalid_argument("--shard expects K/N with 1 <= K <= N, got '" + s + "'");
}

int cmd_collect(const std::vector<std::string>& args) {
    std::vector<std::string> dirs;
    bool quiet = false;
    for (const std::string& a : args) {
        if (a == "--quiet") quiet = true;
        else if (!a.empty() && a[0] == '-') {
            std::cerr << "shearlab study collect: unknown option '" << a << "'\n" << k_usage;
            return 2;
        } else dirs.push_back(a);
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
        for (std::size_t i = 0; i < args.size(); ++i) {
            const std::string& a = args[i];
            auto value = [&]() -> const std::string& {
                if (i + 1 >= args.size()) throw std::invalid_argument("option " + a + " needs a value");
                return args[++i];
            };
            if (a == "--out") o.out_dir = value();
            else if (a == "--jobs") o.jobs = std::stoi(value());
            else if (a == "--threads") o.threads = std::stoi(value());
            else if (a == "--shard") {
                int k = 1, n = 1;
                parse_shard(value(), k, n);
                o.shard = k - 1;
                o.shards = n;
            } else if (a == "--cache") o.cache_dir = value();
            else if (a == "--no-cache") o.cache_dir.clear();
            else if (a == "--quiet") o.quiet = true;
            else if (a == "--progress-every") o.progress_interval_s = std::stod(value());
            else if (!a.empty() && a[0] == '-') throw std::invalid_argument("unknown option '" + a + "'");
            else if (study_file.empty()) study_file = a;
            else throw std::invalid_argument("more than one study file given ('" + study_file + "', '" + a + "')");
        }
        if (study_file.empty()) throw std::invalid_argument("no study file given");
        if (o.out_dir.empty()) throw std::invalid_argument("--out DIR is required");
        if (o.jobs < 1) throw std::invalid_argument("--jobs must be >= 1");
        if (o.threads < 1) throw std::invalid_argument("--threads must be >= 1");
        if (!(o.progress_interval_s > 0.0)) throw std::invalid_argument("--progress-every must be > 0 (s)");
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
