// Scene files: JSON -> plain config structs (SceneSpec) -> a ready Simulation
// plus a run plan. Every key is validated by JsonReader (study/io/json_reader.hpp):
// unknown keys, wrong types, out-of-range values, unknown names and missing
// files are SpecErrors "FILE: /json/path: expected ..., got ...".
//
// Top-level keys, all of them (SI units throughout; data/scenes/README.md has examples):
//   description         string, optional
//   materials           [{name, shear_modulus Pa > 0, poisson_ratio in (-1, 0.5), density kg/m^3 > 0}]
//   interactions        [{materials: [a, b], restitution in (0, 1], friction >= 0,
//                         rolling_friction >= 0 (default 0), rolling_damping eta_r in [0, 1]
//                         (default 0; the epsd dashpot), normal_stiffness N/m,
//                         tangential_stiffness N/m (both > 0, required by the linear law)}]
//                       every pair of materials that can meet (particle-particle of the
//                       materials present, particle-wall) needs one
//   contact_law         {normal: hertz|linear, tangential: mindlin|linear,
//                        rolling: none|constant_torque|epsd}; default hertz/mindlin/none
//   particles           [explicit particle, ...] or {list: [...], file: {...}, generate: [...]}
//                       explicit: {id?, material, radius m, position m, velocity m/s?,
//                                  angular_velocity rad/s?, fixed?}
//                       fixed: true: the particle is not integrated; it moves with its
//                       given velocity (and spins with its angular velocity) whatever
//                       the forces on it (core/simulation.hpp)
//                       file: {path (relative to the scene file), material, velocity?}
//                       generate: see study/io/scene_particles.hpp
//                       ids: given ids must be unique; the others count up from the largest
//   walls               [{name, type: plane|plate|cylinder, material, velocity m/s?, ...}]
//                       plane {point, normal}; plate {centre, normal, u_axis, length_u, length_w};
//                       cylinder {centre, axis?=[0,0,1], radius, inside?=true, axial_min?, axial_max?}
//   domain              {min, max, periodic?: [bool, bool, bool]}, optional
//   gravity             [gx, gy, gz] m/s^2, default [0, 0, 0]
//   time_step           {fixed: s} or {rayleigh_fraction: (0, 1]}, plus allow_above_rayleigh?: bool
//   skin                m > 0, optional (default half the smallest radius)
//   stages              [{name?, duration: s} or {name?, steps: N}], at least one
//   max_initial_overlap fraction of the smaller radius in [0, 0.5], default 0.05: a larger
//                       overlap of two particles (or a particle and a wall) at t = 0 is
//                       refused before running (it releases elastic energy as speed); 0.5
//                       is the engine's own overlap limit (core/health.hpp)
//   max_steps           the most steps of all stages together, default 1e8; a longer
//                       run is refused before running
//   bonds               {bond_time s >= 0 (default 0: at the first step), contact_gap m >= 0,
//                        contact_radius_scale >= 1, pairs: [{materials: [a, b], radius m or
//                        radius_scale, normal_stiffness N/m^3, shear_stiffness N/m^3,
//                        normal_strength Pa, shear_strength Pa, compression_breaks?}]},
//                       optional: parallel bonds between the pairs within the gap at
//                       bond_time (study/io/bond_parameters.hpp has every rule); run.log
//                       and run.json count them, and none installed is a warning there
//   outputs             {time_series_every: N (default 100, 0 = off), snapshot_every: N
//                        (default 0 = final state only), vtk: bool (true), csv: bool (true)}
#pragma once

#include <memory>

#include "study/io/bond_parameters.hpp"

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "contact/registry.hpp"
#include "core/simulation.hpp"
#include "study/io/scene_particles.hpp"
#include "study/io/json_reader.hpp"

namespace shearlab {

struct InteractionSpec {
    std::string path;
    int a = -1, b = -1;  // material indices
    InteractionProps props;
    bool has_normal_stiffness = false, has_tangential_stiffness = false;
};

struct ParticleSpec {
    std::string path;
    std::optional<std::int64_t> id;
    int material = -1;
    double radius = 0.0;
    Vec3 x = Vec3::Zero(), v = Vec3::Zero(), omega = Vec3::Zero();
    bool fixed = false;
};

struct ParticleFileSpec {
    std::string path;      // JSON path of the block
    std::string filename;  // as written in the scene
    std::string resolved;  // relative to the scene file's directory
    int material = -1;
    Vec3 velocity = Vec3::Zero();
};

struct TimeStepSpec {
    std::optional<double> fixed;              // s
    std::optional<double> rayleigh_fraction;  // -
    bool allow_above_rayleigh = false;
};

struct StageSpec {
    std::string name;
    std::optional<double> duration;        // s
    std::optional<std::int64_t> steps;
};

struct OutputSpec {
    std::int64_t time_series_every = 100;  // steps, 0 = no time series
    std::int64_t snapshot_every = 0;       // steps, 0 = final state only
    bool vtk = true;
    bool csv = true;
};

struct SceneSpec {
    std::string file;
    std::string description;
    std::vector<Material> materials;
    std::vector<InteractionSpec> interactions;
    LawSpec law;
    std::vector<ParticleSpec> particles;
    std::vector<ParticleFileSpec> files;
    std::vector<GenerateSpec> generate;
    std::vector<int> generate_material;  // resolved material of each generate block
    std::vector<Wall> walls;
    std::optional<Domain> domain;
    Vec3 gravity = Vec3::Zero();
    TimeStepSpec time_step;
    std::optional<double> skin;
    std::vector<StageSpec> stages;
    OutputSpec outputs;
    std::optional<BondParameters> bonds;  // "bonds" object (study/io/bond_parameters.hpp)
    double max_initial_overlap = 0.05;    // of the smaller radius
    double max_steps = 1e8;               // all stages together
};

struct StagePlan {
    std::string name;
    std::uint64_t steps = 0;
};

struct RunPlan {
    std::vector<StagePlan> stages;
    OutputSpec outputs;
    [[nodiscard]] std::uint64_t total_steps() const;
};

struct Scene {
    SceneSpec spec;
    Simulation sim;  // not initialised; ready for initialize() / run()
    RunPlan plan;
    std::string time_step_mode;  // "fixed" or "rayleigh_fraction"
    std::shared_ptr<BondModel> bonds;  // attached to sim when the scene has bonds
};

// JSON -> spec (all checks that need no particles). `file` names the source in errors.
[[nodiscard]] SceneSpec parse_scene(const nlohmann::json& j, const std::string& file);
// Spec -> simulation: reads particle files, generates packings, sets the step.
[[nodiscard]] Scene build_scene(const SceneSpec& spec);
// load_json_file + parse_scene + build_scene.
[[nodiscard]] Scene load_scene(const std::string& path);

}  // namespace shearlab
