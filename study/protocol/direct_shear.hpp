// The direct shear test protocol (METHOD.md, "The direct shear test"):
//   1. generate the sample (random sequential insertion in the box) and settle
//      it under gravity until the fastest particle is slower than settle_speed;
//      the settled packing is cached, keyed by what determines it (box, radius
//      distribution, count, seed, settling contact properties and step), and
//      reused by later runs with other parameters;
//   2. every run then starts from the cached positions at rest and
//      re-equilibrates for reequilibrate_time with its own parameters, so a
//      run gives the same curve whether or not the cache was hit;
//   3. install the parallel bonds (unless the case is cohesionless);
//   4. bring the lid down and hold the normal load by the servo until it is
//      within load_tolerance for load_hold_time;
//   5. move the upper ring (and the lid with it) along +x at shear_speed to
//      max_displacement, recording every record_every of displacement the
//      interval means of the forces. The first point (displacement 0) is the
//      loaded state: the means over the hold window of step 4.
// Particles that leave the box are removed and counted, never silently lost.
#pragma once

#include <cmath>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "bond/bond_model.hpp"
#include "core/simulation.hpp"
#include "study/io/shear_case.hpp"
#include "study/protocol/packing.hpp"

namespace shearlab {

// k_shear_revision: the revision of what a shear run computes from a case.
// Bump it in the same commit as any change that gives another curve from the
// same case and packing (a protocol stage or its defaults, the lid servo, a
// contact or bond law, the integrator, the curve's columns or metrics): a
// study or calibration resumed by the new build then runs its cases again
// instead of mixing curves of the two (study_runner.cpp). Changes of speed
// alone, with the same bits, do not bump it.
inline constexpr int k_shear_revision = 2;

struct ShearRunOptions {
    std::string out_dir;    // empty: write nothing
    std::string cache_dir;  // empty: no packing cache
    int threads = 1;
    bool quiet = false;
    bool vtk = false;       // final particle and bond snapshots (legacy VTK) and the peak frames
    // the VTK series every this many m of shear displacement (0: none); at
    // least /protocol/record_every (frames are taken at the records);
    // study/protocol/shear_frames.hpp
    double vtk_every = 0.0;
    bool peak_frames = false;  // DIR/particles_at_peak.vtp, bonds_at_peak.vtp (also with vtk or vtk_every)
    // the shear stage takes its threads from this many particles on (empty:
    // the engine's default, Simulation::parallel_threshold); the results are
    // the same bits either way. Lets a test run the threaded shear stage on a
    // small sample without threading its long, serial-sized loading.
    std::optional<std::size_t> shear_parallel_threshold;
};

// One record of the curve. Forces are interval means (N) over the steps since
// the previous record (point 0: over the hold window of the loading);
// horizontal ones are along the shear direction x. Signs: ring and lid are
// their resistance to the shear motion (> 0 when the sample holds the upper
// ring back); lower ring and bottom are the x force the sample exerts on them
// (> 0 along +x). The sample's horizontal balance is
//   ring + lid - lower - bottom = d(momentum_x)/dt  (~ 0).
struct CurvePoint {
    double displacement = 0.0;        // m, offset of the upper ring
    double shear_force = 0.0;         // N, what the load cell sees: ring + lid
    double normal_force = 0.0;        // N, upward on the lid
    double lid_displacement = 0.0;    // m, > 0 dilation
    double ring_shear_force = 0.0;    // N, upper ring alone
    double lid_shear_force = 0.0;     // N, lid alone
    double lower_ring_force = 0.0;    // N
    double bottom_shear_force = 0.0;  // N, bottom plate
    double lid_tilt_moment = 0.0;     // N m, about the lid's centre line along y; < 0: the
                                      // front (+x) half carries more of the normal force
    double lid_tilt = 0.0;            // rad about y at the record (0 unless /box/lid_tilt > 0)
    std::size_t bonds_intact = 0;
    std::size_t bonds_broken = 0;
    std::size_t lost = 0;             // removed since the packing was loaded (re-equilibration on)
    std::size_t active = 0;           // in the box at the record: active + lost = the packing's count
    double time = 0.0;              // s
};

// Where the load cell's force came from late in the test: the means over the
// records from `from_m` on of the upper ring's x resistance split by half
// (rear, front: behind or ahead of the ring's centre) and part (side: the
// inner face; rim: the bottom end face and edge), of the lid's share, and of
// the lower ring's x force split the same way; the lid's mean tilt moment and
// where its normal force acts. Shares are fractions of the total (undefined,
// NaN, when the total is 0); `records` 0 leaves every mean undefined.
struct LateBoundary {
    double from_m = 0.0;
    std::size_t records = 0;
    double mean_total_N = std::nan("");
    double share_ring_rear_side = std::nan(""), share_ring_front_side = std::nan("");
    double share_ring_rear_rim = std::nan(""), share_ring_front_rim = std::nan(""), share_lid = std::nan("");
    double mean_lower_total_N = std::nan("");
    double lower_share_rear_side = std::nan(""), lower_share_front_side = std::nan("");
    double lower_share_rear_rim = std::nan(""), lower_share_front_rim = std::nan("");
    double lid_tilt_moment_N_m = std::nan("");
    double lid_normal_eccentricity_m = std::nan("");  // > 0: ahead of the lid's centre
};

// The summary of one run, written to summary.json by to_json (the one place
// that names its keys; SI inside, mm in the JSON keys that say so).
//
// The peak here is the raw peak: the largest recorded shear force, no
// smoothing. The study metrics (study/analysis/curve_metrics.hpp) report the
// smoothed peak as peak_shear_force_N and this one as raw_peak_shear_force_N.
struct ShearSummary {
    double raw_peak_force_N = 0.0;
    double displacement_at_raw_peak_m = 0.0;
    // secant of the shear force from point 0 (the loaded state) to
    // initial_gradient_range_m of displacement; NaN when the curve is shorter
    double initial_gradient_N_per_m = std::nan("");
    double initial_gradient_range_m = 0.0;
    double force_at_10mm_N = std::nan("");        // NaN when the travel ends before 10 mm
    double final_vertical_displacement_m = 0.0;   // lid, > 0 dilation
    double normal_force_target_N = 0.0;
    double normal_force_max_deviation = 0.0;      // largest |F - F0| / F0 of the interval means while shearing
    std::size_t particles = 0;                    // in the simulation (the packing's count)
    double sample_mass_kg = 0.0;
    std::size_t particles_lost = 0;
    std::size_t particles_in_packing = 0;
    std::size_t particles_active_at_end = 0;
    BondCounts bonds;                             // all 0 for a cohesionless case
    std::uint64_t steps = 0;
    std::uint64_t shear_steps = 0;
    TimeStepReport time_step;
    double sample_top_before_load_m = 0.0;
    double lid_height_at_shear_start_m = 0.0;
    double lowest_lid_height_m = 0.0;
    int threads = 1;
    std::vector<std::string> warnings;
    HealthReport checks;                          // what the divergence checks saw (core/health.hpp)
    LateBoundary boundary_late;                   // the last fifth of the travel
    nlohmann::json packing;                       // the packing's key, hash and source (packing.hpp)
    nlohmann::json input;                         // the case as resolved (ShearCase::resolved)
    nlohmann::json frames;                        // the VTK frames written (ShearFrames::report), or null
    double wall_time_s = 0.0;
};
[[nodiscard]] nlohmann::json to_json(const ShearSummary& s);
[[nodiscard]] nlohmann::json to_json(const LateBoundary& b);

struct ShearResult {
    std::vector<CurvePoint> curve;
    ShearSummary summary;
};

[[nodiscard]] ShearResult run_direct_shear(const ShearCase& c, const ShearRunOptions& o);
// The bonds just installed against the step (stage 3): a time step above
// k_bond_step_limit x bonds.characteristic_time(p) is a SpecError naming the
// case file, /protocol/time_step and the bond keys.
void check_bond_time_step(const ShearCase& c, const BondModel& bonds, const Particles& p, double dt);
// Writes curve.csv (units in the column names) atomically.
void write_curve_csv(const std::string& path, const std::vector<CurvePoint>& curve);

}  // namespace shearlab
