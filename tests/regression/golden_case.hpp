// The golden regression case (tests/regression/test_golden.cpp): its set-up,
// the generator of its initial state, the run, and the reference document.
// Shared by the test, which compares against data/golden/settle_small.json,
// and by tests/tools/regen_golden.cpp, the only writer of that file (run it
// through scripts/regen_golden.sh).
#pragma once

#include <cstddef>
#include <cstdint>
#include <random>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "contact/registry.hpp"
#include "core/simulation.hpp"

namespace shearlab::golden {

using nlohmann::json;

// Portable uniform [0, 1): mt19937_64 output is fixed by the standard, the
// std distributions are not (libstdc++ and libc++ differ).
inline double uniform01(std::mt19937_64& rng) { return static_cast<double>(rng() >> 11) * 0x1.0p-53; }

// The set-up written into a freshly generated file.
inline json default_setup() {
    return {
        {"seed", 20261213},
        {"particles", 100},
        {"radius_min_m", 1.95e-3},
        {"radius_max_m", 2.05e-3},
        {"cylinder_radius_m", 0.01105},
        {"initial_speed_m_per_s", 0.1},
        {"compaction_rate_per_s", 20.0},  // v_z += -rate z: the cloud is squeezed onto the floor
        {"material", {{"shear_modulus_Pa", 1.488e7}, {"poisson_ratio", 0.25}, {"density_kg_per_m3", 1800.0}}},
        {"wall_material", {{"shear_modulus_Pa", 7.9e10}, {"poisson_ratio", 0.3}, {"density_kg_per_m3", 7850.0}}},
        {"interaction", {{"restitution", 0.5}, {"friction", 0.5}, {"rolling_friction", 0.05}}},
        {"law", {{"normal", "hertz"}, {"tangential", "mindlin"}, {"rolling", "epsd"}}},
        {"gravity_m_per_s2", -9.81},
        {"dt_s", 5e-6},
        {"skin_m", 0.2e-3},
        {"steps", 300},
    };
}

// Spheres on a square lattice filling the cylinder layer by layer, the
// lattice slightly tighter than the largest diameter: the packing starts
// with small overlaps (up to 1 % of the diameter) with its neighbours, the
// floor and the cylinder, so t = 0 has forces (as the LAMMPS init_forces),
// then relaxes with random velocities and a compaction towards the floor.
inline json generate_particles(const json& s) {
    std::mt19937_64 rng(s.at("seed").get<std::uint64_t>());
    const int n = s.at("particles").get<int>();
    const double r_lo = s.at("radius_min_m"), r_hi = s.at("radius_max_m"), R = s.at("cylinder_radius_m"),
                 v0 = s.at("initial_speed_m_per_s"), rate = s.at("compaction_rate_per_s");
    const double spacing = 2.0 * r_hi * 0.99;
    json out = json::array();
    int id = 0;
    for (int k = 0; id < n; ++k)
        for (int j = -8; j <= 8 && id < n; ++j)
            for (int i = -8; i <= 8 && id < n; ++i) {
                const Vec3 x(i * spacing, j * spacing, r_lo + k * spacing);
                const double r = r_lo + (r_hi - r_lo) * uniform01(rng);
                if (x.head<2>().norm() > R - 0.99 * r) continue;  // at most 1 % into the cylinder
                const Vec3 v =
                    v0 * Vec3(2.0 * uniform01(rng) - 1.0, 2.0 * uniform01(rng) - 1.0, 2.0 * uniform01(rng) - 1.0) -
                    rate * x.z() * Vec3::UnitZ();
                out.push_back({id++, r, x.x(), x.y(), x.z(), v.x(), v.y(), v.z()});
            }
    return out;
}

inline Material material_from(const json& m, const std::string& name) {
    return {name, m.at("shear_modulus_Pa"), m.at("poisson_ratio"), m.at("density_kg_per_m3")};
}

inline Simulation make_simulation(const json& s, const json& particles) {
    Simulation sim;
    const Material soil = material_from(s.at("material"), "soil");
    const int m = sim.materials.add(soil);
    const int w = sim.materials.add(material_from(s.at("wall_material"), "steel"));
    InteractionProps ip;
    ip.restitution = s.at("interaction").at("restitution");
    ip.friction = s.at("interaction").at("friction");
    ip.rolling_friction = s.at("interaction").at("rolling_friction");
    sim.materials.set_interaction(m, m, ip);
    sim.materials.set_interaction(m, w, ip);
    sim.materials.set_interaction(w, w, ip);
    const json& law = s.at("law");
    sim.set_contact_model(make_contact_model(LawSpec{law.at("normal"), law.at("tangential"), law.at("rolling")}));
    sim.gravity = Vec3(0, 0, s.at("gravity_m_per_s2").get<double>());
    sim.skin = s.at("skin_m");
    const double R = s.at("cylinder_radius_m");
    sim.walls.push_back(make_plane("bottom", w, Vec3::Zero(), Vec3::UnitZ()));
    sim.walls.push_back(make_cylinder("cylinder", w, Vec3::Zero(), Vec3::UnitZ(), R, true, -1.0, 1.0));
    for (const json& p : particles)
        sim.particles.add(p.at(0).get<std::int64_t>(), m, p.at(1), soil.density,
                          Vec3(p.at(2), p.at(3), p.at(4)), Vec3(p.at(5), p.at(6), p.at(7)));
    sim.set_time_step(s.at("dt_s"));
    return sim;
}

inline json rows(const Particles& p, const std::vector<Vec3>& field) {
    json out = json::array();
    for (std::size_t i = 0; i < p.size(); ++i) out.push_back({p.id[i], field[i].x(), field[i].y(), field[i].z()});
    return out;
}

struct Result {
    json init_forces, run_forces, run_torques, run_positions, run_velocities, run_angular_velocities, wall_forces;
    std::size_t contacts = 0, rebuilds = 0;
};

inline Result run(const json& setup, const json& particles) {
    Simulation sim = make_simulation(setup, particles);
    sim.initialize();
    Result r;
    r.init_forces = rows(sim.particles, sim.particles.f);
    sim.run(setup.at("steps").get<std::uint64_t>());
    r.run_forces = rows(sim.particles, sim.particles.f);
    r.run_torques = rows(sim.particles, sim.particles.torque);
    r.run_positions = rows(sim.particles, sim.particles.x);
    r.run_velocities = rows(sim.particles, sim.particles.v);
    r.run_angular_velocities = rows(sim.particles, sim.particles.omega);
    r.wall_forces = json::array();
    for (const Wall& w : sim.walls) r.wall_forces.push_back({w.name, w.force.x(), w.force.y(), w.force.z()});
    r.contacts = sim.contacts();
    r.rebuilds = sim.rebuilds();
    return r;
}

// The reference document of a fresh run of the default set-up.
inline json golden_document() {
    const json setup = default_setup();
    const json particles = generate_particles(setup);
    const Result r = run(setup, particles);
    json doc;
    doc["description"] =
        "Golden regression: ~100 random spheres colliding and settling in a cylinder (Hertz-Mindlin, "
        "restitution damping, EPSD rolling), reference values after `steps` steps. Regenerate only with "
        "scripts/regen_golden.sh; see data/golden/README.md.";
    doc["shearlab_version"] = SHEARLAB_VERSION;
    doc["epsilon"] = 1e-9;
    doc["comparison"] = "|a - a_ref| <= epsilon * max |a_ref| over the field";
    doc["setup"] = setup;
    doc["particles_columns"] = {"id", "radius_m", "x_m", "y_m", "z_m", "vx_m_per_s", "vy_m_per_s", "vz_m_per_s"};
    doc["particles"] = particles;
    doc["contacts_at_end"] = r.contacts;
    doc["rebuilds"] = r.rebuilds;
    doc["init_forces_N"] = r.init_forces;
    doc["run_forces_N"] = r.run_forces;
    doc["run_torques_N_m"] = r.run_torques;
    doc["run_positions_m"] = r.run_positions;
    doc["run_velocities_m_per_s"] = r.run_velocities;
    doc["run_angular_velocities_rad_per_s"] = r.run_angular_velocities;
    doc["wall_forces_N"] = r.wall_forces;
    return doc;
}

}  // namespace shearlab::golden
