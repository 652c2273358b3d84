// shearlab run SCENE.json --out DIR [--threads T] [--quiet]
// Exit codes: 0 success; 1 bad scene (message "FILE: /json/path: expected ..., got ...")
// or a failed run; 2 usage error.
#include <iostream>
#include <stdexcept>
#include <string>

#include "core/parallel.hpp"
#include "study/app/commands.hpp"
#include "study/scene.hpp"
#include "study/scene_run.hpp"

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
    for (std::size_t i = 0; i < args.size(); ++i) {
        const std::string& a = args[i];
        auto value = [&]() -> const std::string* {
            if (i + 1 >= args.size()) return nullptr;
            return &args[++i];
        };
        if (a == "-h" || a == "--help") {
            usage(std::cout);
            return 0;
        } else if (a == "--out") {
            const std::string* v = value();
            if (!v) {
                std::cerr << "shearlab run: --out needs a directory\n";
                usage(std::cerr);
                return 2;
            }
            out_dir = *v;
        } else if (a == "--threads") {
            const std::string* v = value();
            std::size_t used = 0;
            try {
                threads = v ? std::stoi(*v, &used) : 0;
            } catch (const std::exception&) {
                threads = 0;
            }
            if (!v || used != v->size() || threads < 1) {
                std::cerr << "shearlab run: --threads needs an integer >= 1\n";
                return 2;
            }
        } else if (a == "--quiet") {
            quiet = true;
        } else if (!a.empty() && a[0] == '-') {
            std::cerr << "shearlab run: unknown option '" << a << "'\n";
            usage(std::cerr);
            return 2;
        } else if (scene_path.empty()) {
            scene_path = a;
        } else {
            std::cerr << "shearlab run: more than one scene file given ('" << scene_path << "', '" << a << "')\n";
            return 2;
        }
    }
    if (scene_path.empty() || out_dir.empty()) {
        std::cerr << "shearlab run: needs a scene file and --out DIR\n";
        usage(std::cerr);
        return 2;
    }
    try {
        if (threads > 0) set_thread_count(threads);
        Scene scene = load_scene(scene_path);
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
