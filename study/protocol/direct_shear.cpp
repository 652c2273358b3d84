#include "study/protocol/direct_shear.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <memory>
#include <sstream>
#include <stdexcept>

#include "study/io/bond_output.hpp"
#include "study/io/bond_parameters.hpp"
#include "core/exec/parallel.hpp"
#include "core/simulation.hpp"
#include "study/io/output.hpp"
#include "study/io/progress.hpp"
#include "study/io/json_reader.hpp"

namespace shearlab {

namespace {

constexpr double k_g = 9.81;  // m/s^2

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

// The build that settles: a hash of the running executable (Linux
// /proc/self/exe), so a packing settled by another build of the engine, whose
// arithmetic may differ in the last bits (and a settled packing is chaotic in
// them), is never taken for this build's. Where the executable cannot be
// read, the version string stands in.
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
    if (c.sample.count) return *c.sample.count;
    const double v = c.sample.radius.mean_volume();
    return static_cast<std::int64_t>(std::llround(*c.sample.height * sample_area(c.box) * c.sample.solid_fraction_guess / v));
}

nlohmann::json material_json(const Material& m) {
    return {{"shear_modulus_Pa", m.shear_modulus}, {"poisson_ratio", m.poisson_ratio},
            {"density_kg_per_m3", m.density}};
}

// Every field of the interaction, the linear law's stiffnesses included.
nlohmann::json interaction_json(const InteractionProps& p) {
    return {{"restitution", p.restitution},
            {"friction", p.friction},
            {"rolling_friction", p.rolling_friction},
            {"normal_stiffness_N_per_m", p.normal_stiffness},
            {"tangential_stiffness_N_per_m", p.tangential_stiffness}};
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
    return {{"format", k_packing_revision},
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
            {"settling", {{"law", {{"normal", c.law.normal}, {"tangential", c.law.tangential}, {"rolling", c.law.rolling}}},
                          {"particle", material_json(c.material)},
                          {"contact", interaction_json(c.contact)},
                          {"ring", material_json(c.wall_material)},
                          {"ring_contact", interaction_json(c.wall_contact)},
                          {"plate", material_json(plate)},
                          {"plate_contact", interaction_json(c.plate_contact.value_or(c.wall_contact))}}}};
}

// A simulation of the case's box with the case's materials and law.
Simulation make_box_simulation(const ShearCase& c, ShearBox& box, double lid_height) {
    Simulation sim;
    sim.materials = case_materials(c);
    sim.set_contact_model(make_contact_model(c.law));
    sim.gravity = Vec3(0, 0, -k_g);
    box.install(sim, c.box, lid_height);
    return sim;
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

// Removes (deactivates) the particles that left the box; returns how many.
std::size_t remove_lost(Simulation& sim, const ShearBox& box, double margin) {
    const double off = box.offset(sim), lid_z = box.lid_height(sim);
    std::size_t gone = 0;
    for (std::size_t i = 0; i < sim.particles.size(); ++i)
        if (sim.particles.active[i] && !box.contains(sim.particles.x[i], off, lid_z, margin)) {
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

}  // namespace

namespace {
// The case as it is settled: the protocol's reference elastic material.
ShearCase settling_case(const ShearCase& run_case) {
    ShearCase c = run_case;
    c.material = run_case.protocol.settle_material;
    c.material.name = run_case.material.name;
    if (run_case.protocol.settle_friction) c.contact.friction = *run_case.protocol.settle_friction;
    if (run_case.protocol.settle_rolling_friction) c.contact.rolling_friction = *run_case.protocol.settle_rolling_friction;
    return c;
}

std::string hash_of(const nlohmann::json& key) {
    char hex[17];
    std::snprintf(hex, sizeof hex, "%016llx", static_cast<unsigned long long>(fnv1a(key.dump())));
    return hex;
}
}  // namespace

nlohmann::json packing_key(const ShearCase& run_case) {
    const ShearCase c = settling_case(run_case);
    return settling_key(c, particle_count(c));
}

std::string packing_hash(const ShearCase& run_case) { return hash_of(packing_key(run_case)); }

std::vector<SphereRow> settled_packing(const ShearCase& run_case, const ShearRunOptions& o, nlohmann::json& info) {
    const ShearCase c = settling_case(run_case);
    const std::int64_t count = particle_count(c);
    const nlohmann::json key = settling_key(c, count);
    const std::string hex = hash_of(key);
    info["key"] = key;
    info["hash"] = hex;
    std::string cache_file;
    if (!o.cache_dir.empty()) {
        cache_file = (std::filesystem::path(o.cache_dir) / (std::string("packing_") + hex + ".txt")).string();
        if (std::filesystem::exists(cache_file)) {
            info["source"] = "cache";
            info["file"] = cache_file;
            return read_sphere_file(cache_file);
        }
    }
    Progress progress(o.quiet);
    // Generation region: tall enough for random sequential insertion at a
    // solid fraction of 0.3 (RSA jams near 0.38).
    const double v_solid = static_cast<double>(count) * c.sample.radius.mean_volume();
    const double region_h = std::max(v_solid / (0.3 * sample_area(c.box)), 4.0 * c.sample.radius.max);
    const double lid_h = region_h + 2.0 * c.sample.radius.max;
    ShearBox box;
    Simulation sim = make_box_simulation(c, box, lid_h);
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
        g.region.max = Vec3(0.5 * c.box.width, 0.5 * c.box.width, region_h);
    }
    g.region.zmin = 0.0;
    g.region.zmax = region_h;
    g.count = count;
    g.seed = c.sample.seed;
    std::vector<SphereRow> rows = generate_spheres(g, {}, sim.walls);
    sim.particles.reserve(rows.size());
    for (std::size_t i = 0; i < rows.size(); ++i)
        sim.particles.add(static_cast<std::int64_t>(i + 1), 0, rows[i].radius, c.material.density, rows[i].x);
    sim.set_time_step(c.protocol.time_step);
    sim.local_damping = c.protocol.settle_damping;
    sim.initialize();
    // Settled: the fastest particle is slower than settle_speed, checked every
    // settle_check_every once the particles have had time to fall.
    const double t_fall = 2.0 * std::sqrt(2.0 * region_h / k_g);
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
    if (!cache_file.empty()) {
        std::filesystem::create_directories(o.cache_dir);
        write_packing(cache_file, out);
        AtomicFile meta(cache_file + ".json");
        meta.stream() << info.dump(2) << "\n";
        meta.commit();
        info["file"] = cache_file;
    }
    return out;
}

void write_curve_csv(const std::string& path, const std::vector<CurvePoint>& curve) {
    AtomicFile f(path);
    f.stream() << "shear_displacement_mm,shear_force_N,normal_force_N,vertical_displacement_mm,bonds_intact,"
                  "bonds_broken,time_s,lid_shear_force_N,lower_ring_force_N,particles_lost,ring_shear_force_N,"
                  "bottom_shear_force_N,lid_tilt_moment_N_m\n";
    char buf[400];
    for (const CurvePoint& p : curve) {
        std::snprintf(buf, sizeof buf, "%.6f,%.6g,%.6g,%.6f,%zu,%zu,%.7g,%.6g,%.6g,%zu,%.6g,%.6g,%.6g\n",
                      p.displacement * 1e3, p.shear_force, p.normal_force, p.lid_displacement * 1e3, p.bonds_intact,
                      p.bonds_broken, p.time, p.lid_shear_force, p.lower_ring_force, p.lost, p.ring_shear_force,
                      p.bottom_shear_force, p.lid_tilt_moment);
        f.stream() << buf;
    }
    f.commit();
}

namespace {

// The wall forces of the last force evaluation (N; horizontal ones along the
// shear direction x): the upper ring's and the lid's resistance to the shear
// motion, the x force on the lower ring and on the bottom plate, the upward
// force on the lid, and the lid's moment about its centre line along y (N m).
struct WallForces {
    double ring = 0.0, lid = 0.0, lower = 0.0, bottom = 0.0, normal = 0.0, lid_moment = 0.0;
    static WallForces of(const ShearBox& box, const Simulation& s) {
        const Wall& lid_wall = s.walls[static_cast<std::size_t>(box.lid())];
        return {box.shear_force(s),
                box.lid_shear_force(s),
                box.lower_shear_force(s),
                s.walls[static_cast<std::size_t>(box.bottom())].force.x(),
                box.normal_force(s),
                lid_wall.torque.y()};
    }
    WallForces& operator+=(const WallForces& o) {
        ring += o.ring;
        lid += o.lid;
        lower += o.lower;
        bottom += o.bottom;
        normal += o.normal;
        lid_moment += o.lid_moment;
        return *this;
    }
    [[nodiscard]] WallForces scaled(double k) const {
        return {ring * k, lid * k, lower * k, bottom * k, normal * k, lid_moment * k};
    }
};

// Sums of WallForces over the steps of an interval, for its means.
struct IntervalSums {
    WallForces sum;
    long samples = 0;
    void add(const WallForces& f) {
        sum += f;
        ++samples;
    }
    void reset() { *this = IntervalSums{}; }
    [[nodiscard]] WallForces mean() const { return sum.scaled(1.0 / static_cast<double>(std::max(1L, samples))); }
};

// Per-step state shared by the servo controller and the recorder.
struct LoadState {
    ServoController servo;
    double target = 0.0;
    bool servo_on = false;
    // interval sums of the wall forces (read at the start of each step: the
    // forces of the step before)
    IntervalSums interval;
};

// Where the load cell's force acts, from the contacts of one step: the x
// force of the sample on the upper ring (its resistance, N) split by the half
// of the ring (rear: behind the ring's centre, the face that pushes the
// sample; front: ahead of it, the leading face) and by the part of the wall
// (side: the inner face, contact normal within 60 degrees of horizontal; rim:
// the ring's bottom end face and edge, which ride over the lower half as the
// offset opens), and the lid's share. The x force of the sample on the lower
// ring is split the same way (its centre at x = 0; its rim is the top end face
// and edge, under the upper half at the front as the offset opens).
struct BoundarySplit {
    double displacement = 0.0;  // m
    double rear_side = 0.0, front_side = 0.0, rear_rim = 0.0, front_rim = 0.0, lid = 0.0;
    double lower_rear_side = 0.0, lower_front_side = 0.0, lower_rear_rim = 0.0, lower_front_rim = 0.0;
    [[nodiscard]] double total() const { return rear_side + front_side + rear_rim + front_rim + lid; }
    [[nodiscard]] double lower_total() const {
        return lower_rear_side + lower_front_side + lower_rear_rim + lower_front_rim;
    }
};

// Needs the contacts of the last step recorded (record_contacts).
BoundarySplit boundary_split(const Simulation& sim, const ShearBox& box) {
    BoundarySplit b;
    b.displacement = box.offset(sim);
    std::vector<char> part(sim.walls.size(), 0);  // 1 upper ring, 2 lower ring
    for (int w : box.upper_walls()) part[static_cast<std::size_t>(w)] = 1;
    for (int w : box.lower_walls()) part[static_cast<std::size_t>(w)] = 2;
    const double centre = box.offset(sim);  // the ring's centre sits at x = offset
    sim.contact_model().for_each_contact(sim.pair_list(), [&](const ContactRecord& r) {
        if (r.j >= 0) return;
        const auto w = static_cast<std::size_t>(-1 - r.j);
        const double fx = r.force_on_i.x();  // the wall's resistance gains what pushes the particle along +x
        if (static_cast<int>(w) == box.lid()) {
            b.lid += fx;
            return;
        }
        if (!part[w]) return;
        const auto i = static_cast<std::size_t>(r.i);
        double dist = 0.0;
        Vec3 n = Vec3::UnitX();
        (void)sim.walls[w].closest(sim.particles.x[i], sim.particles.radius[i], dist, n);
        const bool rim = std::abs(n.z()) > 0.5;
        if (part[w] == 1) {
            const bool front = sim.particles.x[i].x() > centre;
            (rim ? (front ? b.front_rim : b.rear_rim) : (front ? b.front_side : b.rear_side)) += fx;
        } else {  // the lower ring: the x force the sample exerts on it
            const bool front = sim.particles.x[i].x() > 0.0;
            (rim ? (front ? b.lower_front_rim : b.lower_rear_rim) : (front ? b.lower_front_side : b.lower_rear_side)) -=
                fx;
        }
    });
    return b;
}

void write_boundary_csv(const std::string& path, const std::vector<BoundarySplit>& rows) {
    AtomicFile f(path);
    f.stream() << "shear_displacement_mm,ring_rear_side_N,ring_front_side_N,ring_rear_rim_N,ring_front_rim_N,lid_N,"
                  "total_N,lower_rear_side_N,lower_front_side_N,lower_rear_rim_N,lower_front_rim_N,lower_total_N\n";
    char buf[384];
    for (const BoundarySplit& b : rows) {
        std::snprintf(buf, sizeof buf, "%.6f,%.6g,%.6g,%.6g,%.6g,%.6g,%.6g,%.6g,%.6g,%.6g,%.6g,%.6g\n",
                      b.displacement * 1e3, b.rear_side, b.front_side, b.rear_rim, b.front_rim, b.lid, b.total(),
                      b.lower_rear_side, b.lower_front_side, b.lower_rear_rim, b.lower_front_rim, b.lower_total());
        f.stream() << buf;
    }
    f.commit();
}

// The shares of the mean load-cell force over the records from `from` m of
// displacement on, and the lid's mean moment and the eccentricity of its
// normal force there.
nlohmann::json late_boundary_summary(const std::vector<BoundarySplit>& rows, const std::vector<CurvePoint>& curve,
                                     double from) {
    BoundarySplit m;
    std::size_t n = 0;
    for (const BoundarySplit& b : rows)
        if (b.displacement >= from) {
            m.rear_side += b.rear_side;
            m.front_side += b.front_side;
            m.rear_rim += b.rear_rim;
            m.front_rim += b.front_rim;
            m.lid += b.lid;
            m.lower_rear_side += b.lower_rear_side;
            m.lower_front_side += b.lower_front_side;
            m.lower_rear_rim += b.lower_rear_rim;
            m.lower_front_rim += b.lower_front_rim;
            ++n;
        }
    double moment = 0.0, normal = 0.0;
    std::size_t nc = 0;
    for (const CurvePoint& p : curve)
        if (p.displacement >= from) {
            moment += p.lid_tilt_moment;
            normal += p.normal_force;
            ++nc;
        }
    nlohmann::json j;
    j["from_mm"] = from * 1e3;
    j["records"] = n;
    if (n == 0 || nc == 0) return j;
    const double t = m.total();
    auto share = [&](double x) { return t != 0.0 ? nlohmann::json(x / t) : nlohmann::json(nullptr); };
    j["mean_total_N"] = t / static_cast<double>(n);
    j["share_ring_rear_side"] = share(m.rear_side);
    j["share_ring_front_side"] = share(m.front_side);
    j["share_ring_rear_rim"] = share(m.rear_rim);
    j["share_ring_front_rim"] = share(m.front_rim);
    j["share_lid"] = share(m.lid);
    const double tl = m.lower_total();
    auto lower_share = [&](double x) { return tl != 0.0 ? nlohmann::json(x / tl) : nlohmann::json(nullptr); };
    j["mean_lower_total_N"] = tl / static_cast<double>(n);
    j["lower_share_rear_side"] = lower_share(m.lower_rear_side);
    j["lower_share_front_side"] = lower_share(m.lower_front_side);
    j["lower_share_rear_rim"] = lower_share(m.lower_rear_rim);
    j["lower_share_front_rim"] = lower_share(m.lower_front_rim);
    j["lid_tilt_moment_N_m"] = moment / static_cast<double>(nc);
    // where the lid's normal force acts, relative to its centre (> 0: ahead)
    j["lid_normal_eccentricity_mm"] = normal != 0.0 ? nlohmann::json(-moment / normal * 1e3) : nlohmann::json(nullptr);
    return j;
}

double interp_at(const std::vector<CurvePoint>& c, double x) {
    for (std::size_t i = 1; i < c.size(); ++i)
        if (c[i].displacement >= x) {
            const double t = (x - c[i - 1].displacement) / (c[i].displacement - c[i - 1].displacement);
            return c[i - 1].shear_force + t * (c[i].shear_force - c[i - 1].shear_force);
        }
    return std::nan("");
}

nlohmann::json finite_or_null(double x) { return std::isfinite(x) ? nlohmann::json(x) : nlohmann::json(nullptr); }

}  // namespace

ShearResult run_direct_shear(const ShearCase& c, const ShearRunOptions& o) {
    const auto wall0 = std::chrono::steady_clock::now();
    set_thread_count(o.threads);
    Progress progress(o.quiet);
    for (const std::string& w : c.warnings)
        if (!o.quiet) std::fprintf(stderr, "warning: %s: %s\n", c.file.c_str(), w.c_str());
    nlohmann::json packing_info;
    const std::vector<SphereRow> rows = settled_packing(c, o, packing_info);

    // --- the run's own simulation, from the settled positions at rest -------
    double top = 0.0, rmax = 0.0;
    for (const SphereRow& r : rows) {
        top = std::max(top, r.x.z() + r.radius);
        rmax = std::max(rmax, r.radius);
    }
    const double box_top = c.box.ring_height + c.box.gap + c.box.upper_ring_height;
    if (top > box_top)
        throw std::runtime_error(c.file + ": /sample: the settled sample (top " + format_number(top * 1e3, 6) +
                                 " mm) does not fit in the box (top of the upper ring " + format_number(box_top * 1e3, 6) +
                                 " mm); lower /sample/height or /sample/count");
    if (top < c.box.ring_height + c.box.gap + 2.0 * rmax)
        throw std::runtime_error(c.file + ": /sample: the settled sample (top " + format_number(top * 1e3, 6) +
                                 " mm) does not reach one particle diameter above the shear plane; raise /sample/height or /sample/count");
    ShearBox box;
    Simulation sim = make_box_simulation(c, box, top + 2.0 * rmax);
    sim.particles.reserve(rows.size());
    for (const SphereRow& r : rows) sim.particles.add(r.id, 0, r.radius, c.material.density, r.x);
    double sample_mass = 0.0;  // kg, for the horizontal momentum bound of the force balance
    for (const double m : sim.particles.mass) sample_mass += m;
    sim.set_time_step(c.protocol.time_step);
    sim.initialize();
    const TimeStepReport ts = sim.time_step_report();

    progress.start_stage("re-equilibrate");
    const auto n_eq = static_cast<std::uint64_t>(std::llround(c.protocol.reequilibrate_time / sim.dt()));
    std::size_t lost = 0;  // particles that left the box (removed and counted)
    for (std::uint64_t s = 0; s < n_eq; ++s) {
        sim.step();
        if ((s & 255) == 255) lost += remove_lost(sim, box, 2.0 * rmax);
        if ((s & 1023) == 0)
            progress.update(sim.steps(), sim.time(), static_cast<double>(s) / static_cast<double>(n_eq), "");
    }
    progress.finish_stage("max speed " + format_number(sim.particles.max_speed() * 1e3, 6) + " mm/s");

    std::shared_ptr<BondModel> bonds;
    if (c.bonded) {
        bonds = make_bond_model(c.bonds, sim.materials);
        attach_bonds(sim, bonds, sim.time());
    }

    // --- lid and servo --------------------------------------------------------
    auto st = std::make_shared<LoadState>();
    st->servo = c.protocol.servo;
    st->target = c.protocol.normal_load;
    const double dt = sim.dt();
    sim.add_controller([st, &box, dt](Simulation& s) {
        st->interval.add(WallForces::of(box, s));
        if (st->servo_on) {
            const double v = st->servo.step(box.normal_force(s), st->target, box.lid_stiffness(s), dt);
            box.set_lid_velocity(s, -v);
        }
    });
    const double lid_start = top_of(sim.particles) + 0.25 * rmax;
    sim.walls[static_cast<std::size_t>(box.lid())].origin.z() = lid_start;
    sim.rebuild();

    progress.start_stage("load");
    st->servo_on = true;
    const double F0 = c.protocol.normal_load;
    double held = 0.0;
    // the wall forces over the hold window (the steps since the lid force last
    // left the tolerance band): the loaded state, the curve's first point
    IntervalSums hold;
    const double t_load0 = sim.time();
    bool loaded = false;
    while (sim.time() - t_load0 < c.protocol.load_max_time) {
        sim.step();
        const double F = box.normal_force(sim);
        if (std::abs(F - F0) < c.protocol.load_tolerance * F0) {
            held += dt;
            hold.add(WallForces::of(box, sim));
        } else {
            held = 0.0;
            hold.reset();
        }
        if ((sim.steps() & 255) == 0) lost += remove_lost(sim, box, 2.0 * rmax);
        if ((sim.steps() & 1023) == 0) {
            char d[96];
            std::snprintf(d, sizeof d, "lid force %.1f N (target %.1f N)", F, F0);
            progress.update(sim.steps(), sim.time(), (sim.time() - t_load0) / c.protocol.load_max_time, d);
        }
        if (held >= c.protocol.load_hold_time) {
            loaded = true;
            break;
        }
    }
    if (!loaded)
        throw std::runtime_error(c.file + ": /protocol/load_max_time: the lid force did not settle within " +
                                 format_number(c.protocol.load_tolerance * 100, 6) + " % of " + format_number(F0, 6) +
                                 " N in " + format_number(c.protocol.load_max_time, 6) + " s (last " +
                                 format_number(box.normal_force(sim), 6) + " N); raise load_max_time or check the servo");
    progress.finish_stage("lid force " + format_number(box.normal_force(sim), 6) + " N at height " +
                          format_number(box.lid_height(sim) * 1e3, 6) + " mm");

    // --- shear ----------------------------------------------------------------
    const double lid_ref = box.lid_height(sim);
    box.set_shear_velocity(sim, c.protocol.shear_speed);
    if (o.shear_parallel_threshold) sim.parallel_threshold = *o.shear_parallel_threshold;
    progress.start_stage("shear");
    ShearResult res;
    double dev_max = 0.0;  // largest |F - F0| / F0 of the interval means during shearing
    const auto steps_per_record =
        static_cast<std::uint64_t>(std::max(1.0, std::round(c.protocol.record_every / (c.protocol.shear_speed * dt))));
    const auto n_records =
        static_cast<std::uint64_t>(std::llround(c.protocol.max_displacement / c.protocol.record_every));
    const std::uint64_t shear_step0 = sim.steps();
    const double t_shear0 = sim.time();
    auto record = [&](const IntervalSums& sums) {
        CurvePoint p;
        p.displacement = box.offset(sim);
        const WallForces m = sums.mean();
        // the load cell holds the upper ring, and the lid sits in the ring
        // and rides with it: the cell measures both (docs/shear_protocol.md)
        p.shear_force = m.ring + m.lid;
        p.ring_shear_force = m.ring;
        p.lid_shear_force = m.lid;
        p.lower_ring_force = m.lower;
        p.bottom_shear_force = m.bottom;
        p.normal_force = m.normal;
        p.lid_tilt_moment = m.lid_moment;
        p.lid_displacement = box.lid_height(sim) - lid_ref;
        if (bonds) {
            p.bonds_intact = bonds->counts().intact;
            p.bonds_broken = bonds->counts().broken;
        }
        p.lost = lost;
        p.active = static_cast<std::size_t>(std::count(sim.particles.active.begin(), sim.particles.active.end(), 1));
        p.time = sim.time() - t_shear0;
        res.curve.push_back(p);
    };
    record(hold);  // displacement 0: the loaded state, means over the hold window
    std::vector<BoundarySplit> boundary;
    for (std::uint64_t r = 0; r < n_records; ++r) {
        st->interval.reset();
        // the interval's last step with its contacts kept, for the boundary
        // split (the same arithmetic: run(n) is n steps, bit for bit)
        sim.run(steps_per_record - 1);
        sim.contact_model().record_contacts(true);
        sim.step();
        boundary.push_back(boundary_split(sim, box));
        sim.contact_model().record_contacts(false);
        // particles that left the box are removed and counted
        const double off = box.offset(sim);
        lost += remove_lost(sim, box, 2.0 * rmax);
        record(st->interval);
        dev_max = std::max(dev_max, std::abs(res.curve.back().normal_force - F0) / F0);
        char d[128];
        std::snprintf(d, sizeof d, "shear %.2f / %.2f mm  force %.1f N", off * 1e3, c.protocol.max_displacement * 1e3,
                      res.curve.back().shear_force);
        progress.update(sim.steps(), sim.time(), static_cast<double>(r + 1) / static_cast<double>(n_records), d);
    }
    progress.finish_stage(std::to_string(res.curve.size()) + " points");

    // --- summary ----------------------------------------------------------------
    std::size_t ipk = 0;
    for (std::size_t i = 0; i < res.curve.size(); ++i)
        if (res.curve[i].shear_force > res.curve[ipk].shear_force) ipk = i;
    const double grad_range = std::min(5e-4, c.protocol.max_displacement);
    const double f_grad = interp_at(res.curve, grad_range);
    nlohmann::json s;
    s["peak_shear_force_N"] = res.curve[ipk].shear_force;
    s["displacement_at_peak_mm"] = res.curve[ipk].displacement * 1e3;
    s["initial_gradient_N_per_mm"] = finite_or_null((f_grad - res.curve.front().shear_force) / (grad_range * 1e3));
    s["initial_gradient_range_mm"] = {0.0, grad_range * 1e3};
    s["force_at_10mm_N"] = finite_or_null(interp_at(res.curve, 0.010));
    s["final_vertical_displacement_mm"] = res.curve.back().lid_displacement * 1e3;
    s["normal_force_target_N"] = F0;
    s["normal_force_max_deviation_pct"] = dev_max * 100.0;
    s["particles"] = sim.particles.size();
    s["sample_mass_kg"] = sample_mass;
    s["particles_lost"] = lost;
    s["particles_in_packing"] = rows.size();
    s["particles_active_at_end"] =
        static_cast<std::size_t>(std::count(sim.particles.active.begin(), sim.particles.active.end(), 1));
    if (bonds) {
        const BondCounts bc = bonds->counts();
        s["bonds"] = {{"total", bc.total}, {"intact", bc.intact}, {"broken", bc.broken},
                      {"broken_tension", bc.broken_tension}, {"broken_shear", bc.broken_shear}};
    } else {
        s["bonds"] = {{"total", 0}, {"intact", 0}, {"broken", 0}, {"broken_tension", 0}, {"broken_shear", 0}};
    }
    s["steps"] = sim.steps();
    s["shear_steps"] = sim.steps() - shear_step0;
    s["time_step_s"] = ts.dt;
    s["rayleigh_time_step_s"] = ts.rayleigh;
    s["rayleigh_fraction"] = ts.fraction;
    s["sample_top_before_load_mm"] = top * 1e3;
    s["lid_height_at_shear_start_mm"] = lid_ref * 1e3;
    s["threads"] = o.threads;
    s["version"] = SHEARLAB_VERSION;
    s["packing"] = packing_info;
    // A sample squashed below the shear plane (very soft particles under a
    // high load) leaves the upper ring empty: the curve then measures only
    // lid friction, not the shear strength of the sample.
    std::vector<std::string> warnings = c.warnings;
    double lid_min = lid_ref;
    for (const CurvePoint& p : res.curve) lid_min = std::min(lid_min, lid_ref + p.lid_displacement);
    s["lowest_lid_height_mm"] = lid_min * 1e3;
    if (lid_min <= box.shear_plane()) {
        warnings.push_back("the lid came down to " + format_number(lid_min * 1e3, 4) + " mm, at or below the shear plane (" +
                           format_number(box.shear_plane() * 1e3, 4) +
                           " mm): the sample does not reach into the upper ring, so the shear force is not the "
                           "sample's shear resistance");
        if (!o.quiet) std::fprintf(stderr, "warning: %s\n", warnings.back().c_str());
    }
    s["warnings"] = warnings;
    // the boundaries late in the test: the last fifth of the travel
    s["boundary_late"] = late_boundary_summary(boundary, res.curve, 0.8 * c.protocol.max_displacement);
    s["input"] = c.resolved;
    s["wall_time_s"] = std::chrono::duration<double>(std::chrono::steady_clock::now() - wall0).count();
    res.summary = s;

    if (!o.out_dir.empty()) {
        std::filesystem::create_directories(o.out_dir);
        write_curve_csv((std::filesystem::path(o.out_dir) / "curve.csv").string(), res.curve);
        write_boundary_csv((std::filesystem::path(o.out_dir) / "boundary.csv").string(), boundary);
        if (bonds) write_csv_break_events((std::filesystem::path(o.out_dir) / "bond_breaks.csv").string(), *bonds);
        if (o.vtk) {
            write_vtk_particles((std::filesystem::path(o.out_dir) / "particles_final.vtk").string(), sim.particles, sim.time());
            if (bonds)
                write_vtk_bonds((std::filesystem::path(o.out_dir) / "bonds_final.vtk").string(), sim.particles,
                                sim.domain, *bonds, sim.time());
        }
        AtomicFile f((std::filesystem::path(o.out_dir) / "summary.json").string());
        f.stream() << s.dump(2) << "\n";
        f.commit();
    }
    return res;
}

}  // namespace shearlab
