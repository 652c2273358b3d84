// shearlab calibrate CALIBRATION.json --out DIR [--jobs N] [--threads T]
//                    [--shard K/N [--shard-wait S] | --slurm N]
//                    [--cache DIR | --no-cache] [--quiet]
// With --shard, the N shares (a job array on one shared file system) run the
// same calibration in the same DIR, each its share of every batch's runs,
// waiting at most --shard-wait seconds (default 6 h) for the others' runs.
// With --slurm N, this process is the only driver: every batch goes out as a
// job array of N tasks and the driver waits for it (--shard-wait bounds the
// wait too).
// Exit codes: 0 calibrated; 1 bad input, or interrupted (finished runs are
// kept: the same command resumes); 2 usage error.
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
    "usage: shearlab calibrate CALIBRATION.json --out DIR [--jobs N] [--threads T] "
    "[--shard K/N [--shard-wait S] | --slurm N] [--cache DIR | --no-cache] [--quiet]\n";

}  // namespace

int cmd_calibrate(const std::vector<std::string>& args) {
    BatchCommand c;
    c.run.cache_dir = default_cache_dir();
    return run_batch_command("shearlab calibrate", k_usage, "calibration", args, c, nullptr, [&] {
        const CalibrationDefinition d = load_calibration(c.file);
        // what the readers noticed in a measured file (a header value not entered, ...)
        for (const CalibrationTestSpec& t : d.tests) {
            for (const std::string& n : t.measured.notes) std::cerr << "shearlab calibrate: test " << t.name << ": " << n << "\n";
            if (!c.run.quiet)
                for (const PreparationStep& st : t.measured.preparation)
                    std::cerr << "shearlab calibrate: test " << t.name << ": " << st.name << ": " << st.detail << "\n";
        }
        const auto lock = lock_batch_output(c);  // one writer per output directory (a batch's shares together)
        DemCalibrationOptions o;
        o.out_dir = c.out_dir;
        o.run = c.run;
        const DemCalibrationReport rep = run_dem_calibration(d, o);
        if (rep.interrupted) {
            std::cerr << "shearlab calibrate: interrupted; finished runs are kept in " << o.out_dir
                      << "/runs: the same command resumes\n";
            return 1;
        }
        const CalibrationResult& cr = rep.result;
        for (std::size_t i = 0; i < cr.parameters.size(); ++i) {
            const ParameterEstimate& p = cr.parameters[i];
            const char* bound = estimate_at_bound(p.value, d.parameters[i].lower, d.parameters[i].upper);
            std::printf("%s = %.6g (90 %%: %.6g .. %.6g)%s%s%s%s\n", p.name.c_str(), p.value, p.lower, p.upper,
                        p.unit.identified ? "" : "  not identified by the data",
                        bound ? "  estimate at the " : "", bound ? bound : "", bound ? " bound of the search" : "");
        }
        std::printf("%zu points, %zu failed, %.1f s -> %s/calibration.json\n", cr.points_used, cr.failed,
                    rep.wall_time_s, o.out_dir.c_str());
        return 0;
    });
}

}  // namespace shearlab::app
