#include "study/verify/bench.hpp"

#include <chrono>
#include <fstream>
#include <random>
#include <sstream>
#include <stdexcept>
#include <vector>

#include "contact/registry.hpp"
#include "core/exec/parallel.hpp"

namespace shearlab {

namespace {

struct Sphere {
    std::int64_t id;
    double r;
    Vec3 x;
};

std::vector<Sphere> read_packing(const std::string& path) {
    std::ifstream in(path);
    if (!in) throw std::runtime_error(path + ": cannot open packing file");
    std::vector<Sphere> out;
    std::string line;
    int lineno = 0;
    while (std::getline(in, line)) {
        ++lineno;
        if (line.empty() || line[0] == '#' || line.rfind("ITEM", 0) == 0) continue;
        std::istringstream ss(line);
        Sphere s{};
        if (!(ss >> s.id >> s.r >> s.x[0] >> s.x[1] >> s.x[2])) continue;  // header counts, box bounds
        if (!(s.r > 0.0)) throw std::runtime_error(path + ":" + std::to_string(lineno) + ": radius must be > 0 m");
        out.push_back(s);
    }
    if (out.empty()) throw std::runtime_error(path + ": no particles found (expected lines 'id radius x y z')");
    return out;
}

}  // namespace

Simulation make_bench_simulation(const BenchOptions& o) {
    Simulation sim;
    Material soil{"soil", 1.488e7, 0.25, 1800.0};
    const int m = sim.materials.add(soil);
    InteractionProps ip;
    ip.restitution = 0.5;
    ip.friction = 0.5;
    sim.materials.set_interaction(m, m, ip);
    sim.gravity = Vec3(0, 0, -9.81);
    sim.skin = 0.665e-3;
    sim.set_contact_model(make_contact_model(LawSpec{}));

    std::vector<Sphere> spheres;
    if (!o.packing.empty()) spheres = read_packing(o.packing);
    if (o.case_name == "small") {
        sim.walls.push_back(make_plane("bottom", m, Vec3::Zero(), Vec3::UnitZ()));
        sim.walls.push_back(make_cylinder("cylinder", m, Vec3::Zero(), Vec3::UnitZ(), 0.030, true,
                                          -std::numeric_limits<double>::infinity(),
                                          std::numeric_limits<double>::infinity()));
    } else if (o.case_name == "20k" || o.case_name == "100k") {
        const int reps = o.case_name == "100k" ? 5 : 1;
        const double L = 0.238;
        sim.domain.lo = Vec3(-0.5 * L, -0.5 * L, -0.001);
        sim.domain.hi = Vec3(-0.5 * L + reps * L, 0.5 * L, 1.0);
        sim.domain.periodic = {true, true, false};
        sim.walls.push_back(make_plane("bottom", m, Vec3::Zero(), Vec3::UnitZ()));
        if (reps > 1) {
            std::vector<Sphere> rep;
            rep.reserve(spheres.size() * reps);
            for (int r = 0; r < reps; ++r)
                for (const Sphere& s : spheres)
                    rep.push_back({s.id + r * 1000000, s.r, s.x + Vec3(r * L, 0, 0)});
            spheres = std::move(rep);
        }
    } else {
        throw std::invalid_argument("bench case must be small, 20k or 100k (got '" + o.case_name + "')");
    }
    if (spheres.empty()) throw std::invalid_argument("bench needs --packing FILE (see ../shared/peers)");
    sim.particles.reserve(spheres.size());
    for (const Sphere& s : spheres) sim.particles.add(s.id, m, s.r, soil.density, s.x);
    sim.set_time_step(5e-6);
    sim.sort_particles_spatially();  // as LIGGGHTS sorts atoms (atom_modify sort)
    return sim;
}

BenchResult run_bench(const BenchOptions& o) {
    set_thread_count(o.threads);
    Simulation sim = make_bench_simulation(o);
    if (o.parallel_threshold >= 0) sim.parallel_threshold = static_cast<std::size_t>(o.parallel_threshold);
    sim.health.enabled = o.checks;
    BenchResult r;
    r.case_name = o.case_name;
    r.threads = o.threads;
    r.steps = o.steps ? o.steps : (o.case_name == "small" ? 20000 : o.case_name == "20k" ? 5000 : 1000);
    sim.initialize();
    r.particles = sim.particles.size();
    r.kinetic_energy_start = sim.particles.kinetic_energy();
    const auto t0 = std::chrono::steady_clock::now();
    sim.run(r.steps);
    const auto t1 = std::chrono::steady_clock::now();
    r.seconds = std::chrono::duration<double>(t1 - t0).count();
    r.particle_steps_per_s = static_cast<double>(r.particles) * static_cast<double>(r.steps) / r.seconds;
    r.contacts_per_particle = 2.0 * static_cast<double>(sim.contact_model().pair_contacts()) /
                              static_cast<double>(r.particles);
    r.kinetic_energy_end = sim.particles.kinetic_energy();
    r.rebuilds = sim.rebuilds();
    return r;
}

}  // namespace shearlab
