// shearlab explain LOOP.json --out DIR [--from CALIBRATION_DIR] [--jobs N]
//                  [--threads T] [--cache DIR | --no-cache] [--quiet]
// Exit codes: 0 decided (effect, none or unexplained); 1 bad input, or
// interrupted (finished runs are kept: the same command resumes); 2 usage.
#include <csignal>
#include <cstdio>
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
    "[--cache DIR | --no-cache] [--quiet]\n";

extern "C" void on_explain_signal(int sig) {
    request_study_stop();
    std::signal(sig, SIG_DFL);
}

}  // namespace

int cmd_explain(const std::vector<std::string>& args) {
    std::string file;
    ExplainOptions o;
    o.cache_dir = default_cache_dir();
    try {
        ArgReader r(args);
        while (r.next()) {
            if (r.is("--out")) o.out_dir = r.value();
            else if (r.is("--from")) o.from_dir = r.value();
            else if (r.is("--jobs")) o.jobs = static_cast<int>(r.integer(1, 4096));
            else if (r.is("--threads")) o.threads = static_cast<int>(r.integer(1, 4096));
            else if (r.is("--quiet")) o.quiet = true;
            else if (r.is("--cache")) o.cache_dir = r.value();
            else if (r.is("--no-cache")) o.cache_dir.clear();
            else if (file.empty()) file = r.positional();
            else throw std::invalid_argument("more than one loop file given ('" + file + "', '" + r.current() + "')");
        }
        if (file.empty()) throw std::invalid_argument("no loop file given");
        if (o.out_dir.empty()) throw std::invalid_argument("--out DIR is required");
    } catch (const std::exception& e) {
        std::cerr << "shearlab explain: " << e.what() << "\n" << k_usage;
        return 2;
    }
    try {
        const LoopDefinition l = load_loop(file);
        std::signal(SIGINT, on_explain_signal);
        std::signal(SIGTERM, on_explain_signal);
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
    } catch (const std::exception& e) {
        std::cerr << "shearlab explain: " << e.what() << "\n";
        return 1;
    }
}

}  // namespace shearlab::app
