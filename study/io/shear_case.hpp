// A direct shear test case: everything that defines one run, read from JSON
// (data/cases/*.json) through the validating JsonReader. Paths such as
// /material/shear_modulus are what `--set material.shear_modulus=2e7` and the
// study module address.
//
//   material       particles: shear_modulus Pa, poisson_ratio, density kg/m^3
//   wall_material  rings, bottom plate and lid (same three keys)
//   contact        particle-particle: law {normal, tangential, rolling},
//                  restitution, friction, rolling_friction
//   wall_contact   particle-ring: restitution, friction, rolling_friction
//   plate_material, plate_contact  optional: the bottom plate and lid's own
//                  material and particle-plate properties (default: the rings')
//   bond           enabled, radius m | radius_scale, normal_stiffness and
//                  shear_stiffness N/m^3, normal_strength and shear_strength Pa,
//                  compression_breaks, contact_gap m, contact_radius_scale
//   box            shape cylinder|square, width m, ring_height m,
//                  upper_ring_height m, gap m, wall_thickness m, allow_leaky_gap
//   sample         radius {distribution uniform|constant|discrete, ...}, height m
//                  (settled height to aim for) or count, seed, solid_fraction_guess,
//                  preparation {method gravity|radius_expansion,
//                  target_solid_fraction, target_solid_fraction_offset, friction, damping, tolerance,
//                  max_overlap, max_time s} (study/protocol/radius_expansion.hpp)
//   protocol       time_step s (or {rayleigh_fraction}), settle_speed m/s, settle_max_time s,
//                  settle_check_every s, settle_damping, settle_rayleigh_fraction,
//                  normal_load N, load_tolerance,
//                  load_max_time s, load_hold_time s, load_max_velocity m/s, shear_speed m/s,
//                  max_displacement m, record_every m, reequilibrate_time s,
//                  settle_material {shear_modulus, poisson_ratio, density},
//                  settle_friction, settle_rolling_friction (deposition friction;
//                  a denser sample when lower),
//                  servo {gain, alpha, max_velocity m/s, approach_velocity m/s}
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "study/io/bond_parameters.hpp"
#include "contact/registry.hpp"
#include "core/material.hpp"
#include "geometry/servo.hpp"
#include "geometry/shear_box.hpp"
#include "study/io/scene_particles.hpp"

