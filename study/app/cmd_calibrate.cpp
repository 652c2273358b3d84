// shearlab calibrate CALIBRATION.json --out DIR [--jobs N] [--threads T]
//                    [--shard K/N] [--cache DIR | --no-cache] [--quiet]
// With --shard, the N shares (a job array on one shared file system) run the
// same calibration in the same DIR, each its share of every batch's runs,
// waiting at most --shard-wait seconds (default 6 h) for the others' runs.
// Exit codes: 0 calibrated; 1 bad input, or interrupted (finished runs are
// kept: the same command resumes); 2 usage error.
#include <csignal>
#include <cstdio>
#include <iostream>
#include <stdexcept>

#include "study/app/args.hpp"
#include "study/app/commands.hpp"
#include "study/calibration/dem_calibration.hpp"
#include "study/io/calibration_definition.hpp"
#include "study/protocol/study_runner.hpp"

namespace shearlab::app {

namespace {

const char* k_usage =
    "usage: shearlab calibrate CALIBRATION.json --out DIR [--jobs N] [--threads T] [--shard K/N [--shard-wait S]] "
    "[--cache DIR | --no-cache] [--quiet]\n";

extern "C" void on_calibration_signal(int sig) {
    request_study_stop();
    std::signal(sig, SIG_DFL);
}

}  // namespace

int cmd_calibrate(const std::vector<std::string>& args) {
    std::string file;
    DemCalibrationOptions o;
    o.cache_dir = default_cache_dir();
    try {
        ArgReader r(args);
        while (r.next()) {
            if (r.is("--out")) o.out_dir = r.value();
            else if (r.is("--jobs")) o.jobs = static_cast<int>(r.integer(1, 4096));
            else if (r.is("--threads")) o.threads = static_cast<int>(r.integer(1, 4096));
            else if (r.is("--quiet")) o.quiet = true;
            else if (r.is("--shard")) {
                int k = 1, n = 1;
                parse_shard(r.value(), k, n);
                o.shard = k - 1;
                o.shards = n;
            } else if (r.is("--shard-wait")) {
                o.shard_wait_s = static_cast<double>(r.integer(1, 1'000'000'000));
            }
            else if (r.is("--cache")) o.cache_dir = r.value();
            else if (r.is("--no-cache")) o.cache_dir.clear();
            else if (file.empty()) file = r.positional();
            else throw std::invalid_argument("more than one calibration file given ('" + file + "', '" + r.current() + "')");
        }
        if (file.empty()) throw std::invalid_argument("no calibration file given");
        if (o.out_dir.empty()) throw std::invalid_argument("--out DIR is required");
    } catch (const std::exception& e) {
        std::cerr << "shearlab calibrate: " << e.what() << "\n" << k_usage;
        return 2;
    }
    try {
        const CalibrationDefinition d = load_calibration(file);
        std::signal(SIGINT, on_calibration_signal);
        std::signal(SIGTERM, on_calibration_signal);
        const DemCalibrationReport rep = run_dem_calibration(d, o);
        if (rep.interrupted) {
            std::cerr << "shearlab calibrate: interrupted; finished runs are kept in " << o.out_dir
                      << "/runs: the same command resumes\n";
            return 1;
        }
        const CalibrationResult& cr = rep.result;
        for (const ParameterEstimate& p : cr.parameters)
            std::printf("%s = %.6g (90 %%: %.6g .. %.6g)%s\n", p.name.c_str(), p.value, p.lower, p.upper,
                        p.unit.identified ? "" : "  not identified by the data");
        std::printf("%zu points, %zu failed, %.1f s -> %s/calibration.json\n", cr.points_used, cr.failed,
                    rep.wall_time_s, o.out_dir.c_str());
        return 0;
    } catch (const std::exception& e) {
        std::cerr << "shearlab calibrate: " << e.what() << "\n";
        return 1;
    }
}

}  // namespace shearlab::app
