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

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "study/io/scene_particles.hpp"
#include "study/io/shear_case.hpp"

namespace shearlab {

struct ShearRunOptions {
    std::string out_dir;    // empty: write nothing
    std::string cache_dir;  // empty: no packing cache
    int threads = 1;
    bool quiet = false;
    bool vtk = false;       // final particle and bond snapshots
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
    std::size_t bonds_intact = 0;
    std::size_t bonds_broken = 0;
    std::size_t lost = 0;             // removed since the packing was loaded (re-equilibration on)
    std::size_t active = 0;           // in the box at the record: active + lost = the packing's count
    double time = 0.0;              // s
};

struct ShearResult {
    std::vector<CurvePoint> curve;
    nlohmann::json summary;
};

// The packing cache. A settled packing is stored under the hash of its key,
// which holds everything that shapes it: box, radius distribution, count,
// seed, time step, settling criterion and damping, the contact law, and every
// particle (the protocol's settle_material), ring and plate property, the
// linear law's stiffnesses included; and the engine that settled it: the
// version, the exact build (a hash of the running executable) and
// k_packing_revision.
//
// k_packing_revision: the revision of the settling procedure and of the
// packing file. Bump it in the same commit as any change that would settle
// another packing from the same inputs (the generator, the settling loop or its
// stop criterion, a contact law or the integrator, the file columns), so that
// a packing settled before the change is never reused, even by a build whose
// executable hash happens to be unavailable (it then falls back to the
// version; see docs/shear_protocol.md).
inline constexpr int k_packing_revision = 3;
// The key of a case's packing, and its hash (the cache name; cases with the
// same hash share the packing).
[[nodiscard]] nlohmann::json packing_key(const ShearCase& c);
[[nodiscard]] std::string packing_hash(const ShearCase& c);
// Settles (or loads from the cache) the packing of a case.
[[nodiscard]] std::vector<SphereRow> settled_packing(const ShearCase& c, const ShearRunOptions& o,
                                                     nlohmann::json& info);
[[nodiscard]] ShearResult run_direct_shear(const ShearCase& c, const ShearRunOptions& o);
// Writes curve.csv (units in the column names) atomically.
void write_curve_csv(const std::string& path, const std::vector<CurvePoint>& curve);

}  // namespace shearlab
