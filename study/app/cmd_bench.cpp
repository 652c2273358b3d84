#include <cstdio>
#include <iostream>
#include <stdexcept>

#include "study/app/commands.hpp"
#include "study/bench.hpp"

namespace shearlab::app {

int cmd_bench(const std::vector<std::string>& args) {
    BenchOptions o;
    bool json = false;
    try {
        for (std::size_t i = 0; i < args.size(); ++i) {
            const std::string& a = args[i];
            auto value = [&]() -> const std::string& {
                if (i + 1 >= args.size()) throw std::invalid_argument("option " + a + " needs a value");
                return args[++i];
            };
            if (a == "--case") o.case_name = value();
            else if (a == "--packing") o.packing = value();
            else if (a == "--steps") o.steps = std::stoull(value());
            else if (a == "--threads") o.threads = std::stoi(value());
            else if (a == "--seed") o.seed = std::stoull(value());
            else if (a == "--json") json = true;
            else throw std::invalid_argument("unknown option '" + a + "'");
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
    } catch (const std::exception& e) {
        std::cerr << "shearlab bench: " << e.what() << "\n";
        return 1;
    }
}

}  // namespace shearlab::app
