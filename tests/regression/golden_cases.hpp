// The golden regression cases beyond settle_small (golden_case.hpp), each a
// short run from an initial state stored in its reference file
// data/golden/<name>.json:
//   bonded_block  a 3 x 3 x 4 block of bonded spheres dropped spinning on a
//                 plane: the parallel bonds (bond/), their loads, and the
//                 bonds that break on the impact;
//   linear_settle settle_small's set-up and initial state with the linear law
//                 (linear normal and tangential springs, EPSD rolling);
//   servo_lid     84 spheres settled in a small ring shear box (24 mm) under
//                 5 N; the servo (geometry/servo.hpp) drives the lid to 6 N:
//                 a moving wall driven by the servo, first at its velocity
//                 cap, then within its controlled range;
//   shear_curve   the same initial state, the servo holding 5 N while the
//                 upper ring and the lid move 0.75 mm: the interval means of
//                 the wall forces (ring, lid, lower ring, bottom, normal) and
//                 the lid's displacement every 0.05 mm, a short shear curve.
// The initial states of the box cases were settled (100000 steps with local
// damping under the servo) when the file was written; the test starts from
// the stored state, so that chaotic preparation is not part of the comparison.
// Each case's outcome is a set of exact values (counts) and of tables; the
// test (tests/regression/test_golden.cpp) compares them with the file, and
// tests/tools/regen_golden.cpp writes the files (scripts/regen_golden.sh).
//
// Comparison of a table: |a - a_ref| <= epsilon * scale for every component,
// scale the largest |a_ref| of the table (components of one quantity) or of
// the column (a table whose columns have different units). epsilon: see
// data/golden/README.md; the file also records, as ulp_sensitivity, the
// largest normwise change of each table when the first sphere's initial
// height is moved by one ulp, measured when the file was written.
#pragma once

#include <cmath>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <map>
#include <memory>
#include <random>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "bond/bond_model.hpp"
#include "contact/registry.hpp"
#include "core/simulation.hpp"
#include "geometry/servo.hpp"
#include "geometry/shear_box.hpp"
#include "tests/regression/golden_case.hpp"

