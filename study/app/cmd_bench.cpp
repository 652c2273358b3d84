#include <cstdio>
#include <iostream>
#include <stdexcept>

#include "study/app/args.hpp"
#include "study/app/commands.hpp"
#include "study/verify/bench.hpp"

namespace shearlab::app {

const char* const k_bench_usage =
    "usage: shearlab bench --case small|20k|100k --packing FILE [--steps N] [--threads T] [--seed S] "
    "[--parallel-threshold N] [--no-checks] [--json]\n";

int cmd_bench(const std::vector<std::string>& args) {
    if (wants_help(args)) {
        std::cout << k_bench_usage;
        return 0;
    }
    BenchOptions o;
    bool json = false;
    try {
        ArgReader a(args);
        while (a.next()) {
            if (a.is("--case")) o.case_name = a.value();
            else if (a.is("--packing")) o.packing = a.value();
            else if (a.is("--steps")) o.steps = static_cast<std::uint64_t>(a.integer(1));
            else if (a.is("--threads")) o.threads = static_cast<int>(a.integer(1, 4096));
            else if (a.is("--seed")) o.seed = static_cast<std::uint64_t>(a.integer(0));
            else if (a.is("--parallel-threshold")) o.parallel_threshold = static_cast<long>(a.integer(0));
            else if (a.is("--json")) json = true;
            else if (a.is("--no-checks")) o.checks = false;
            else a.reject();
        }
        const BenchResult r = run_bench(o);
        if (json) {
            std::printf("{\"case\":\"%s\",\"particles\":%zu,\"steps\":%llu,\"threads\":%d,\"seconds\":%.6g,"
                        "\"particle_steps_per_s\":%.6g,\"contacts_per_particle\":%.4g,\"rebuilds\":%zu,"
                        "\"kinetic_energy_start_J\":%.6g,\"kinetic_energy_end_J\":%.6g}\n",
                        r.case_name.c_str(), r.particles, static_cast<unsigned long long>(r.steps), r.threads,
                        r.seconds, r.particle_steps_per_s, r.contacts_per_particle, r.rebuilds,
                        r.kinetic_energy_start, r.kinetic_energy_end);
        } else {
            std::printf("case %s: %zu particles, %llu steps, %d thread(s): %.3f s, %.4g particle-steps/s, "
                        "%.3g contacts/particle, %zu rebuilds, KE %.3g -> %.3g J\n",
                        r.case_name.c_str(), r.particles, static_cast<unsigned long long>(r.steps), r.threads,
                        r.seconds, r.particle_steps_per_s, r.contacts_per_particle, r.rebuilds,
                        r.kinetic_energy_start, r.kinetic_energy_end);
        }
        return 0;
    } catch (const std::invalid_argument& e) {
        std::cerr << "shearlab bench: " << e.what() << "\n" << k_bench_usage;
        return 2;
    } catch (const std::exception& e) {
        std::cerr << "shearlab bench: " << e.what() << "\n";
        return 1;
    }
}

}  // namespace shearlab::app
