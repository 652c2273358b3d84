// Runs a built Scene through its stages and writes its outputs into one
// directory (the engine of `shearlab run`):
//   run.log                  the set-up (time step with its Rayleigh step and fraction,
//                            particles, law) and one line per stage
//   run.json                 the same as data: time step report, stages, final state, files
//   time_series.csv          every outputs.time_series_every steps (and at each stage end)
//   snapshots/particles_<step>.vtk|.csv  every outputs.snapshot_every steps (and step 0)
//   particles_final.vtk|.csv the final state
// A run whose kinetic energy or positions become non-finite stops with an
// error (the step is too large for the contact stiffness) instead of writing NaN.
#pragma once

#include <cstdint>
#include <ostream>
#include <string>

#include "study/io/scene.hpp"

namespace shearlab {

struct RunOptions {
    std::string out_dir;
    std::ostream* progress = nullptr;  // progress and log lines (stderr); nullptr = silent
    double progress_interval_s = 1.0;
};

struct RunSummary {
    TimeStepReport time_step;
    std::uint64_t steps = 0;
    double time = 0.0;               // s
    double kinetic_energy = 0.0;     // J
    double max_speed = 0.0;          // m/s
    std::size_t contacts = 0;
    std::size_t rebuilds = 0;
    double wall_seconds = 0.0;
    std::vector<std::string> files;  // written, relative to out_dir
};

// Throws std::runtime_error on I/O failure or instability.
RunSummary run_scene(Scene& scene, const RunOptions& o);

}  // namespace shearlab
