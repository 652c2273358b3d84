// The command-line reader every sub-command shares: options with values,
// numbers checked in full ("--threads 2x" is an error, not 2), and usage
// errors as std::invalid_argument with a message naming the option.
//
//     ArgReader r(args);
//     while (r.next()) {
//         if (r.is("--out")) out = r.value();
//         else if (r.is("--threads")) threads = r.integer(1);
//         else if (r.is("--quiet")) quiet = true;
//         else positional.push_back(r.positional());  // throws on an unknown option
//     }
//
// The reader remembers every option `is` was asked about: by the time the
// chain of `is` reaches positional() (or reject()) for an argument, that is
// every option the command takes, and an unknown option's message lists them.
// So take the positional argument before deciding it is one too many:
//
//         else if (const std::string& p = r.positional(); file.empty()) file = p;
//         else throw std::invalid_argument("more than one file given ...");
//
// The batch commands (study, calibrate, explain) share one shape, written
// once in run_batch_command(): a definition file, --out DIR, the batch options
// (batch_option()), SIGINT/SIGTERM asking the run to stop (finished cases are
// kept), usage errors with exit code 2 and run errors with exit code 1.
#pragma once

#include <algorithm>
#include <charconv>
#include <csignal>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <functional>
#include <iostream>
#include <memory>
#include <limits>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

#include "study/io/output_lock.hpp"
#include "study/protocol/batch_executor.hpp"

namespace shearlab::app {

class ArgReader {
public:
    explicit ArgReader(const std::vector<std::string>& args) : args_(args) {}

    // Moves to the next argument; false when there is none.
    bool next() { return ++i_ < args_.size(); }
    [[nodiscard]] const std::string& current() const { return args_[i_]; }
    [[nodiscard]] bool is(const char* option) const {
        bool seen = false;
        for (const std::string& o : options_) seen = seen || o == option;
        if (!seen) options_.emplace_back(option);
        return current() == option;
    }

