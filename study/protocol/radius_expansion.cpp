#include "study/protocol/radius_expansion.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <numbers>
#include <stdexcept>
#include <string>

#include "study/io/progress.hpp"
#include "study/protocol/packing.hpp"

namespace shearlab {

namespace {

constexpr double k_insertion_fraction = 0.25;  // solid fraction of the box at the insertion radii
constexpr double k_max_stage_scale = 0.02;     // largest change of lambda in one stage
constexpr int k_check_steps = 50;              // steps between overlap checks while relaxing
constexpr int k_min_stage_steps = 100;

// A sphere's state carried from one growth stage to the next.
struct Grain {
    std::int64_t id = 0;
    double r0 = 0.0;  // m, the radius drawn from the distribution
    Vec3 x = Vec3::Zero(), v = Vec3::Zero(), w = Vec3::Zero();
};

// The largest overlap of the simulation's contacts (pairs and walls) as a
// fraction of the smaller radius (a wall: of the particle's).
double max_relative_overlap(const Simulation& sim) {
    const Particles& p = sim.particles;
    const PairList& list = sim.pair_list();
    double worst = 0.0;
    for (std::size_t k = 0; k < list.size(); ++k) {
        const auto i = static_cast<std::size_t>(list.owner[k]), j = static_cast<std::size_t>(list.partner[k]);
        const double d = p.radius[i] + p.radius[j] - (p.x[i] - p.x[j]).norm();
        worst = std::max(worst, d / std::min(p.radius[i], p.radius[j]));
    }
    for (const Wall& wall : sim.walls)
        for (std::size_t i = 0; i < p.size(); ++i) {
            double dist = 0.0;
            Vec3 n = Vec3::UnitZ();
            if (wall.closest(p.x[i], p.radius[i], dist, n)) worst = std::max(worst, (p.radius[i] - dist) / p.radius[i]);
        }
    return worst;
}

std::vector<SphereRow> rows_of(const std::vector<Grain>& g, double lambda) {
    std::vector<SphereRow> rows;
    rows.reserve(g.size());
    for (const Grain& s : g) rows.push_back({s.id, lambda * s.r0, s.x});
    return rows;
}

[[noreturn]] void refuse(const ShearCase& c, const std::string& why) {
    throw std::runtime_error(c.file + ": /sample/preparation: " + why);
}

// The case while the radii grow: the preparation's friction on every
// contact, no rolling resistance.
ShearCase growth_case(const ShearCase& c) {
    ShearCase g = c;
    const double mu = c.sample.preparation.friction;
    g.contact.friction = mu;
    g.contact.rolling_friction = 0.0;
    g.wall_contact.friction = mu;
    g.wall_contact.rolling_friction = 0.0;
    if (g.plate_contact) {
        g.plate_contact->friction = mu;
        g.plate_contact->rolling_friction = 0.0;
    }
    return g;
}

}  // namespace

double sphere_volume_in_box(const Vec3& x, double r, const Vec3& lo, const Vec3& hi) {
    bool inside = true;
    for (int a = 0; a < 3; ++a) {
        if (x[a] + r <= lo[a] || x[a] - r >= hi[a]) return 0.0;
        inside = inside && x[a] - r >= lo[a] && x[a] + r <= hi[a];
    }
    if (inside) return 4.0 / 3.0 * std::numbers::pi * r * r * r;
    constexpr int n = 128;
    const double z0 = std::max(x.z() - r, lo.z()), z1 = std::min(x.z() + r, hi.z());
    const double hz = (z1 - z0) / n;
    double vol = 0.0;
    for (int iz = 0; iz < n; ++iz) {
        const double z = z0 + (iz + 0.5) * hz - x.z();
        const double rho2 = r * r - z * z;
        if (rho2 <= 0.0) continue;
        const double rho = std::sqrt(rho2);
        const double x0 = std::max(x.x() - rho, lo.x()), x1 = std::min(x.x() + rho, hi.x());
        if (x1 <= x0) continue;
        const double hx = (x1 - x0) / n;
        double area = 0.0;
        for (int ix = 0; ix < n; ++ix) {
            const double dx = x0 + (ix + 0.5) * hx - x.x();
            const double s2 = rho2 - dx * dx;
            if (s2 <= 0.0) continue;
            const double s = std::sqrt(s2);
            area += std::max(0.0, std::min(x.y() + s, hi.y()) - std::max(x.y() - s, lo.y()));
        }
        vol += area * hx;
    }
    return vol * hz;
}

double solid_fraction_in_box(const std::vector<SphereRow>& rows, const Vec3& lo, const Vec3& hi) {
    double v = 0.0;
    for (const SphereRow& s : rows) v += sphere_volume_in_box(s.x, s.radius, lo, hi);
    const Vec3 d = hi - lo;
    return v / (d.x() * d.y() * d.z());
}

ControlBox interior_control_box(const ShearBoxSpec& box, double height, double margin) {
    const double half = box.shape == ShearBoxSpec::Shape::cylinder ? (0.5 * box.width - margin) / std::numbers::sqrt2
                                                                   : 0.5 * box.width - margin;
    return {Vec3(-half, -half, margin), Vec3(half, half, height - margin)};
}

std::int64_t radius_expansion_count(const ShearCase& c) {
    return static_cast<std::int64_t>(std::llround(c.sample.preparation.target_solid_fraction * sample_area(c.box) *
                                                  *c.sample.height / c.sample.radius.mean_volume()));
}

std::vector<SphereRow> prepare_by_radius_expansion(const ShearCase& c, bool quiet, nlohmann::json& info) {
    const SamplePreparation& prep = c.sample.preparation;
    const double H = *c.sample.height;
    const double phi_t = prep.target_solid_fraction;
    const std::int64_t count = radius_expansion_count(c);
    const ShearCase gc = growth_case(c);
    const ControlBox cb = interior_control_box(c.box, H, 2.0 * c.sample.radius.max);
    if (!(cb.hi.x() > cb.lo.x() && cb.hi.z() > cb.lo.z()))
        refuse(c, "the box leaves no interior one largest diameter (" + format_number(2e3 * c.sample.radius.max, 6) +
                      " mm) from its walls, bottom and lid to measure the solid fraction in; use smaller particles "
                      "or a larger /sample/height");
    Progress progress(quiet);

    // Step 1: insertion at the reduced radii in the closed box.
    const double lambda0 = std::cbrt(k_insertion_fraction / phi_t);
    std::vector<Grain> grains;
    {
        ShearBox box;
        const Simulation sim = make_box_simulation(gc, box, H);
        GenerateSpec g = sample_generation(c, H, count);
        g.radius.min *= lambda0;
        g.radius.max *= lambda0;
        for (double& v : g.radius.values) v *= lambda0;
        for (const SphereRow& s : generate_spheres(g, {}, sim.walls))
            grains.push_back({static_cast<std::int64_t>(grains.size() + 1), s.radius / lambda0, s.x});
    }

    // Step 2: growth in stages.
    progress.start_stage("expand radii");
    double lambda = lambda0, phi = 0.0, overlap = 0.0, t_grow = 0.0;
    // a stage that has not relaxed in this time is jammed: ~50 times the
    // relaxation a stage below jamming needs
    const double stage_time = std::max(0.1 * prep.max_time, 200.0 * k_check_steps * c.protocol.time_step);
    std::uint64_t steps = 0;
    int stages = 0;
    for (;; ++stages) {
        ShearBox box;
        Simulation sim = make_box_simulation(gc, box, H);
        sim.gravity = Vec3::Zero();
        sim.local_damping = prep.damping;
        sim.particles.reserve(grains.size());
        for (const Grain& s : grains)
            sim.particles.add(s.id, 0, lambda * s.r0, gc.material.density, s.x, s.v, s.w);
        set_case_time_step(sim, c, c.protocol.time_step, "radius growth");
        sim.sort_particles_spatially();  // read back by id below
        sim.initialize();
        bool relaxed = false;
        while (true) {
            sim.run(k_check_steps);
            overlap = max_relative_overlap(sim);
            if (sim.steps() >= static_cast<std::uint64_t>(k_min_stage_steps) && overlap < prep.max_overlap) {
                relaxed = true;
                break;
            }
            if (sim.time() >= stage_time || t_grow + sim.time() >= prep.max_time) break;
        }
        t_grow += sim.time();
        steps += sim.steps();
        if (remove_lost(sim, box, 0.0) > 0)
            refuse(c, "a sphere left the closed box while the radii grew (time step " +
                          format_number(c.protocol.time_step, 6) + " s too large for the growth?)");
        for (std::size_t i = 0; i < sim.particles.size(); ++i) {
            Grain& s = grains[static_cast<std::size_t>(sim.particles.id[i] - 1)];
            s.x = sim.particles.x[i];
            s.v = sim.particles.v[i];
            s.w = sim.particles.omega[i];
        }
        phi = solid_fraction_in_box(rows_of(grains, lambda), cb.lo, cb.hi);
        char d[160];
        std::snprintf(d, sizeof d, "stage %d: scale %.4f, interior solid fraction %.4f (target %.4f), overlap %.2g",
                      stages + 1, lambda, phi, phi_t, overlap);
        progress.update(steps, t_grow, std::min(1.0, phi / phi_t), d);
        if (!relaxed) {
            char m[560];
            std::snprintf(m, sizeof m,
                          "target_solid_fraction %.4g not reached: the packing jammed at an interior solid fraction "
                          "of %.4f (radius scale %.4f, stage %d): its overlaps stayed above %.3g of a radius "
                          "(largest %.3g) for %.3g s. The size distribution cannot pack this densely at random "
                          "(random close packing of equal spheres is ~0.64); lower the target or widen the size "
                          "distribution",
                          phi_t, phi, lambda, stages + 1, prep.max_overlap, overlap,
                          std::min(stage_time, prep.max_time));
            refuse(c, m);
        }
        if (std::abs(phi - phi_t) <= 0.5 * prep.tolerance) break;  // half: room for the settling
        if (t_grow >= prep.max_time) {
            char m[400];
            std::snprintf(m, sizeof m,
                          "target_solid_fraction %.4g not reached within max_time %.3g s of growth (interior solid "
                          "fraction %.4f after %d stages); raise /sample/preparation/max_time",
                          phi_t, prep.max_time, phi, stages + 1);
            refuse(c, m);
        }
        lambda *= std::clamp(std::cbrt(phi_t / phi), 1.0 - k_max_stage_scale, 1.0 + k_max_stage_scale);
    }
    const double phi_grown = phi;
    progress.finish_stage("interior solid fraction " + format_number(phi, 4) + " at radius scale " +
                          format_number(lambda, 5) + " after " + std::to_string(stages + 1) + " stages");

    // Step 3: the settling friction restored, gravity on, at rest under the lid.
    ShearBox box;
    Simulation sim = make_box_simulation(c, box, H);
    sim.local_damping = c.protocol.settle_damping;
    sim.particles.reserve(grains.size());
    double r_min = std::numeric_limits<double>::infinity();
    for (const Grain& s : grains) {
        sim.particles.add(s.id, 0, lambda * s.r0, c.material.density, s.x);
        r_min = std::min(r_min, lambda * s.r0);
    }
    set_case_time_step(sim, c, settling_time_step(c, r_min), "settling");
    sim.sort_particles_spatially();
    sim.initialize();
    progress.start_stage("settle");
    const auto chunk = static_cast<std::uint64_t>(std::max(1.0, std::round(c.protocol.settle_check_every / sim.dt())));
    bool settled = false;
    double vmax = 0.0;
    std::size_t lost = 0;
    while (sim.time() < c.protocol.settle_max_time) {
        sim.run(chunk);
        lost += remove_lost(sim, box, 2.0 * c.sample.radius.max);
        vmax = sim.particles.max_speed();
        progress.update(sim.steps(), sim.time(), sim.time() / c.protocol.settle_max_time,
                        "max speed " + format_number(vmax * 1e3, 3) + " mm/s");
        if (vmax < c.protocol.settle_speed) {
            settled = true;
            break;
        }
    }
    if (!settled)
        throw std::runtime_error(c.file + ": /protocol/settle_max_time: the expanded sample did not come to rest within " +
                                 format_number(c.protocol.settle_max_time, 6) + " s (fastest particle " +
                                 format_number(vmax * 1e3, 3) + " mm/s; target /protocol/settle_speed " +
                                 format_number(c.protocol.settle_speed * 1e3, 3) + " mm/s)");
    std::vector<SphereRow> out;
    for (std::size_t i = 0; i < sim.particles.size(); ++i)
        if (sim.particles.active[i]) out.push_back({sim.particles.id[i], sim.particles.radius[i], sim.particles.x[i]});
    const double phi_final = solid_fraction_in_box(out, cb.lo, cb.hi);
    if (std::abs(phi_final - phi_t) > prep.tolerance) {
        char m[560];
        std::snprintf(m, sizeof m,
                      "target_solid_fraction %.4g not kept: the radii grew to an interior solid fraction of %.4f, but "
                      "settling under gravity with friction %.3g (/protocol/settle_friction, else /contact/friction) "
                      "moved it to %.4f, beyond /sample/preparation/tolerance %.3g; the settling friction must hold "
                      "the packing (a frictionless one collapses towards random close packing)",
                      phi_t, phi_grown, c.contact.friction, phi_final, prep.tolerance);
        refuse(c, m);
    }
    double v_solid = 0.0;
    for (const SphereRow& s : out) v_solid += 4.0 / 3.0 * std::numbers::pi * s.radius * s.radius * s.radius;
    progress.finish_stage(std::to_string(out.size()) + " particles, interior solid fraction " +
                          format_number(phi_final, 4) + ", top " + format_number(top_of(sim.particles) * 1e3, 4) + " mm");
    info["source"] = "settled";
    info["particles_generated"] = grains.size();
    info["particles_lost_settling"] = lost;
    info["settle_time_s"] = sim.time();
    info["settle_steps"] = sim.steps();
    info["preparation"] = {{"method", "radius_expansion"},
                           {"target_solid_fraction", phi_t},
                           {"interior_solid_fraction_grown", phi_grown},
                           {"interior_solid_fraction", phi_final},
                           {"box_solid_fraction", v_solid / (sample_area(c.box) * H)},
                           {"control_box_m", {{"lo", {cb.lo.x(), cb.lo.y(), cb.lo.z()}}, {"hi", {cb.hi.x(), cb.hi.y(), cb.hi.z()}}}},
                           {"radius_scale", lambda},
                           {"insertion_radius_scale", lambda0},
                           {"stages", stages + 1},
                           {"growth_time_s", t_grow},
                           {"growth_steps", steps},
                           {"max_relative_overlap_grown", overlap},
                           {"max_relative_overlap", max_relative_overlap(sim)}};
    return out;
}

}  // namespace shearlab