namespace shearlab::golden {

// Rows [key, v1, v2, ...].
struct Table {
    std::vector<std::string> columns;  // the value columns (after the key)
    bool per_column = false;           // scale per column (different units) or per table
    json rows = json::array();
    void add(const json& key, const std::vector<double>& values) {
        json row = json::array({key});
        for (double v : values) row.push_back(v);
        rows.push_back(row);
    }
};

struct Outcome {
    json exact = json::object();          // must match exactly
    std::map<std::string, Table> tables;  // compared with epsilon
};

struct Case {
    std::string name;  // data/golden/<name>.json
    std::string description;
    double epsilon;    // the comparison's tolerance (data/golden/README.md says why)
    json (*setup)();
    json (*initial)(const json& setup);
    Outcome (*run)(const json& setup, const json& initial);
};

inline const std::vector<std::string>& particle_columns() {
    static const std::vector<std::string> c = {"id",         "radius_m",   "x_m",         "y_m",
                                               "z_m",        "vx_m_per_s", "vy_m_per_s",  "vz_m_per_s",
                                               "wx_rad_per_s", "wy_rad_per_s", "wz_rad_per_s"};
    return c;
}

// ---- shared pieces ---------------------------------------------------------

// Spheres on a square lattice filling a cylinder of radius R layer by layer
// from z0 (spacing `spacing_m`), radii uniform in [radius_min_m, radius_max_m],
// velocities uniform in +-initial_speed per component; no spin.
inline json lattice_in_cylinder(const json& s) {
    std::mt19937_64 rng(s.at("seed").get<std::uint64_t>());
    const int n = s.at("particles").get<int>();
    const double r_lo = s.at("radius_min_m"), r_hi = s.at("radius_max_m"), R = s.at("cylinder_radius_m"),
                 a = s.at("spacing_m"), z0 = s.at("z0_m"), v0 = s.at("initial_speed_m_per_s");
    json out = json::array();
    int id = 0;
    for (int k = 0; id < n; ++k)
        for (int j = -8; j <= 8 && id < n; ++j)
            for (int i = -8; i <= 8 && id < n; ++i) {
                const Vec3 x(i * a, j * a, z0 + k * a);
                if (x.head<2>().norm() > R - r_hi) continue;
                const double r = r_lo + (r_hi - r_lo) * uniform01(rng);
                const Vec3 v = v0 * Vec3(2.0 * uniform01(rng) - 1.0, 2.0 * uniform01(rng) - 1.0, 2.0 * uniform01(rng) - 1.0);
                out.push_back({id++, r, x.x(), x.y(), x.z(), v.x(), v.y(), v.z(), 0.0, 0.0, 0.0});
            }
    return out;
}

inline InteractionProps interaction_from(const json& j) {
    InteractionProps ip;
    ip.restitution = j.at("restitution");
    ip.friction = j.at("friction");
    ip.rolling_friction = j.at("rolling_friction");
    ip.normal_stiffness = j.value("normal_stiffness_N_per_m", 0.0);
    ip.tangential_stiffness = j.value("tangential_stiffness_N_per_m", 0.0);
    return ip;
}

// Particle material 0 ("soil"), wall material 1 ("steel"); one interaction
// for every pair; the law, gravity, skin and step of the set-up; the spheres
// of `particles` (rows as particle_columns). Walls are the case's.
inline Simulation base_simulation(const json& s, const json& particles) {
    Simulation sim;
    const Material soil = material_from(s.at("material"), "soil");
    const int m = sim.materials.add(soil);
    const int w = sim.materials.add(material_from(s.at("wall_material"), "steel"));
    const InteractionProps ip = interaction_from(s.at("interaction"));
    sim.materials.set_interaction(m, m, ip);
    sim.materials.set_interaction(m, w, ip);
    sim.materials.set_interaction(w, w, ip);
    const json& law = s.at("law");
    sim.set_contact_model(make_contact_model(LawSpec{law.at("normal"), law.at("tangential"), law.at("rolling")}));
    sim.gravity = Vec3(0, 0, s.at("gravity_m_per_s2").get<double>());
    sim.skin = s.at("skin_m");
    for (const json& p : particles)
        sim.particles.add(p.at(0).get<std::int64_t>(), m, p.at(1), soil.density, Vec3(p.at(2), p.at(3), p.at(4)),
                          Vec3(p.at(5), p.at(6), p.at(7)), Vec3(p.at(8), p.at(9), p.at(10)));
    return sim;
}

inline Table vector_table(const Particles& p, const std::vector<Vec3>& field, const char* x, const char* y,
                          const char* z) {
    Table t;
    t.columns = {x, y, z};
    for (std::size_t i = 0; i < p.size(); ++i) t.add(p.id[i], {field[i].x(), field[i].y(), field[i].z()});
    return t;
}

// The particles' state and the walls' reactions after the run.
inline void add_state_tables(Outcome& o, const Simulation& sim) {
    const Particles& p = sim.particles;
    o.tables["positions_m"] = vector_table(p, p.x, "x", "y", "z");
    o.tables["velocities_m_per_s"] = vector_table(p, p.v, "vx", "vy", "vz");
    o.tables["angular_velocities_rad_per_s"] = vector_table(p, p.omega, "wx", "wy", "wz");
    o.tables["forces_N"] = vector_table(p, p.f, "fx", "fy", "fz");
    o.tables["torques_N_m"] = vector_table(p, p.torque, "tx", "ty", "tz");
    Table w;
    w.columns = {"fx", "fy", "fz"};
    for (const Wall& wall : sim.walls) w.add(wall.name, {wall.force.x(), wall.force.y(), wall.force.z()});
    o.tables["wall_forces_N"] = w;
    o.exact["contacts_at_end"] = sim.contacts();
    o.exact["rebuilds"] = sim.rebuilds();
}

inline json common_setup() {
    return {
        {"material", {{"shear_modulus_Pa", 1.488e7}, {"poisson_ratio", 0.25}, {"density_kg_per_m3", 1800.0}}},
        {"wall_material", {{"shear_modulus_Pa", 7.9e10}, {"poisson_ratio", 0.3}, {"density_kg_per_m3", 7850.0}}},
        {"interaction", {{"restitution", 0.5}, {"friction", 0.5}, {"rolling_friction", 0.05}}},
        {"law", {{"normal", "hertz"}, {"tangential", "mindlin"}, {"rolling", "epsd"}}},
        {"gravity_m_per_s2", -9.81},
        {"dt_s", 5e-6},
        {"skin_m", 0.2e-3},
    };
}

// ---- bonded_block ------------------------------------------------------------

inline json bonded_block_setup() {
    json s = common_setup();
    s["seed"] = 20261218;
    s["block"] = {{"nx", 3}, {"ny", 3}, {"nz", 4}, {"radius_min_m", 1.98e-3}, {"radius_max_m", 2.02e-3},
                  {"lattice_gap_m", 1e-5}, {"z_bottom_m", 2.06e-3}};
    s["drop"] = {{"velocity_m_per_s", {0.1, -0.05, -2.0}}, {"spin_rad_per_s", {5.0, 40.0, 0.0}}};
    s["bond"] = {{"radius_m", 1.0e-3},           {"normal_stiffness_N_per_m3", 5e9}, {"shear_stiffness_N_per_m3", 5e9},
                 {"normal_strength_Pa", 1.5e5}, {"shear_strength_Pa", 1.5e5},         {"contact_gap_m", 1.2e-4}};
    s["steps"] = 200;
    s["sample_every"] = 10;
    return s;
}

// A 3 x 3 x 4 lattice (spacing 2 r_max + gap) moving and spinning as a rigid
// body just above the floor.
inline json bonded_block_initial(const json& s) {
    std::mt19937_64 rng(s.at("seed").get<std::uint64_t>());
    const json& b = s.at("block");
    const double r_lo = b.at("radius_min_m"), r_hi = b.at("radius_max_m");
    const double a = 2.0 * r_hi + b.at("lattice_gap_m").get<double>();
    const int nx = b.at("nx"), ny = b.at("ny"), nz = b.at("nz");
    const Vec3 v(s["drop"]["velocity_m_per_s"][0], s["drop"]["velocity_m_per_s"][1], s["drop"]["velocity_m_per_s"][2]);
    const Vec3 w(s["drop"]["spin_rad_per_s"][0], s["drop"]["spin_rad_per_s"][1], s["drop"]["spin_rad_per_s"][2]);
    const Vec3 centre(0.5 * (nx - 1) * a, 0.5 * (ny - 1) * a, b.at("z_bottom_m").get<double>() + 0.5 * (nz - 1) * a);
    json out = json::array();
    int id = 0;
    for (int k = 0; k < nz; ++k)
        for (int j = 0; j < ny; ++j)
            for (int i = 0; i < nx; ++i) {
                const Vec3 x(i * a, j * a, b.at("z_bottom_m").get<double>() + k * a);
                const double r = r_lo + (r_hi - r_lo) * uniform01(rng);
                const Vec3 vi = v + w.cross(x - centre);
                out.push_back({id++, r, x.x(), x.y(), x.z(), vi.x(), vi.y(), vi.z(), w.x(), w.y(), w.z()});
            }
    return {{"particles", out}};
}

inline Outcome bonded_block_run(const json& s, const json& initial) {
    Simulation sim = base_simulation(s, initial.at("particles"));
    sim.walls.push_back(make_plane("floor", 1, Vec3::Zero(), Vec3::UnitZ()));
    const json& b = s.at("bond");
    BondParams p;
    p.radius = b.at("radius_m");
    p.normal_stiffness = b.at("normal_stiffness_N_per_m3");
    p.shear_stiffness = b.at("shear_stiffness_N_per_m3");
    p.normal_strength = b.at("normal_strength_Pa");
    p.shear_strength = b.at("shear_strength_Pa");
    BondTable table(2);
    table.set(0, 0, p);
    auto bonds = std::make_shared<BondModel>(table, BondInstallRule{b.at("contact_gap_m").get<double>(), 1.0});
    attach_bonds(sim, bonds, 0.0);
    sim.set_time_step(s.at("dt_s"));
    sim.initialize();
    // the impact: the floor's reaction and the bonds broken, every sample_every steps
    Table floor;
    floor.columns = {"fx_N", "fy_N", "fz_N"};
    json broken_by_sample = json::array();
    const auto steps = s.at("steps").get<std::uint64_t>(), every = s.at("sample_every").get<std::uint64_t>();
    for (std::uint64_t k = every; k <= steps; k += every) {
        sim.run(every);
        const Vec3& f = sim.walls[0].force;
        floor.add(k, {f.x(), f.y(), f.z()});
        broken_by_sample.push_back(bonds->counts().broken);
    }
    Outcome o;
    o.tables["floor_force_N"] = floor;
    o.exact["bonds_broken_by_sample"] = broken_by_sample;
    add_state_tables(o, sim);
    const BondCounts c = bonds->counts();
    o.exact["bonds_total"] = c.total;
    o.exact["bonds_broken"] = c.broken;
    o.exact["bonds_broken_tension"] = c.broken_tension;
    o.exact["bonds_broken_shear"] = c.broken_shear;
    Table loads;
    loads.columns = {"fn_N", "ft_x_N", "ft_y_N", "ft_z_N"};
    Table moments;
    moments.columns = {"mn_N_m", "mt_x_N_m", "mt_y_N_m", "mt_z_N_m"};
    json broken = json::array();
    for (std::size_t k = 0; k < bonds->bonds().size(); ++k) {
        const BondState& st = bonds->bonds().state[k];
        loads.add(static_cast<int>(k), {st.fn, st.ft.x(), st.ft.y(), st.ft.z()});
        moments.add(static_cast<int>(k), {st.mn, st.mt.x(), st.mt.y(), st.mt.z()});
    }
    o.tables["bond_forces_N"] = loads;
    o.tables["bond_moments_N_m"] = moments;
    Table events;
    events.columns = {"time_s"};
    events.per_column = true;
    for (const BreakEvent& e : bonds->break_events()) {
        events.add(e.bond, {e.time});
        broken.push_back({e.bond, bond_break_name(e.mode)});
    }
    o.tables["break_times_s"] = events;
    o.exact["broken_bonds"] = broken;  // in the order they broke, with their mode
    return o;
}

// ---- linear_settle -------------------------------------------------------------

inline json linear_settle_setup() {
    json s = default_setup();  // settle_small's
    s["law"] = {{"normal", "linear"}, {"tangential", "linear"}, {"rolling", "epsd"}};
    // k_n close to the Hertz stiffness of these contacts (2 E* sqrt(R* delta)
    // ~ 8e3 N/m at 1 % overlap), k_t / k_n = 0.8
    s["interaction"]["normal_stiffness_N_per_m"] = 1e4;
    s["interaction"]["tangential_stiffness_N_per_m"] = 8e3;
    return s;
}

inline json linear_settle_initial(const json& s) {
    json out = json::array();
    for (const json& p : generate_particles(s)) {
        json q = p;
        for (int k = 0; k < 3; ++k) q.push_back(0.0);
        out.push_back(q);
    }
    return {{"particles", out}};
}

inline Outcome linear_settle_run(const json& s, const json& initial) {
    Simulation sim = base_simulation(s, initial.at("particles"));
    const double R = s.at("cylinder_radius_m");
    sim.walls.push_back(make_plane("bottom", 1, Vec3::Zero(), Vec3::UnitZ()));
    sim.walls.push_back(make_cylinder("cylinder", 1, Vec3::Zero(), Vec3::UnitZ(), R, true, -1.0, 1.0));
    sim.set_time_step(s.at("dt_s"));
    sim.initialize();
    Outcome o;
    o.tables["init_forces_N"] = vector_table(sim.particles, sim.particles.f, "fx", "fy", "fz");
    sim.run(s.at("steps").get<std::uint64_t>());
    add_state_tables(o, sim);
    return o;
}

// ---- the small shear box: servo_lid and shear_curve ----------------------------

inline json shear_box_setup() {
    json s = common_setup();
    s["seed"] = 20261219;
    s["particles"] = 84;  // 4 layers of 21
    s["radius_min_m"] = 1.95e-3;
    s["radius_max_m"] = 2.05e-3;
    s["cylinder_radius_m"] = 0.012;
    s["spacing_m"] = 4.06e-3;  // 1 % below the largest diameter: small overlaps at the start
    s["z0_m"] = 1.95e-3;
    s["initial_speed_m_per_s"] = 0.02;
    s["box"] = {{"width_m", 0.024}, {"ring_height_m", 0.008}, {"upper_ring_height_m", 0.012}, {"wall_thickness_m", 0.005}};
    s["servo"] = {{"gain", 0.1}, {"alpha", 0.3}, {"max_velocity_m_per_s", 0.02}, {"approach_velocity_m_per_s", 0.02}};
    // the initial state: the lattice settled under gravity and the servo at
    // preparation_load_N with local damping (run only when the file is
    // written; the test starts from the stored state)
    s["preparation"] = {{"lid_clearance_m", 2e-5}, {"load_N", 5.0}, {"local_damping", 0.3}, {"steps", 100000}};
    return s;
}

// The box with the spheres, the lid at `lid_height` and the servo driving it
// to `target` N. `servo` and `box` outlive the simulation's use.
inline Simulation shear_box_simulation(const json& s, const json& particles, double lid_height, double target,
                                       ShearBox& box, ServoController& servo) {
    Simulation sim = base_simulation(s, particles);
    ShearBoxSpec spec;
    spec.width = s["box"]["width_m"];
    spec.ring_height = s["box"]["ring_height_m"];
    spec.upper_ring_height = s["box"]["upper_ring_height_m"];
    spec.wall_thickness = s["box"]["wall_thickness_m"];
    spec.ring_material = 1;
    spec.plate_material = 1;
    box.install(sim, spec, lid_height);
    servo.gain = s["servo"]["gain"];
    servo.alpha = s["servo"]["alpha"];
    servo.max_velocity = s["servo"]["max_velocity_m_per_s"];
    servo.approach_velocity = s["servo"]["approach_velocity_m_per_s"];
    const double dt = s.at("dt_s");
    sim.add_controller([&box, &servo, target, dt](Simulation& m) {
        box.set_lid_velocity(m, -servo.step(box.normal_force(m), target, box.lid_stiffness(m), dt));
    });
    sim.set_time_step(dt);
    return sim;
}

inline json particle_rows(const Particles& p) {
    json out = json::array();
    for (std::size_t i = 0; i < p.size(); ++i)
        out.push_back({p.id[i], p.radius[i], p.x[i].x(), p.x[i].y(), p.x[i].z(), p.v[i].x(), p.v[i].y(), p.v[i].z(),
                       p.omega[i].x(), p.omega[i].y(), p.omega[i].z()});
    return out;
}

// The lattice settled in the box under the servo-held lid: the spheres and
// the lid's height.
inline json shear_box_initial(const json& s) {
    const json lattice = lattice_in_cylinder(s);
    double top = 0.0;
    for (const json& p : lattice) top = std::max(top, p.at(4).get<double>() + p.at(1).get<double>());
    const json& prep = s.at("preparation");
    ShearBox box;
    ServoController servo;
    Simulation sim = shear_box_simulation(s, lattice, top + prep.at("lid_clearance_m").get<double>(),
                                          prep.at("load_N"), box, servo);
    sim.local_damping = prep.at("local_damping");
    sim.initialize();
    sim.run(prep.at("steps").get<std::uint64_t>());
    return {{"particles", particle_rows(sim.particles)}, {"lid_height_m", box.lid_height(sim)}};
}

inline json servo_lid_setup() {
    json s = shear_box_setup();
    // from the prepared 5 N (4.5 N without the stored contact history) to 6 N:
    // the lid at the servo's velocity cap, then within the controlled range
    // (|F - F0| < max_velocity k dt / gain ~ 0.25 N) for the last third
    s["normal_load_N"] = 6.0;
    s["steps"] = 1600;
    s["sample_every"] = 40;
    return s;
}

inline Outcome servo_lid_run(const json& s, const json& initial) {
    ShearBox box;
    ServoController servo;
    Simulation sim =
        shear_box_simulation(s, initial.at("particles"), initial.at("lid_height_m"), s.at("normal_load_N"), box, servo);
    sim.initialize();
    Table lid;
    lid.columns = {"lid_height_m", "normal_force_N", "lid_stiffness_N_per_m", "servo_velocity_m_per_s"};
    lid.per_column = true;
    const auto steps = s.at("steps").get<std::uint64_t>(), every = s.at("sample_every").get<std::uint64_t>();
    for (std::uint64_t k = every; k <= steps; k += every) {
        sim.run(every);
        lid.add(k, {box.lid_height(sim), box.normal_force(sim), box.lid_stiffness(sim), servo.velocity});
    }
    Outcome o;
    o.tables["lid"] = lid;
    add_state_tables(o, sim);
    return o;
}

inline json shear_curve_setup() {
    json s = shear_box_setup();
    s["normal_load_N"] = 5.0;  // as prepared
    s["shear_speed_m_per_s"] = 0.1;
    s["record_steps"] = 100;  // 0.05 mm of travel
    s["records"] = 15;
    return s;
}

inline Outcome shear_curve_run(const json& s, const json& initial) {
    ShearBox box;
    ServoController servo;
    Simulation sim =
        shear_box_simulation(s, initial.at("particles"), initial.at("lid_height_m"), s.at("normal_load_N"), box, servo);
    // interval sums of the wall forces, read at the start of each step (the
    // forces of the step before), as the protocol's recorder
    std::vector<double> sum(5, 0.0);
    long samples = 0;
    sim.add_controller([&](Simulation& m) {
        const double f[5] = {box.shear_force(m), box.lid_shear_force(m), box.lower_shear_force(m),
                             m.walls[static_cast<std::size_t>(box.bottom())].force.x(), box.normal_force(m)};
        for (int k = 0; k < 5; ++k) sum[static_cast<std::size_t>(k)] += f[k];
        ++samples;
    });
    sim.initialize();
    const double lid0 = box.lid_height(sim);
    box.set_shear_velocity(sim, s.at("shear_speed_m_per_s"));
    Table curve;
    curve.columns = {"displacement_m", "ring_shear_force_N", "lid_shear_force_N", "lower_ring_force_N",
                     "bottom_shear_force_N", "normal_force_N", "lid_displacement_m"};
    curve.per_column = true;
    const auto n = s.at("record_steps").get<std::uint64_t>();
    for (int r = 1; r <= s.at("records").get<int>(); ++r) {
        std::fill(sum.begin(), sum.end(), 0.0);
        samples = 0;
        sim.run(n);
        std::vector<double> row = {box.offset(sim)};
        for (double x : sum) row.push_back(x / static_cast<double>(samples));
        row.push_back(box.lid_height(sim) - lid0);
        curve.add(r, row);
    }
    Outcome o;
    o.tables["curve"] = curve;
    add_state_tables(o, sim);
    return o;
}

// ---- the cases, documents, comparison ----------------------------------------

inline const std::vector<Case>& cases() {
    static const std::vector<Case> c = {
        {"bonded_block",
         "A 3 x 3 x 4 block of bonded spheres (parallel bonds, Hertz-Mindlin, EPSD) dropped spinning on a plane: "
         "the floor's reaction and the bonds broken every `sample_every` steps through the impact, and after "
         "`steps` steps the state, the bonds' loads and the ones that broke (when, in which mode).",
         1e-9, bonded_block_setup, bonded_block_initial, bonded_block_run},
        {"linear_settle",
         "settle_small's set-up and initial state with the linear law (linear normal and tangential springs, "
         "EPSD rolling, restitution damping), after `steps` steps.",
         1e-9, linear_settle_setup, linear_settle_initial, linear_settle_run},
        {"servo_lid",
         "84 spheres settled in a small ring shear box under 5 N (the stored initial state and lid height); "
         "the servo (gain, velocity filter and cap) drives the lid to `normal_load_N`: the lid sampled every "
         "`sample_every` steps, the state after `steps` steps.",
         1e-8, servo_lid_setup, shear_box_initial, servo_lid_run},
        {"shear_curve",
         "The servo_lid initial state, the servo holding `normal_load_N` while the upper ring (and the lid) "
         "moves at `shear_speed_m_per_s`: the interval means of the wall forces and the lid's displacement "
         "every `record_steps` steps, and the state at the end.",
         1e-8, shear_curve_setup, shear_box_initial, shear_curve_run},
    };
    return c;
}

// Largest |a - b| / scale over a table, scale as the comparison takes it.
inline double table_difference(const Table& a, const json& ref_rows, bool per_column) {
    const std::size_t nc = a.columns.size();
    std::vector<double> scale(nc, 0.0);
    double all = 0.0;
    for (const json& row : ref_rows)
        for (std::size_t c = 0; c < nc; ++c) {
            scale[c] = std::max(scale[c], std::abs(row.at(c + 1).get<double>()));
            all = std::max(all, scale[c]);
        }
    double worst = 0.0;
    for (std::size_t k = 0; k < ref_rows.size() && k < a.rows.size(); ++k)
        for (std::size_t c = 0; c < nc; ++c) {
            const double s = per_column ? scale[c] : all;
            const double d = std::abs(a.rows[k].at(c + 1).get<double>() - ref_rows[k].at(c + 1).get<double>());
            worst = std::max(worst, s > 0.0 ? d / s : (d > 0.0 ? INFINITY : 0.0));
        }
    return worst;
}

// The largest change of each table when the height z of the first sphere
// moves by one ulp: how strongly the run amplifies round-off.
inline json ulp_sensitivity(const Case& c, const json& setup, const json& initial, const Outcome& ref) {
    json moved = initial;
    const double z = moved["particles"][0][4].get<double>();
    moved["particles"][0][4] = std::nextafter(z, std::numeric_limits<double>::infinity());
    const Outcome o = c.run(setup, moved);
    json out = json::object();
    for (const auto& [name, t] : ref.tables) {
        const auto it = o.tables.find(name);
        out[name] = it == o.tables.end() || it->second.rows.size() != t.rows.size()
                        ? json(nullptr)
                        : json(table_difference(it->second, t.rows, t.per_column));
    }
    out["exact_values_unchanged"] = o.exact == ref.exact;
    return out;
}

inline json table_json(const Table& t) {
    return {{"columns", t.columns}, {"scale", t.per_column ? "column" : "table"}, {"rows", t.rows}};
}

// The reference document of a fresh run of a case's set-up.
inline json case_document(const Case& c) {
    const json setup = c.setup();
    const json initial = c.initial(setup);
    const Outcome o = c.run(setup, initial);
    json doc;
    doc["description"] = "Golden regression case " + c.name + ": " + c.description +
                         " Regenerate only with scripts/regen_golden.sh; see data/golden/README.md.";
    doc["shearlab_version"] = SHEARLAB_VERSION;
    doc["epsilon"] = c.epsilon;
    doc["comparison"] =
        "|a - a_ref| <= epsilon * max |a_ref| over the table (scale: table) or over the column (scale: column)";
    doc["setup"] = setup;
    doc["particles_columns"] = particle_columns();
    doc["initial"] = initial;
    doc["exact"] = o.exact;
    json tables = json::object();
    for (const auto& [name, t] : o.tables) tables[name] = table_json(t);
    doc["tables"] = tables;
    doc["ulp_sensitivity"] = ulp_sensitivity(c, setup, initial, o);
    return doc;
}

inline const Case* find_case(const std::string& name) {
    for (const Case& c : cases())
        if (c.name == name) return &c;
    return nullptr;
}

}  // namespace shearlab::golden
