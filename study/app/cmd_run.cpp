// shearlab run SCENE.json --out DIR [--threads T] [--quiet]
// Exit codes: 0 success; 1 bad scene (message "FILE: /json/path: expected ..., got ...")
// or a failed run; 2 usage error.
#include <iostream>
#include <stdexcept>
#include <string>

#include "core/exec/parallel.hpp"
#include "study/app/args.hpp"
#include "study/app/commands.hpp"
#include "study/io/output_lock.hpp"
#include "study/io/scene.hpp"
#include "study/protocol/scene_runner.hpp"

namespace shearlab::app {

namespace {
void usage(std::ostream& os) {
    os << "usage: shearlab run SCENE.json --out DIR [--threads T] [--quiet]\n"
          "  SCENE.json   scene file (see data/scenes/README.md)\n"
          "  --out DIR    output directory (created): run.log, run.json, time_series.csv,\n"
          "               particles_final.vtk/.csv, snapshots/\n"
          "  --threads T  OpenMP threads (default: OMP_NUM_THREADS or all cores)\n"
          "  --quiet      no progress on stderr\n";
}
}  // namespace

int cmd_run(const std::vector<std::string>& args) {
    std::string scene_path, out_dir;
    int threads = 0;
    bool quiet = false;
    try {
        ArgReader r(args);
        while (r.next()) {
            if (r.is("-h") || r.is("--help")) {
                usage(std::cout);
                return 0;
            }
            if (r.is("--out")) out_dir = r.value();
            else if (r.is("--threads")) threads = static_cast<int>(r.integer(1, 4096));
            else if (r.is("--quiet")) quiet = true;
            else if (const std::string& f = r.positional(); scene_path.empty()) scene_path = f;
            else throw std::invalid_argument("more than one scene file given ('" + scene_path + "', '" + f + "')");
        }
        if (scene_path.empty() || out_dir.empty()) throw std::invalid_argument("needs a scene file and --out DIR");
    } catch (const std::invalid_argument& e) {
        std::cerr << "shearlab run: " << e.what() << "\n";
        usage(std::cerr);
        return 2;
    }
    try {
        if (threads > 0) set_thread_count(threads);
        Scene scene = load_scene(scene_path);
        const OutputLock lock(out_dir);  // one run per output directory at a time
        RunOptions o;
        o.out_dir = out_dir;
        o.progress = quiet ? nullptr : &std::cerr;
        const RunSummary s = run_scene(scene, o);
        if (!quiet) std::cerr << "shearlab run: outputs in " << out_dir << "\n";
        (void)s;
        return 0;
    } catch (const SpecError& e) {
        std::cerr << "shearlab run: " << e.what() << "\n";
        return 1;
    } catch (const std::exception& e) {
        std::cerr << "shearlab run: " << scene_path << ": " << e.what() << "\n";
        return 1;
    }
}

}  // namespace shearlab::app
