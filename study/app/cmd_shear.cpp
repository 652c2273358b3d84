// shearlab shear CASE.json --out DIR [--set KEY=VALUE]... [--threads T] [--quiet]
//                          [--cache DIR | --no-cache] [--vtk] [--vtk-every MM]
//                          [--plot [--measured FILE]]
// --plot runs scripts/plot_shear.py on DIR after the run (DIR/shear.png) and,
// for a bonded case, scripts/render_bonds.py on DIR/bonds_at_peak.vtp
// (DIR/bonds_at_peak.png); a missing interpreter or script is an error after
// the run, whose outputs stay.
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <iostream>
#include <stdexcept>

#include "study/app/args.hpp"
#include "study/app/commands.hpp"
#include "study/app/figure_scripts.hpp"
#include "study/io/output_lock.hpp"
#include "study/protocol/direct_shear.hpp"
#include "study/io/json_reader.hpp"

namespace shearlab::app {

std::string default_cache_dir() {
    if (const char* c = std::getenv("SHEARLAB_CACHE"); c && *c) return c;
    if (const char* x = std::getenv("XDG_CACHE_HOME"); x && *x) return std::string(x) + "/shearlab/packings";
    if (const char* h = std::getenv("HOME"); h && *h) return std::string(h) + "/.cache/shearlab/packings";
    return ".shearlab_cache";
}

namespace {

// The figures of a finished run; 0, or 1 after a message naming what failed.
int draw_figures(const std::string& out_dir, const std::string& measured, bool bonded) {
    const std::filesystem::path dir(out_dir);
    try {
        const std::string py = find_plot_python();
        std::vector<std::string> plot = {py, find_script("plot_shear.py"), out_dir};
        if (!measured.empty()) {
            plot.emplace_back("--measured");
            plot.push_back(measured);
        }
        std::vector<std::vector<std::string>> jobs = {plot};
        const std::string peak = (dir / "bonds_at_peak.vtp").string();
        if (bonded && std::filesystem::exists(peak))
            jobs.push_back({py, find_script("render_bonds.py"), peak, "--out", (dir / "bonds_at_peak.png").string()});
        for (const auto& job : jobs) {
            const int rc = run_program(job);
            if (rc != 0)
                throw std::runtime_error(job[1] + " exited with status " + std::to_string(rc));
        }
        return 0;
    } catch (const std::exception& e) {
        std::cerr << "shearlab shear: --plot: " << e.what() << "; the run's outputs are in " << out_dir << "\n";
        return 1;
    }
}

}  // namespace

const char* const k_shear_usage =
    "usage: shearlab shear CASE.json --out DIR [--set KEY=VALUE]... [--threads T] [--quiet] "
    "[--cache DIR | --no-cache] [--vtk] [--vtk-every MM] [--plot [--measured FILE]]\n";

int cmd_shear(const std::vector<std::string>& args) {
    if (wants_help(args)) {
        std::cout << k_shear_usage;
        return 0;
    }
    std::string case_file, measured;
    bool plot = false;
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
            else if (r.is("--vtk-every")) o.vtk_every = r.number_positive() * 1e-3;  // mm -> m
            else if (r.is("--plot")) plot = true;
            else if (r.is("--measured")) measured = r.value();
            else if (const std::string& f = r.positional(); case_file.empty()) case_file = f;
            else throw std::invalid_argument("more than one case file given ('" + case_file + "', '" + f + "')");
        }
        if (case_file.empty()) throw std::invalid_argument("no case file given");
        if (o.out_dir.empty()) throw std::invalid_argument("--out DIR is required");
        if (!measured.empty() && !plot) throw std::invalid_argument("--measured FILE is for the figure: give --plot too");
        if (!measured.empty() && !std::filesystem::is_regular_file(measured))
            throw std::invalid_argument("--measured " + measured + ": no such file");
        o.peak_frames = plot;
    } catch (const std::exception& e) {
        std::cerr << "shearlab shear: " << e.what() << "\n" << k_shear_usage;
        return 2;
    }
    if (plot) {
        // say at once when the figures cannot be drawn; the run still goes ahead
        try {
            (void)find_plot_python();
            (void)find_script("plot_shear.py");
        } catch (const std::exception& e) {
            std::cerr << "shearlab shear: warning: --plot: " << e.what()
                      << "; the run goes ahead, its figures will not be drawn\n";
        }
    }
    try {
        const ShearCase c = load_shear_case(case_file, sets);
        const OutputLock lock(o.out_dir);  // one run per output directory at a time
        const ShearResult r = run_direct_shear(c, o);
        const ShearSummary& s = r.summary;
        const std::string f10 = std::isfinite(s.force_at_10mm_N) ? format_number(s.force_at_10mm_N, 5) : "n/a";
        std::printf("peak shear force %.2f N at %.2f mm (raw); force at 10 mm %s N; %zu particles, %zu of %zu bonds "
                    "broken; wall time %.1f s -> %s\n",
                    s.raw_peak_force_N, s.displacement_at_raw_peak_m * 1e3, f10.c_str(), s.particles, s.bonds.broken,
                    s.bonds.total, s.wall_time_s, o.out_dir.c_str());
        std::fflush(stdout);
        return plot ? draw_figures(o.out_dir, measured, s.bonds.total > 0) : 0;
    } catch (const std::exception& e) {
        std::cerr << "shearlab shear: " << e.what() << "\n";
        return 1;
    }
}

}  // namespace shearlab::app