namespace shearlab {

struct ShearProtocol {
    double time_step = 5e-6;            // s
    // set when /protocol/time_step is {"rayleigh_fraction": f}: time_step is
    // then f x the Rayleigh step of /sample/radius/min in /material
    std::optional<double> time_step_rayleigh_fraction;
    double settle_speed = 1e-5;         // m/s: settled when the fastest particle is slower
    double settle_max_time = 3.0;       // s
    double settle_check_every = 0.005;  // s
    double settle_damping = 0.3;        // Cundall local damping during settling only, [0, 1)
    // The settling's step as a fraction of the Rayleigh step of the smallest
    // particle in the settling material, never below time_step (0: time_step).
    // Only the deposit at rest is kept, and a gravity deposit needs no finer
    // step than DEM's usual 0.2-0.3 of the Rayleigh step to come to rest.
    double settle_rayleigh_fraction = 0.3;
    double normal_load = 400.0;         // N
    double load_tolerance = 0.01;       // relative: equilibrium when |F - F0| < tol F0 ...
    double load_hold_time = 0.01;       // s ... for this long
    double load_max_time = 1.0;         // s
    double shear_speed = 0.05;          // m/s
    double max_displacement = 0.015;    // m
    double record_every = 5e-5;         // m of shear displacement
    double reequilibrate_time = 0.02;   // s, at rest from the settled positions with the run's own parameters
    // steps per stage at most (settle, re-equilibrate, load, shear); a case
    // above it is refused before running. 1e7 is 17 x the default settling's
    // 600,000 steps (3 s / 5e-6 s) and 167 x the default shear's 60,000.
    double max_steps = 1e7;
    // elastic properties the packing is settled with (shared by all runs that
    // differ only in material, bond and load parameters)
    Material settle_material{"soil", 1.488e7, 0.25, 1800.0};
    // Particle-particle friction while the sample is deposited (sample
    // preparation to a density): a deposit with less friction packs denser
    // (frictionless spheres reach random close packing, frictional ones stay
    // loose), and the case's own friction is restored for the re-equilibration,
    // loading and shearing. Unset: the case's friction (a loose gravity deposit).
    std::optional<double> settle_friction;
    std::optional<double> settle_rolling_friction;  // the same for the rolling friction
    // The lid's servo while shearing (and its gains while loading).
    ServoController servo;
    // the lid's velocity cap while shearing, m/s: servo.max_velocity when the
    // case sets it, else the larger of it and shear_speed (the reader)
    double shear_lid_max_velocity = 0.02;
    // The servo's speed cap while the lid comes down (m/s): the default shear
    // speed, so the lid crosses the loose top of the bed no faster than the
    // ring later moves (an inertial number below 1e-3 in the default case);
    // the load is then held for load_hold_time before shearing starts.
    double load_max_velocity = 0.02;
    // Until the lid force first reaches load_fast_fraction of the target the
    // cap is load_fast_velocity instead (m/s; never below load_max_velocity):
    // the lid crosses the loose top, carrying little load, at the shear speed
    // of the default case, and approaches the target at load_max_velocity, so
    // the overshoot and the hold are those of the slow cap.
    double load_fast_velocity = 0.05;
    double load_fast_fraction = 0.5;  // [0, 1); 0: the slow cap all the way
};

// How the packing is made (study/protocol/packing.hpp). gravity: random
// sequential insertion and settling under gravity (the default; its packings
// and results are those of every earlier case). radius_expansion: the spheres
// are placed small in the closed box up to the specimen height and grown
// without gravity and with `friction` until the solid fraction of the interior
// reaches target_solid_fraction; then the settling friction and gravity
// (study/protocol/radius_expansion.hpp).
struct SamplePreparation {
    enum class Method { gravity, radius_expansion };
    Method method = Method::gravity;
    double target_solid_fraction = 0.0;  // -, the interior's solids volume / volume (offset included)
    double target_solid_fraction_offset = 0.0;  // -, as given: already added to the target
    double friction = 0.0;               // particle-particle friction while the radii grow
    double damping = 0.7;                // Cundall local damping while the radii grow, [0, 1)
    double tolerance = 0.005;            // |reached - target| allowed, absolute solid fraction
    double max_overlap = 0.005;          // relaxed when every overlap < this x the smaller radius
    double max_time = 2.0;               // s of simulated growth and relaxation before it is refused
};

struct ShearSample {
    RadiusSpec radius;
    std::optional<double> height;       // m, target settled height
    std::optional<std::int64_t> count;  // or an explicit particle count
    std::uint64_t seed = 1;
    double solid_fraction_guess = 0.58;  // used to turn a height into a count (gravity)
    SamplePreparation preparation;
};

struct ShearCase {
    std::string file;              // where it came from (messages)
    nlohmann::json resolved;       // the input after overrides and defaults
    Material material{"soil", 0.0, 0.0, 0.0};
    Material wall_material{"wall", 0.0, 0.0, 0.0};    // the rings
    std::optional<Material> plate_material;           // bottom plate and lid; default: the rings' material
    LawSpec law;
    InteractionProps contact;
    InteractionProps wall_contact;                    // particle-ring
    std::optional<InteractionProps> plate_contact;    // particle-plate; default: wall_contact
    bool bonded = true;
    BondParameters bonds;                // one pair soil-soil when bonded
    ShearBoxSpec box;
    bool allow_leaky_gap = false;  // /box/allow_leaky_gap: a gap wider than the smallest particle is only a warning
    std::vector<std::string> warnings;
    ShearSample sample;
    ShearProtocol protocol;
};

// Sets the dotted key "a.b.c" of a case document (the parents must exist; the
// key itself may be new: the reader rejects unknown keys); a null value
// removes the key, so that the reader's default applies (a base case's
// sample.solid_fraction_guess under a radius expansion, which does not use
// it). Throws SpecError.
void set_case_value(nlohmann::json& doc, const std::string& dotted_key, const nlohmann::json& value,
                    const std::string& file);
// The value at a dotted key, or nullptr.
[[nodiscard]] const nlohmann::json* find_case_value(const nlohmann::json& doc, const std::string& dotted_key);
// The JSON Pointer of a dotted case key ("material.shear_modulus" ->
// "/material/shear_modulus"), as the case reader names it in its errors.
[[nodiscard]] std::string case_key_pointer(const std::string& dotted_key);

// Applies "a.b.c=value" overrides to a JSON document (value parsed as JSON when
// it parses, else taken as a string). Unknown paths are caught by the reader.
void apply_override(nlohmann::json& doc, const std::string& assignment, const std::string& file);

// Reads and validates a case; throws SpecError naming file and JSON path.
[[nodiscard]] ShearCase read_shear_case(const nlohmann::json& doc, const std::string& file);

// "" when doc (read from `path`) may be a shear case; else why it is none: it
// holds a key of a calibration, loop or study file (a base_case pointing at
// the wrong file).
[[nodiscard]] std::string not_a_case_file(const nlohmann::json& doc, const std::string& path);
[[nodiscard]] ShearCase load_shear_case(const std::string& path, const std::vector<std::string>& overrides = {});

// Builds the material table of a case: 0 = particles, 1 = rings, 2 = plates (if given).
[[nodiscard]] MaterialTable case_materials(const ShearCase& c);

}  // namespace shearlab
