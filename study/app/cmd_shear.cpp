// shearlab shear CASE.json --out DIR [--set KEY=VALUE]... [--threads T] [--quiet]
//                          [--cache DIR | --no-cache] [--vtk]
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <iostream>
#include <stdexcept>

#include "study/app/args.hpp"
#include "study/app/commands.hpp"
#include "study/protocol/direct_shear.hpp"
#include "study/io/json_reader.hpp"

namespace shearlab::app {

std::string default_cache_dir() {
    if (const char* c = std::getenv("SHEARLAB_CACHE"); c && *c) return c;
    if (const char* x = std::getenv("XDG_CACHE_HOME"); x && *x) return std::string(x) + "/shearlab/packings";
    if (const char* h = std::getenv("HOME"); h && *h) return std::string(h) + "/.cache/shearlab/packings";
    return ".shearlab_cache";
}

int cmd_shear(const std::vector<std::string>& args) {
    std::string case_file;
    std::vector<std::string> sets;
    ShearRunOptions o;
    o.cache_dir = default_cache_dir();
    try {
        ArgReader r(args);
        while (r.next()) {
            if (r.is("--out")) o.out_dir = r.value();
            else if (r.is("--set")) sets.push_back(r.value());
            else if (r.is("--threads")) o.threads = static_cast<int>(r.integer(1, 4096));
            else if (r.is("--quiet")) o.quiet = true;
            else if (r.is("--cache")) o.cache_dir = r.value();
            else if (r.is("--no-cache")) o.cache_dir.clear();
            else if (r.is("--vtk")) o.vtk = true;
            else if (case_file.empty()) case_file = r.positional();
            else throw std::invalid_argument("more than one case file given ('" + case_file + "', '" + r.current() + "')");
        }
        if (case_file.empty()) throw std::invalid_argument("no case file given");
        if (o.out_dir.empty()) throw std::invalid_argument("--out DIR is required");
    } catch (const std::exception& e) {
        std::cerr << "shearlab shear: " << e.what()
                  << "\nusage: shearlab shear CASE.json --out DIR [--set KEY=VALUE]... [--threads T] [--quiet] "
                     "[--cache DIR | --no-cache] [--vtk]\n";
        return 2;
    }
    try {
        const ShearCase c = load_shear_case(case_file, sets);
        const ShearResult r = run_direct_shear(c, o);
        const ShearSummary& s = r.summary;
        const std::string f10 = std::isfinite(s.force_at_10mm_N) ? format_number(s.force_at_10mm_N, 5) : "n/a";
        std::printf("peak shear force %.2f N at %.2f mm (raw); force at 10 mm %s N; %zu particles, %zu of %zu bonds "
                    "broken; wall time %.1f s -> %s\n",
                    s.raw_peak_force_N, s.displacement_at_raw_peak_m * 1e3, f10.c_str(), s.particles, s.bonds.broken,
                    s.bonds.total, s.wall_time_s, o.out_dir.c_str());
        return 0;
    } catch (const std::exception& e) {
        std::cerr << "shearlab shear: " << e.what() << "\n";
        return 1;
    }
}

}  // namespace shearlab::app
