// shearlab explain LOOP.json --out DIR [--from CALIBRATION_DIR] [--jobs N]
//                  [--threads T] [--shard K/N [--shard-wait S] | --slurm N]
//                  [--cache DIR | --no-cache] [--quiet]
// Exit codes: 0 decided (effect, none or unexplained); 1 bad input, or
// interrupted (finished runs are kept: the same command resumes); 2 usage.
#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <stdexcept>

#include "study/app/args.hpp"
#include "study/app/commands.hpp"
#include "study/calibration/explain.hpp"
#include "study/protocol/study_runner.hpp"

namespace shearlab::app {

namespace {

const char* k_usage =
    "usage: shearlab explain LOOP.json --out DIR [--from CALIBRATION_DIR] [--jobs N] [--threads T] "
    "[--shard K/N [--shard-wait S] | --slurm N] [--cache DIR | --no-cache] [--quiet]\n";

}  // namespace

int cmd_explain(const std::vector<std::string>& args) {
    BatchCommand c;
    c.run.cache_dir = default_cache_dir();
    std::string from_dir;
    const auto own = [&](ArgReader& r) {
        if (!r.is("--from")) return false;
        from_dir = r.value();
        return true;
    };
    return run_batch_command("shearlab explain", k_usage, "loop", args, c, own, [&] {
        const LoopDefinition l = load_loop(c.file);
        if (!from_dir.empty()) {
            // --from only reads: checked before anything is made, --out outside it
            namespace fs = std::filesystem;
            if (!fs::is_regular_file(fs::path(from_dir) / "calibration.json"))
                throw std::runtime_error(from_dir + ": not a finished calibration (no calibration.json); run "
                                                    "shearlab calibrate, or name another --from");
            const fs::path from = fs::weakly_canonical(from_dir), out = fs::weakly_canonical(c.out_dir);
            const auto [f_end, o_at] = std::mismatch(from.begin(), from.end(), out.begin(), out.end());
            if (f_end == from.end())
                throw std::runtime_error("--out " + c.out_dir + " is " + (o_at == out.end() ? "" : "inside ") +
                                         "the calibration named by --from " + from_dir +
                                         ", which a replay only reads: choose an --out outside it");
        }
        const auto lock = lock_batch_output(c);  // one writer per output directory (a batch's shares together)
        ExplainOptions o;
        o.out_dir = c.out_dir;
        o.from_dir = from_dir;
        o.run = c.run;
        const ExplainReport rep = run_explain(l, o);
        if (rep.interrupted) {
            std::cerr << "shearlab explain: interrupted; finished runs are kept in " << o.out_dir
                      << ": the same command resumes\n";
            return 1;
        }
        const SelectionReport& s = rep.selection;
        std::printf("decision: %s%s; pooled NRMSE %.4g %% -> %.4g %%; %zu DEM runs for the refits; %.1f s -> "
                    "%s/report.json\n",
                    s.decision.c_str(), s.effect ? (" (" + *s.effect + ")").c_str() : "", 100.0 * s.error_before.nrmse,
                    100.0 * s.error_after.nrmse, rep.dem_runs, rep.wall_time_s, o.out_dir.c_str());
        return 0;
    });
}

}  // namespace shearlab::app
