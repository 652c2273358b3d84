#include "study/io/scene.hpp"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <filesystem>
#include <limits>
#include <map>

namespace shearlab {

namespace {

std::string fmt(double x) { return format_number(x, 6); }

// Material name -> index, failing at the key with the list of known names.
int material_index(const std::vector<Material>& mats, const JsonReader& r, std::string_view key) {
    const std::string name = r.string(key);
    for (std::size_t i = 0; i < mats.size(); ++i)
        if (mats[i].name == name) return static_cast<int>(i);
    std::string known;
    for (const auto& m : mats) known += (known.empty() ? "" : ", ") + m.name;
    r.at(key).fail_expected("the name of a material in /materials (" + (known.empty() ? "none defined" : known) + ")");
}

Material read_material(const JsonReader& r) {
    r.only_keys({"name", "shear_modulus", "poisson_ratio", "density"});
    Material m;
    m.name = r.string("name");
    m.shear_modulus = r.number("shear_modulus", Range::positive(), "Pa");
    m.poisson_ratio = r.number("poisson_ratio", Range::open(-1.0, 0.5), "-");
    m.density = r.number("density", Range::positive(), "kg/m^3");
    return m;
}

InteractionSpec read_interaction(const JsonReader& r, const std::vector<Material>& mats) {
    r.only_keys({"materials", "restitution", "friction", "rolling_friction", "rolling_damping", "normal_stiffness",
                 "tangential_stiffness"});
    InteractionSpec s;
    s.path = r.path();
    const JsonReader names = r.at("materials");
    const auto e = names.elements();
    if (e.size() != 2) names.fail_expected("an array of 2 material names [a, b]");
    auto index_of = [&](const JsonReader& n) {
        const std::string name = n.as_string();
        for (std::size_t i = 0; i < mats.size(); ++i)
            if (mats[i].name == name) return static_cast<int>(i);
        std::string known;
        for (const auto& m : mats) known += (known.empty() ? "" : ", ") + m.name;
        n.fail_expected("the name of a material in /materials (" + (known.empty() ? "none defined" : known) + ")");
    };
    s.a = index_of(e[0]);
    s.b = index_of(e[1]);
    s.props.restitution = r.number("restitution", Range::open_closed(0.0, 1.0), "-");
    s.props.friction = r.number("friction", Range::non_negative(), "-");
    s.props.rolling_friction = r.number_or("rolling_friction", 0.0, Range::non_negative(), "-");
    s.props.rolling_damping = r.number_or("rolling_damping", 0.0, Range::closed(0.0, 1.0), "-");
    s.has_normal_stiffness = r.has("normal_stiffness");
    s.has_tangential_stiffness = r.has("tangential_stiffness");
    s.props.normal_stiffness = r.number_or("normal_stiffness", 0.0, Range::positive(), "N/m");
    s.props.tangential_stiffness = r.number_or("tangential_stiffness", 0.0, Range::positive(), "N/m");
    return s;
}

ParticleSpec read_particle(const JsonReader& r, const std::vector<Material>& mats) {
    r.only_keys({"id", "material", "radius", "position", "velocity", "angular_velocity", "fixed"});
    ParticleSpec p;
    p.path = r.path();
    if (r.has("id")) p.id = r.integer("id", std::numeric_limits<std::int64_t>::min() / 2,
                                      std::numeric_limits<std::int64_t>::max() / 2);
    p.material = material_index(mats, r, "material");
    p.radius = r.number("radius", Range::positive(), "m");
    p.x = r.vec3("position", "m");
    p.v = r.vec3_or("velocity", Vec3::Zero(), "m/s");
    p.omega = r.vec3_or("angular_velocity", Vec3::Zero(), "rad/s");
    p.fixed = r.boolean_or("fixed", false);
    return p;
}

Wall read_wall(const JsonReader& r, const std::vector<Material>& mats) {
    r.require_object();
    const std::string type = r.choice("type", {"plane", "plate", "cylinder"});
    std::vector<std::string> keys{"name", "type", "material", "velocity", "angular_velocity", "reach"};
    if (type == "plane") keys.insert(keys.end(), {"point", "normal"});
    if (type == "plate") keys.insert(keys.end(), {"centre", "normal", "u_axis", "length_u", "length_w"});
    if (type == "cylinder") keys.insert(keys.end(), {"centre", "axis", "radius", "inside", "axial_min", "axial_max"});
    r.only_keys(keys);
    const std::string name = r.string("name");
    for (char c : name)
        if (!(std::isalnum(static_cast<unsigned char>(c)) || c == '_' || c == '-'))
            r.at("name").fail_expected("a name of letters, digits, '_' or '-' (it names CSV columns)");
    const int mat = material_index(mats, r, "material");
    Wall w;
    try {
        if (type == "plane") {
            w = make_plane(name, mat, r.vec3("point", "m"), r.vec3("normal", "-"));
        } else if (type == "plate") {
            w = make_plate(name, mat, r.vec3("centre", "m"), r.vec3("normal", "-"), r.vec3("u_axis", "-"),
                           r.number("length_u", Range::positive(), "m"), r.number("length_w", Range::positive(), "m"));
        } else {
            const double inf = std::numeric_limits<double>::infinity();
            const double a0 = r.number_or("axial_min", -inf, Range::any(), "m");
            const double a1 = r.number_or("axial_max", inf, Range::any(), "m");
            if (!(a1 > a0)) r.at("axial_max").fail_expected("a number > axial_min = " + fmt(a0) + " (m)");
            w = make_cylinder(name, mat, r.vec3("centre", "m"), r.vec3_or("axis", Vec3::UnitZ(), "-"),
                              r.number("radius", Range::positive(), "m"), r.boolean_or("inside", true), a0, a1);
        }
    } catch (const std::invalid_argument& e) {
        r.fail(std::string("expected a valid ") + type + " wall, got: " + e.what());
    }
    w.velocity = r.vec3_or("velocity", Vec3::Zero(), "m/s");
    w.angular_velocity = r.vec3_or("angular_velocity", Vec3::Zero(), "rad/s");
    w.reach = r.number_or("reach", 0.0, Range::non_negative(), "m");
    if (w.turning() && !(w.reach > 0.0))
        r.fail("reach", "expected the largest distance from the wall's origin at which a particle can touch it, "
                        "> 0 m (needed when angular_velocity is not zero), got " +
                            (r.has("reach") ? fmt(w.reach) : std::string("none")));
    return w;
}

Domain read_domain(const JsonReader& r) {
    r.only_keys({"min", "max", "periodic"});
    Domain d;
    d.lo = r.vec3("min", "m");
    d.hi = r.vec3("max", "m");
    for (int a = 0; a < 3; ++a)
        if (!(d.hi[a] > d.lo[a])) r.at("max").fail_expected("max > min on every axis (m)");
    if (r.has("periodic")) {
        const JsonReader p = r.at("periodic");
        const auto e = p.elements();
        if (e.size() != 3) p.fail_expected("an array of 3 booleans [x, y, z]");
        for (std::size_t a = 0; a < 3; ++a) d.periodic[a] = e[a].as_boolean();
    }
    return d;
}

void read_particles(const JsonReader& r, SceneSpec& s) {
    if (r.json().is_array()) {  // shorthand: an explicit list
        for (const JsonReader& e : r.elements()) s.particles.push_back(read_particle(e, s.materials));
        return;
    }
    r.only_keys({"list", "file", "generate"});
    for (const JsonReader& e : r.array_or_empty("list")) s.particles.push_back(read_particle(e, s.materials));
    if (r.has("file")) {
        const JsonReader f = r.at("file");
        f.only_keys({"path", "material", "velocity"});
        ParticleFileSpec p;
        p.path = f.path();
        p.filename = f.string("path");
        const std::filesystem::path scene_dir = std::filesystem::path(s.file).parent_path();
        const std::filesystem::path fp(p.filename);
        p.resolved = fp.is_absolute() || scene_dir.empty() ? fp.string() : (scene_dir / fp).string();
        p.material = material_index(s.materials, f, "material");
        p.velocity = f.vec3_or("velocity", Vec3::Zero(), "m/s");
        if (!std::filesystem::is_regular_file(p.resolved))
            f.fail("path", "expected an existing particle file, got '" + p.filename + "' (looked for '" +
                                       p.resolved + "': no such file)");
        s.files.push_back(p);
    }
    for (const JsonReader& e : r.array_or_empty("generate")) {
        s.generate.push_back(read_generate_spec(e));
        s.generate_material.push_back(material_index(s.materials, e, "material"));
    }
}

}  // namespace

std::uint64_t RunPlan::total_steps() const {
    std::uint64_t n = 0;
    for (const auto& st : stages) n += st.steps;
    return n;
}

SceneSpec parse_scene(const nlohmann::json& j, const std::string& file) {
    const JsonReader root(j, file);
    root.only_keys({"description", "materials", "interactions", "contact_law", "particles", "walls", "domain",
                    "gravity", "time_step", "skin", "stages", "outputs", "bonds", "max_initial_overlap",
                    "max_steps"});
    SceneSpec s;
    s.file = file;
    s.description = root.has("description") ? root.string("description") : "";

    for (const JsonReader& e : root.array("materials", 1)) {
        s.materials.push_back(read_material(e));
        for (std::size_t k = 0; k + 1 < s.materials.size(); ++k)
            if (s.materials[k].name == s.materials.back().name)
                e.fail("name", "expected a material name not used before, got '" + s.materials.back().name +
                                           "' twice");
    }
    for (const JsonReader& e : root.array("interactions", 1)) {
        s.interactions.push_back(read_interaction(e, s.materials));
        const auto& n = s.interactions.back();
        for (std::size_t k = 0; k + 1 < s.interactions.size(); ++k) {
            const auto& o = s.interactions[k];
            if ((o.a == n.a && o.b == n.b) || (o.a == n.b && o.b == n.a))
                e.fail("materials", "expected a material pair not defined before, got the pair of " + o.path + " again");
        }
    }

    if (root.has("contact_law")) {
        const JsonReader c = root.at("contact_law");
        c.only_keys({"normal", "tangential", "rolling"});
        s.law.normal = c.choice_or("normal", s.law.normal, {"hertz", "linear"});
        s.law.tangential = c.choice_or("tangential", s.law.tangential, {"mindlin", "linear"});
        s.law.rolling = c.choice_or("rolling", s.law.rolling, {"none", "constant_torque", "epsd"});
        try {
            (void)make_contact_model(s.law);
        } catch (const std::invalid_argument& e) {
            c.fail(std::string("expected a compiled contact law, got ") + e.what());
        }
    }
    // The linear sub-models take their stiffness from the interaction.
    for (std::size_t k = 0; k < s.interactions.size(); ++k) {
        const auto& in = s.interactions[k];
        const JsonReader e(j.at("interactions").at(k), file, in.path);
        if (s.law.normal == "linear" && !in.has_normal_stiffness)
            e.fail("normal_stiffness", "expected a number > 0 (N/m) because contact_law.normal is linear, got nothing");
        if (s.law.tangential == "linear" && !in.has_tangential_stiffness)
            e.fail("tangential_stiffness",
                   "expected a number > 0 (N/m) because contact_law.tangential is linear, got nothing");
    }

    if (!root.has("particles")) root.fail("particles", "expected a particle list or {list, file, generate}, got nothing (required key is missing)");
    read_particles(root.at("particles"), s);

    for (const JsonReader& e : root.array_or_empty("walls")) {
        s.walls.push_back(read_wall(e, s.materials));
        for (std::size_t k = 0; k + 1 < s.walls.size(); ++k)
            if (s.walls[k].name == s.walls.back().name)
                e.fail("name", "expected a wall name not used before, got '" + s.walls.back().name + "' twice");
    }
    if (root.has("domain")) s.domain = read_domain(root.at("domain"));
    s.gravity = root.vec3_or("gravity", Vec3::Zero(), "m/s^2");
    if (root.has("skin")) s.skin = root.number("skin", Range::positive(), "m");
    s.max_initial_overlap = root.number_or("max_initial_overlap", s.max_initial_overlap, Range::closed(0.0, 0.5),
                                           "of the smaller radius");
    s.max_steps = root.number_or("max_steps", s.max_steps, Range::positive(), "steps");

    {
        const JsonReader t = root.at("time_step");
        t.only_keys({"fixed", "rayleigh_fraction", "allow_above_rayleigh"});
        s.time_step.allow_above_rayleigh = t.boolean_or("allow_above_rayleigh", false);
        if (t.one_of_keys({"fixed", "rayleigh_fraction"}) == "fixed") {
            s.time_step.fixed = t.number("fixed", Range::positive(), "s");
        } else {
            const Range r = s.time_step.allow_above_rayleigh ? Range::positive() : Range::open_closed(0.0, 1.0);
            s.time_step.rayleigh_fraction = t.number("rayleigh_fraction", r, "-");
        }
    }

    const auto stages = root.array("stages", 1);
    for (std::size_t k = 0; k < stages.size(); ++k) {
        const JsonReader& e = stages[k];
        e.only_keys({"name", "duration", "steps"});
        StageSpec st;
        st.name = e.string_or("name", "stage" + std::to_string(k));
        if (e.one_of_keys({"duration", "steps"}) == "duration") st.duration = e.number("duration", Range::positive(), "s");
        else st.steps = e.integer("steps", 1, std::numeric_limits<std::int64_t>::max() / 2);
        s.stages.push_back(st);
    }

    if (root.has("outputs")) {
        const JsonReader o = root.at("outputs");
        o.only_keys({"time_series_every", "snapshot_every", "vtk", "csv"});
        const std::int64_t big = std::numeric_limits<std::int64_t>::max() / 2;
        s.outputs.time_series_every = o.integer_or("time_series_every", s.outputs.time_series_every, 0, big);
        s.outputs.snapshot_every = o.integer_or("snapshot_every", s.outputs.snapshot_every, 0, big);
        s.outputs.vtk = o.boolean_or("vtk", s.outputs.vtk);
        s.outputs.csv = o.boolean_or("csv", s.outputs.csv);
    }
    if (root.has("bonds")) {
        MaterialTable names;
        for (const Material& m : s.materials) (void)names.add(m);
        s.bonds = read_bond_parameters(root.at("bonds"), names);
    }
    return s;
}

namespace {

// Every material pair that can meet needs an interaction (said with a path,
// before Simulation::initialize would say it without one).
void check_interactions(const SceneSpec& s, const Simulation& sim) {
    std::vector<char> present(s.materials.size(), 0);
    for (const auto& p : s.particles) present[static_cast<std::size_t>(p.material)] = 1;
    for (const auto& f : s.files) present[static_cast<std::size_t>(f.material)] = 1;
    for (int m : s.generate_material) present[static_cast<std::size_t>(m)] = 1;
    const JsonReader root(nlohmann::json::object(), s.file);
    for (std::size_t a = 0; a < present.size(); ++a) {
        if (!present[a]) continue;
        for (std::size_t b = a; b < present.size(); ++b)
            if (present[b] && !sim.materials.has_interaction(static_cast<int>(a), static_cast<int>(b)))
                root.fail("interactions", "expected an interaction for the particle materials '" + s.materials[a].name +
                                              "' and '" + s.materials[b].name + "', got none");
        for (const Wall& w : s.walls)
            if (!sim.materials.has_interaction(static_cast<int>(a), w.material))
                root.fail("interactions", "expected an interaction for particle material '" + s.materials[a].name +
                                              "' and wall '" + w.name + "' (material '" +
                                              s.materials[static_cast<std::size_t>(w.material)].name + "'), got none");
    }
}

// The particles of a scene in input order (the explicit list, then the files,
// then the generated blocks), each with where it was given (for messages).
struct ParticleRows {
    std::vector<SphereRow> rows;
    std::vector<std::string> path;
    std::vector<int> material;
    std::vector<Vec3> v, w;
    std::vector<char> fixed, has_id;
};

ParticleRows collect_particles(const SceneSpec& s, const JsonReader& root) {
    ParticleRows pr;
    std::vector<SphereRow>& rows = pr.rows;
    std::vector<std::string>& row_path = pr.path;
    std::vector<int>& row_mat = pr.material;
    std::vector<Vec3>& row_v = pr.v;
    std::vector<Vec3>& row_w = pr.w;
    std::vector<char>& row_fixed = pr.fixed;
    std::vector<char>& row_has_id = pr.has_id;
    for (const auto& p : s.particles) {
        rows.push_back({p.id.value_or(0), p.radius, p.x});
        row_path.push_back(p.path + (p.id ? "/id" : ""));
        row_mat.push_back(p.material);
        row_v.push_back(p.v);
        row_w.push_back(p.omega);
        row_fixed.push_back(p.fixed);
        row_has_id.push_back(p.id.has_value());
    }
    for (const auto& f : s.files) {
        std::vector<SphereRow> in;
        try {
            in = read_sphere_file(f.resolved);
        } catch (const std::runtime_error& e) {
            throw SpecError(s.file, f.path + "/path", std::string("expected a valid particle file, got: ") + e.what());
        }
        for (const auto& r : in) {
            rows.push_back(r);
            row_path.push_back(f.path + "/path (file '" + f.filename + "', id " + std::to_string(r.id) + ")");
            row_mat.push_back(f.material);
            row_v.push_back(f.velocity);
            row_w.push_back(Vec3::Zero());
            row_fixed.push_back(0);
            row_has_id.push_back(1);
        }
    }
    for (std::size_t g = 0; g < s.generate.size(); ++g) {
        const auto made = generate_spheres(s.generate[g], rows, s.walls);
        for (const auto& r : made) {
            rows.push_back(r);
            row_path.push_back(s.generate[g].path);
            row_mat.push_back(s.generate_material[g]);
            row_v.push_back(s.generate[g].velocity);
            row_w.push_back(Vec3::Zero());
            row_fixed.push_back(0);
            row_has_id.push_back(0);
        }
    }
    if (rows.empty()) root.fail("particles", "expected at least one particle, got none");

    // ids: given ids are kept (and must be unique), the rest count up from the largest.
    std::int64_t next = 1;
    std::map<std::int64_t, std::size_t> seen;
    for (std::size_t k = 0; k < rows.size(); ++k) {
        if (!row_has_id[k]) continue;
        const auto [it, fresh] = seen.emplace(rows[k].id, k);
        if (!fresh)
            throw SpecError(s.file, row_path[k], "expected a unique particle id, got " + std::to_string(rows[k].id) +
                                                     " already used by " + row_path[it->second]);
        next = std::max(next, rows[k].id + 1);
    }
    for (std::size_t k = 0; k < rows.size(); ++k)
        if (!row_has_id[k]) rows[k].id = next++;

    return pr;
}

void add_particles(const SceneSpec& s, const ParticleRows& pr, Simulation& sim) {
    const std::vector<SphereRow>& rows = pr.rows;
    const std::vector<int>& row_mat = pr.material;
    sim.particles.reserve(rows.size());
    for (std::size_t k = 0; k < rows.size(); ++k) {
        const Material& m = s.materials[static_cast<std::size_t>(row_mat[k])];
        const std::size_t i = sim.particles.add(rows[k].id, row_mat[k], rows[k].radius, m.density, rows[k].x, pr.v[k],
                                                pr.w[k]);
        sim.particles.fixed[i] = static_cast<std::uint8_t>(pr.fixed[k]);
    }

}

// The time step, with the Rayleigh step of the particles present.
void set_scene_time_step(const SceneSpec& s, Scene& out) {
    Simulation& sim = out.sim;
    if (s.time_step.fixed) {
        out.time_step_mode = "fixed";
        try {
            sim.set_time_step(*s.time_step.fixed, s.time_step.allow_above_rayleigh);
        } catch (const std::invalid_argument&) {
            const TimeStepReport r = sim.time_step_report();
            throw SpecError(s.file, "/time_step/fixed",
                            "expected a step <= the Rayleigh step " + fmt(r.rayleigh) +
                                " s (or allow_above_rayleigh: true), got " + fmt(*s.time_step.fixed) + " s (" +
                                fmt(*s.time_step.fixed / r.rayleigh) + " of it)");
        }
    } else {
        out.time_step_mode = "rayleigh_fraction";
        sim.set_time_step(1.0, true);
        const double t_r = sim.time_step_report().rayleigh;
        sim.set_time_step(*s.time_step.rayleigh_fraction * t_r, true);
    }

}

// Stages in steps: a duration becomes the nearest whole number of steps at or
// above it (at least one).
RunPlan plan_stages(const SceneSpec& s, const Simulation& sim) {
    RunPlan plan;
    plan.outputs = s.outputs;
    for (std::size_t k = 0; k < s.stages.size(); ++k) {
        StagePlan p;
        p.name = s.stages[k].name;
        if (s.stages[k].steps) {
            p.steps = static_cast<std::uint64_t>(*s.stages[k].steps);
        } else {
            const double n = *s.stages[k].duration / sim.dt();
            if (n > 1e15)
                throw SpecError(s.file, "/stages/" + std::to_string(k) + "/duration",
                                "expected a duration of at most 1e15 steps, got " + fmt(n) + " steps");
            p.steps = static_cast<std::uint64_t>(std::max(1.0, std::ceil(n * (1.0 - 1e-12))));
        }
        plan.stages.push_back(p);
        if (static_cast<double>(plan.total_steps()) > s.max_steps)
            throw SpecError(s.file, "/stages/" + std::to_string(k) + (s.stages[k].steps ? "/steps" : "/duration"),
                            "the stages up to this one take " + fmt(static_cast<double>(plan.total_steps())) +
                                " steps (time step " + fmt(sim.dt()) + " s), above the bound /max_steps = " +
                                fmt(s.max_steps) + " steps; set /max_steps higher to run it anyway");
    }
    return plan;
}

}  // namespace

Scene build_scene(const SceneSpec& s) {
    Scene out;
    out.spec = s;
    Simulation& sim = out.sim;
    for (const Material& m : s.materials) (void)sim.materials.add(m);
    for (const InteractionSpec& in : s.interactions) sim.materials.set_interaction(in.a, in.b, in.props);
    sim.set_contact_model(make_contact_model(s.law));
    sim.walls = s.walls;
    if (s.domain) sim.domain = *s.domain;
    sim.gravity = s.gravity;
    if (s.skin) sim.skin = *s.skin;

    const JsonReader root(nlohmann::json::object(), s.file);
    check_interactions(s, sim);
    const ParticleRows rows = collect_particles(s, root);
    add_particles(s, rows, sim);
    set_scene_time_step(s, out);
    out.plan = plan_stages(s, sim);
    if (s.bonds) {
        try {
            out.bonds = make_bond_model(*s.bonds, sim.materials);
        } catch (const std::invalid_argument& e) {
            throw SpecError(s.file, "/bonds", e.what());
        }
        attach_bonds(sim, out.bonds, s.bonds->bond_time);
    }
    return out;
}

Scene load_scene(const std::string& path) { return build_scene(parse_scene(load_json_file(path), path)); }

}  // namespace shearlab
