// The engine benchmark: the peers' "shearbox settle" case (../shared/peers),
// started from a settled packing and timed over a fixed number of steps.
//   small: the packing in a 60 mm cylinder with a flat bottom
//   20k:   the packing in a 0.238 m box periodic in x and y, flat bottom
//   100k:  the 20k packing replicated 5 x 1 x 1 along x
// Physics: Hertz-Mindlin with history, E = 3.72e7 Pa (G = 1.488e7, nu = 0.25),
// e = 0.5, mu = 0.5, rho = 1800, dt = 5e-6 s, skin 0.665 mm, gravity.
#pragma once

#include <cstdint>
#include <string>

#include "core/simulation.hpp"

namespace shearlab {

struct BenchOptions {
    std::string case_name = "small";
    std::string packing;   // id radius x y z per line; empty: generate one
    std::uint64_t steps = 0;  // 0: the case default (20000, 5000, 1000)
    int threads = 1;
    std::uint64_t seed = 12345;
    long parallel_threshold = -1;  // Simulation::parallel_threshold; -1: its default
    bool checks = true;            // the divergence checks (core/health.hpp); off: to measure their cost
};

struct BenchResult {
    std::string case_name;
    std::size_t particles = 0;
    std::uint64_t steps = 0;
    int threads = 1;
    double seconds = 0.0;
    double particle_steps_per_s = 0.0;
    double contacts_per_particle = 0.0;
    double kinetic_energy_start = 0.0;
    double kinetic_energy_end = 0.0;
    std::size_t rebuilds = 0;
};

// Builds the benchmark simulation (not initialised).
[[nodiscard]] Simulation make_bench_simulation(const BenchOptions& o);
[[nodiscard]] BenchResult run_bench(const BenchOptions& o);

}  // namespace shearlab
