#include "study/protocol/packing.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <limits>
#include <stdexcept>

#include "core/timestep.hpp"
#include "study/io/json_reader.hpp"
#include "study/io/output.hpp"
#include "study/io/progress.hpp"
#include "study/protocol/radius_expansion.hpp"

namespace shearlab {

namespace {

constexpr std::uint64_t k_fnv_basis = 1469598103934665603ULL;

// FNV-1a over bytes, continuing from `h`.
std::uint64_t fnv1a(const char* data, std::size_t n, std::uint64_t h = k_fnv_basis) {
    for (std::size_t q = 0; q < n; ++q) {
        h ^= static_cast<unsigned char>(data[q]);
        h *= 1099511628211ULL;
    }
    return h;
}
std::uint64_t fnv1a(const std::string& s) { return fnv1a(s.data(), s.size()); }


nlohmann::json radius_json(const RadiusSpec& r) {
    nlohmann::json j;
    j["kind"] = r.kind == RadiusSpec::Kind::constant ? "constant" : r.kind == RadiusSpec::Kind::uniform ? "uniform" : "discrete";
    j["min_m"] = r.min;
    j["max_m"] = r.max;
    j["values_m"] = r.values;
    j["weights"] = r.weights;
    return j;
}

nlohmann::json box_json(const ShearBoxSpec& b) {
    return {{"shape", b.shape == ShearBoxSpec::Shape::cylinder ? "cylinder" : "square"},
            {"width_m", b.width},
            {"ring_height_m", b.ring_height},
            {"upper_ring_height_m", b.upper_ring_height},
            {"gap_m", b.gap},
            {"wall_thickness_m", b.wall_thickness}};
}

std::int64_t particle_count(const ShearCase& c) {
    if (c.sample.preparation.method == SamplePreparation::Method::radius_expansion) return radius_expansion_count(c);
    if (c.sample.count) return *c.sample.count;
    const double v = c.sample.radius.mean_volume();
    return static_cast<std::int64_t>(std::llround(*c.sample.height * sample_area(c.box) * c.sample.solid_fraction_guess / v));
}

nlohmann::json material_json(const Material& m) {
    return {{"shear_modulus_Pa", m.shear_modulus}, {"poisson_ratio", m.poisson_ratio},
            {"density_kg_per_m3", m.density}};
}

// Every field of the interaction, the linear law's stiffnesses included.
// The rolling damping only when set, so that the keys of packings settled
// before it existed (always without it) stay the same.
nlohmann::json interaction_json(const InteractionProps& p) {
    nlohmann::json j = {{"restitution", p.restitution},
                        {"friction", p.friction},
                        {"rolling_friction", p.rolling_friction},
                        {"normal_stiffness_N_per_m", p.normal_stiffness},
                        {"tangential_stiffness_N_per_m", p.tangential_stiffness}};
    if (p.rolling_damping != 0.0) j["rolling_damping"] = p.rolling_damping;
    return j;
}

// The packing is settled with the case's contact law and friction (they shape
// the packing) but with the protocol's reference elastic material, so sweeps
// of shear modulus, Poisson ratio, density, bonds and load share one packing.
// The key holds everything the settling used: the law, every particle, ring
// and plate property as the settling simulation resolves it (case_materials:
// the plates default to the rings), and the engine (revision, version, build).
// `c.material` must already be the settling material.
nlohmann::json settling_key(const ShearCase& c, std::int64_t count) {
    const Material plate = c.plate_material.value_or(Material{"plate", c.wall_material.shear_modulus,
                                                              c.wall_material.poisson_ratio,
                                                              c.wall_material.density});
    nlohmann::json key = {{"format", k_packing_revision},
            {"version", SHEARLAB_VERSION},
            {"engine_build", engine_build_id()},
            {"box", box_json(c.box)},
            {"radius", radius_json(c.sample.radius)},
            {"count", count},
            {"seed", c.sample.seed},
            {"time_step_s", c.protocol.time_step},
            {"settle_speed_m_per_s", c.protocol.settle_speed},
            {"settle_check_every_s", c.protocol.settle_check_every},
            {"settle_damping", c.protocol.settle_damping},
            {"settle_rayleigh_fraction", c.protocol.settle_rayleigh_fraction},
            {"settling", {{"law", {{"normal", c.law.normal}, {"tangential", c.law.tangential}, {"rolling", c.law.rolling}}},
                          {"particle", material_json(c.material)},
                          {"contact", interaction_json(c.contact)},
                          {"ring", material_json(c.wall_material)},
                          {"ring_contact", interaction_json(c.wall_contact)},
                          {"plate", material_json(plate)},
                          {"plate_contact", interaction_json(c.plate_contact.value_or(c.wall_contact))}}}};
    // A gravity deposit keeps the key it always had (its packings stay valid);
    // any other preparation adds every parameter it uses.
    const SamplePreparation& p = c.sample.preparation;
    if (p.method == SamplePreparation::Method::radius_expansion)
        key["preparation"] = {{"method", "radius_expansion"},
                              {"height_m", *c.sample.height},
                              {"target_solid_fraction", p.target_solid_fraction},
                              {"friction", p.friction},
                              {"damping", p.damping},
                              {"tolerance", p.tolerance},
                              {"max_overlap", p.max_overlap}};
    return key;
}

void write_packing(const std::string& path, const std::vector<SphereRow>& rows) {
    AtomicFile f(path);
    f.stream() << "id radius x y z\n";
    char buf[160];
    for (const SphereRow& r : rows) {
        std::snprintf(buf, sizeof buf, "%lld %.17g %.17g %.17g %.17g\n", static_cast<long long>(r.id), r.radius,
                      r.x.x(), r.x.y(), r.x.z());
        f.stream() << buf;
    }
    f.commit();
}

// The case as it is settled: the protocol's reference elastic material.
ShearCase settling_case(const ShearCase& run_case) {
    ShearCase c = run_case;
    c.material = run_case.protocol.settle_material;
    c.material.name = run_case.material.name;
    if (run_case.protocol.settle_friction) c.contact.friction = *run_case.protocol.settle_friction;
    if (run_case.protocol.settle_rolling_friction) c.contact.rolling_friction = *run_case.protocol.settle_rolling_friction;
    return c;
}


// Generates `count` spheres in the box and settles them under gravity (the
// settling case `c`); returns the active ones at rest and records the
// settling's counts and time in `info`.
std::vector<SphereRow> settle_sample(const ShearCase& c, std::int64_t count, bool quiet, nlohmann::json& info) {
    Progress progress(quiet);
    // Generation region: tall enough for random sequential insertion at a
    // solid fraction of 0.3 (RSA jams near 0.38).
    const double v_solid = static_cast<double>(count) * c.sample.radius.mean_volume();
    const double region_h = std::max(v_solid / (0.3 * sample_area(c.box)), 4.0 * c.sample.radius.max);
    const double lid_h = region_h + 2.0 * c.sample.radius.max;
    ShearBox box;
    Simulation sim = make_box_simulation(c, box, lid_h);
    std::vector<SphereRow> rows = generate_spheres(sample_generation(c, region_h, count), {}, sim.walls);
    sim.particles.reserve(rows.size());
    for (std::size_t i = 0; i < rows.size(); ++i)
        sim.particles.add(static_cast<std::int64_t>(i + 1), 0, rows[i].radius, c.material.density, rows[i].x);
    double r_min = c.sample.radius.max;
    for (const SphereRow& r : rows) r_min = std::min(r_min, r.radius);
    set_case_time_step(sim, c, settling_time_step(c, r_min), "settling");
    sim.local_damping = c.protocol.settle_damping;
    sim.sort_particles_spatially();  // neighbours close in memory, each thread's block compact in space
    sim.initialize();
    // Settled: the fastest particle is slower than settle_speed, checked every
    // settle_check_every once the particles have had time to fall.
    const double t_fall = 2.0 * std::sqrt(2.0 * region_h / k_gravity);
    const auto chunk = static_cast<std::uint64_t>(std::max(1.0, std::round(c.protocol.settle_check_every / sim.dt())));
    progress.start_stage("settle");
    bool settled = false;
    double vmax = 0.0;
    std::size_t lost_settling = 0;
    while (sim.time() < c.protocol.settle_max_time) {
        sim.run(chunk);
        lost_settling += remove_lost(sim, box, 2.0 * c.sample.radius.max);
        vmax = sim.particles.max_speed();
        char d[96];
        std::snprintf(d, sizeof d, "max speed %.3g mm/s (target %.3g)", vmax * 1e3, c.protocol.settle_speed * 1e3);
        progress.update(sim.steps(), sim.time(), sim.time() / c.protocol.settle_max_time, d);
        if (sim.time() >= t_fall && vmax < c.protocol.settle_speed) {
            settled = true;
            break;
        }
    }
    if (!settled) {
        std::size_t fast = 0;
        for (std::size_t i = 0; i < sim.particles.size(); ++i)
            if (sim.particles.v[i].squaredNorm() > sim.particles.v[fast].squaredNorm()) fast = i;
        const Vec3 xf = sim.particles.x[fast] * 1e3;
        char msg[480];
        std::snprintf(msg, sizeof msg,
                      "%s: /protocol/settle_max_time: the sample did not settle within %.3g s (fastest particle "
                      "%.3g mm/s, id %lld, radius %.2f mm, at (%.1f, %.1f, %.1f) mm; target /protocol/settle_speed "
                      "%.3g mm/s); raise settle_max_time or settle_speed",
                      c.file.c_str(), c.protocol.settle_max_time, vmax * 1e3,
                      static_cast<long long>(sim.particles.id[fast]), sim.particles.radius[fast] * 1e3, xf.x(), xf.y(),
                      xf.z(), c.protocol.settle_speed * 1e3);
        throw std::runtime_error(msg);
    }
    std::vector<SphereRow> out;
    for (std::size_t i = 0; i < sim.particles.size(); ++i)
        if (sim.particles.active[i])
            out.push_back({sim.particles.id[i], sim.particles.radius[i], sim.particles.x[i]});
    char d[128];
    std::snprintf(d, sizeof d, "%zu particles, top %.2f mm, max speed %.3g mm/s", out.size(),
                  top_of(sim.particles) * 1e3, vmax * 1e3);
    progress.finish_stage(d);
    info["source"] = "settled";
    info["particles_generated"] = rows.size();
    info["particles_lost_settling"] = lost_settling;
    info["settle_time_s"] = sim.time();
    info["settle_steps"] = sim.steps();
    return out;
}

}  // namespace

std::string json_hash(const nlohmann::json& value) {
    char hex[17];
    std::snprintf(hex, sizeof hex, "%016llx", static_cast<unsigned long long>(fnv1a(value.dump())));
    return hex;
}

const std::string& engine_build_id() {
    static const std::string id = [] {
        std::ifstream in("/proc/self/exe", std::ios::binary);
        if (!in) return std::string(SHEARLAB_VERSION);
        std::uint64_t h = k_fnv_basis;
        std::vector<char> buf(1 << 16);
        while (in.read(buf.data(), static_cast<std::streamsize>(buf.size())) || in.gcount() > 0)
            h = fnv1a(buf.data(), static_cast<std::size_t>(in.gcount()), h);
        char hex[17];
        std::snprintf(hex, sizeof hex, "%016llx", static_cast<unsigned long long>(h));
        return std::string(hex);
    }();
    return id;
}

nlohmann::json packing_key(const ShearCase& run_case) {
    const ShearCase c = settling_case(run_case);
    return settling_key(c, particle_count(c));
}

double settling_time_step(const ShearCase& c, double r_min) {
    const double f = c.protocol.settle_rayleigh_fraction;
    if (!(f > 0.0) || !(r_min > 0.0)) return c.protocol.time_step;
    const double t_r = rayleigh_time_step(r_min, c.material.density, c.material.shear_modulus, c.material.poisson_ratio);
    return std::max(c.protocol.time_step, f * t_r);
}

void set_case_time_step(Simulation& sim, const ShearCase& c, double dt, const std::string& stage) {
    try {
        sim.set_time_step(dt);
    } catch (const std::invalid_argument&) {
        double r_min = std::numeric_limits<double>::infinity();
        for (const double r : sim.particles.radius) r_min = std::min(r_min, r);
        const Material& m = c.material;
        throw SpecError(c.file, "/protocol/time_step",
                        "the " + stage + " step " + format_number(dt, 6) + " s exceeds the Rayleigh step " +
                            format_number(sim.time_step_report().rayleigh, 6) + " s of the smallest sphere present (radius " +
                            format_number(r_min * 1e3, 6) + " mm; shear_modulus " + format_number(m.shear_modulus, 6) +
                            " Pa, density " + format_number(m.density, 6) + " kg/m^3, poisson_ratio " +
                            format_number(m.poisson_ratio, 6) +
                            "); use a smaller /protocol/time_step, or {\"rayleigh_fraction\": f} with f <= 0.5");
    }
}

std::string packing_hash(const ShearCase& run_case) { return json_hash(packing_key(run_case)); }

std::vector<SphereRow> settled_packing(const ShearCase& run_case, const std::string& cache_dir, bool quiet,
                                       nlohmann::json& info) {
    const ShearCase c = settling_case(run_case);
    const std::int64_t count = particle_count(c);
    const nlohmann::json key = settling_key(c, count);
    const std::string hex = json_hash(key);
    info["key"] = key;
    info["hash"] = hex;
    std::string cache_file;
    if (!cache_dir.empty()) {
        cache_file = (std::filesystem::path(cache_dir) / (std::string("packing_") + hex + ".txt")).string();
        if (std::filesystem::exists(cache_file)) {
            info["source"] = "cache";
            info["file"] = cache_file;
            return read_sphere_file(cache_file);
        }
    }
    std::vector<SphereRow> out = c.sample.preparation.method == SamplePreparation::Method::radius_expansion
                                     ? prepare_by_radius_expansion(c, quiet, info)
                                     : settle_sample(c, count, quiet, info);
    if (!cache_file.empty()) {
        std::filesystem::create_directories(cache_dir);
        write_packing(cache_file, out);
        AtomicFile meta(cache_file + ".json");
        meta.stream() << info.dump(2) << "\n";
        meta.commit();
        info["file"] = cache_file;
    }
    return out;
}

Simulation make_box_simulation(const ShearCase& c, ShearBox& box, double lid_height) {
    Simulation sim;
    sim.materials = case_materials(c);
    sim.set_contact_model(make_contact_model(c.law));
    sim.gravity = Vec3(0, 0, -k_gravity);
    box.install(sim, c.box, lid_height);
    return sim;
}

std::size_t remove_lost(Simulation& sim, const ShearBox& box, double margin) {
    const double off = box.offset(sim);
    std::size_t gone = 0;
    for (std::size_t i = 0; i < sim.particles.size(); ++i)
        // the lid's face above the particle: a tilted lid stands higher on one side
        if (sim.particles.active[i] &&
            !box.contains(sim.particles.x[i], off, box.lid_height_at(sim, sim.particles.x[i]), margin)) {
            sim.particles.active[i] = 0;
            sim.particles.v[i].setZero();
            ++gone;
        }
    if (gone) sim.rebuild();
    return gone;
}

double top_of(const Particles& p) {
    double top = 0.0;
    for (std::size_t i = 0; i < p.size(); ++i)
        if (p.active[i]) top = std::max(top, p.x[i].z() + p.radius[i]);
    return top;
}

GenerateSpec sample_generation(const ShearCase& c, double height, std::int64_t count) {
    GenerateSpec g;
    g.file = c.file;
    g.path = "/sample";
    g.material = c.material.name;
    g.radius = c.sample.radius;
    if (c.box.shape == ShearBoxSpec::Shape::cylinder) {
        g.region.kind = RegionSpec::Kind::cylinder;
        g.region.centre = Vec3::Zero();
        g.region.radius = 0.5 * c.box.width;
    } else {
        g.region.kind = RegionSpec::Kind::box;
        g.region.min = Vec3(-0.5 * c.box.width, -0.5 * c.box.width, 0.0);
        g.region.max = Vec3(0.5 * c.box.width, 0.5 * c.box.width, height);
    }
    g.region.zmin = 0.0;
    g.region.zmax = height;
    g.count = count;
    g.seed = c.sample.seed;
    return g;
}

}  // namespace shearlab