    // The value following the current option.
    const std::string& value() {
        if (i_ + 1 >= args_.size()) throw std::invalid_argument("option " + current() + " needs a value");
        return args_[++i_];
    }
    std::int64_t integer(std::int64_t lo, std::int64_t hi = std::numeric_limits<std::int64_t>::max()) {
        const std::string opt = current();
        const std::string& v = value();
        std::int64_t x = 0;
        const auto [p, ec] = std::from_chars(v.data(), v.data() + v.size(), x);
        if (ec != std::errc() || p != v.data() + v.size() || x < lo || x > hi)
            throw std::invalid_argument("option " + opt + " expects an integer >= " + std::to_string(lo) +
                                        (hi < std::numeric_limits<std::int64_t>::max() ? " and <= " + std::to_string(hi)
                                                                                        : std::string()) +
                                        ", got '" + v + "'");
        return x;
    }
    double number_positive() {
        const std::string opt = current();
        const std::string& v = value();
        double x = 0.0;
        const auto [p, ec] = std::from_chars(v.data(), v.data() + v.size(), x);
        if (ec != std::errc() || p != v.data() + v.size() || !(x > 0.0) || x == std::numeric_limits<double>::infinity())
            throw std::invalid_argument("option " + opt + " expects a number > 0, got '" + v + "'");
        return x;
    }
    // The current argument as a positional one; an unknown option (an
    // argument starting with '-') is an error listing the options.
    const std::string& positional() const {
        if (!current().empty() && current()[0] == '-') reject();
        return current();
    }
    // The current argument is not one the command takes: "unknown option
    // '--x' (options: --out, ...)", or "unexpected argument 'x' (...)".
    [[noreturn]] void reject() const {
        std::string known;
        for (const std::string& o : options_) known += (known.empty() ? "" : ", ") + o;
        const bool option = !current().empty() && current()[0] == '-';
        throw std::invalid_argument((option ? "unknown option '" : "unexpected argument '") + current() +
                                    "' (options: " + known + ")");
    }

private:
    const std::vector<std::string>& args_;
    mutable std::vector<std::string> options_;  // every option asked about by `is`, in order
    std::size_t i_ = static_cast<std::size_t>(-1);
};

// --help or -h among a command's arguments: its usage on stdout, exit 0.
inline bool wants_help(const std::vector<std::string>& args) {
    return std::any_of(args.begin(), args.end(), [](const std::string& a) { return a == "--help" || a == "-h"; });
}

// "K/N" of --shard (1 <= K <= N) into k = K and n = N; std::invalid_argument
// naming the option and the value otherwise.
inline void parse_shard(const std::string& s, int& k, int& n) {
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

// The batch options every batch command takes, into `e`; true when the
// current argument was one of them:
//   --jobs N --threads T --cache DIR --no-cache --quiet --progress-every S
//   --shard K/N --shard-wait S       this process is share K of N
//   --slurm N                        every batch as a Slurm job array of N tasks
// With --slurm, sbatch options from $SHEARLAB_SBATCH_ARGS (split on spaces:
// "--time=02:00:00 --mem-per-cpu=2G -p short") and the tasks' binary from
// $SHEARLAB (default: this executable).
inline bool batch_option(ArgReader& r, BatchExecution& e) {
    if (r.is("--jobs")) e.jobs = static_cast<int>(r.integer(1, 4096));
    else if (r.is("--threads")) e.threads = static_cast<int>(r.integer(1, 4096));
    else if (r.is("--cache")) e.cache_dir = r.value();
    else if (r.is("--no-cache")) e.cache_dir.clear();
    else if (r.is("--quiet")) e.quiet = true;
    else if (r.is("--progress-every")) e.progress_interval_s = r.number_positive();
    else if (r.is("--shard")) {
        if (e.mode == BatchMode::slurm) throw std::invalid_argument("--shard and --slurm exclude each other");
        int k = 1, n = 1;
        parse_shard(r.value(), k, n);
        e.shard = k - 1;
        e.shards = n;
        e.mode = n > 1 ? BatchMode::shard : BatchMode::local;
    } else if (r.is("--shard-wait")) e.wait_s = static_cast<double>(r.integer(1, 1'000'000'000));
    else if (r.is("--slurm")) {
        if (e.shards > 1) throw std::invalid_argument("--shard and --slurm exclude each other");
        e.mode = BatchMode::slurm;
        e.slurm.array = static_cast<int>(r.integer(1, 100000));
        if (const char* a = std::getenv("SHEARLAB_SBATCH_ARGS")) {
            std::istringstream in(a);
            std::string w;
            while (in >> w) e.slurm.sbatch_args.push_back(w);
        }
    } else return false;
    return true;
}

extern "C" inline void on_batch_stop_signal(int sig) {
    request_study_stop();
    std::signal(sig, SIG_DFL);  // a second signal ends the process at once
}

// A batch command: `name` for messages, `usage`, the kind of definition file
// (`what`: "study", "calibration", "loop"); `own(r)` takes the command's own
// options (true when it did). The file is required unless file_optional.
// Parses (usage error: message and usage on stderr, 2), installs the stop
// signals, then returns body()'s exit code (an exception: its message, 1).
struct BatchCommand {
    std::string file, out_dir;
    BatchExecution run;
    bool share = false;  // --shard K/N was given (also 1/1: an array of one task)
    bool wait_given = false;  // --shard-wait was given
};

inline int run_batch_command(const char* name, const char* usage, const char* what,
                             const std::vector<std::string>& args, BatchCommand& c,
                             const std::function<bool(ArgReader&)>& own, const std::function<int()>& body,
                             bool file_optional = false) {
    if (wants_help(args)) {
        std::cout << usage;
        return 0;
    }
    try {
        ArgReader r(args);
        while (r.next()) {
            if (r.is("--shard")) c.share = true;
            if (r.is("--shard-wait")) c.wait_given = true;
            if (r.is("--out")) c.out_dir = r.value();
            else if (batch_option(r, c.run) || (own && own(r))) continue;
            else if (const std::string& f = r.positional(); c.file.empty()) c.file = f;
            else
                throw std::invalid_argument(std::string("more than one ") + what + " file given ('" + c.file + "', '" +
                                            f + "')");
        }
        if (c.file.empty() && !file_optional) throw std::invalid_argument(std::string("no ") + what + " file given");
        if (c.out_dir.empty()) throw std::invalid_argument("--out DIR is required");
        if (c.wait_given && !c.share && c.run.mode != BatchMode::slurm)
            throw std::invalid_argument("--shard-wait bounds the wait of a share (--shard K/N) or of a Slurm array "
                                        "(--slurm N): give one of them, or leave --shard-wait out");
        if (!c.run.cache_dir.empty() && std::filesystem::exists(c.run.cache_dir) &&
            !std::filesystem::is_directory(c.run.cache_dir))
            throw std::invalid_argument("--cache expects a directory, got '" + c.run.cache_dir +
                                        "', which is a file");
    } catch (const std::exception& e) {
        std::cerr << name << ": " << e.what() << "\n" << usage;
        return 2;
    }
    try {
        std::signal(SIGINT, on_batch_stop_signal);
        std::signal(SIGTERM, on_batch_stop_signal);
        return body();
    } catch (const std::exception& e) {
        std::cerr << name << ": " << e.what() << "\n";
        return 1;
    }
}

// The lock of the output directory for a batch command (study/io/output_lock.hpp):
// a sole writer unless the run is a share (--shard K/N, role "share-K-of-N")
// or the driver of a Slurm array ("driver"), whose tasks are shares of the
// same directory. Throws std::runtime_error when another run holds it.
inline std::unique_ptr<OutputLock> lock_batch_output(const BatchCommand& c) {
    if (c.run.mode == BatchMode::slurm) return std::make_unique<OutputLock>(c.out_dir, "driver");
    if (c.share)
        return std::make_unique<OutputLock>(c.out_dir, "share-" + std::to_string(c.run.shard + 1) + "-of-" +
                                                           std::to_string(c.run.shards));
    return std::make_unique<OutputLock>(c.out_dir);
}

}  // namespace shearlab::app
