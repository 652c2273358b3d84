// The checks of core/health.hpp, as members of Simulation.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <string>

#include "core/health.hpp"
#include "core/neighbor_grid.hpp"
#include "core/simulation.hpp"

namespace shearlab {

namespace {

std::string num(double x) {
    char b[32];
    std::snprintf(b, sizeof b, "%.4g", x);
    return b;
}

constexpr double k_wave_fraction = 0.1;
constexpr double k_rest_speed = 1e-3;  // m/s: the energy check's tolerance, all free mass at this speed
constexpr std::uint64_t k_overlap_every = 4;

bool finite3(const Vec3& v) { return std::isfinite(v.x()) && std::isfinite(v.y()) && std::isfinite(v.z()); }

}  // namespace

void Simulation::health_baseline() {
    HealthBaseline b;
    const Particles& p = particles;
    const double g = gravity.norm();
    const Vec3 down = g > 0.0 ? Vec3(gravity / g) : Vec3::UnitZ();
    double lo = std::numeric_limits<double>::infinity(), hi = -lo;
    double mass = 0.0, c_max = 0.0;
    for (std::size_t i = 0; i < p.size(); ++i) {
        if (!p.active[i]) continue;
        const double s = p.v[i].norm() + p.omega[i].norm() * p.radius[i];
        if (p.fixed[i]) b.input = std::max(b.input, p.v[i].norm());
        else b.v0 = std::max(b.v0, s);
        const double h = -p.x[i].dot(down);  // height: up is against g
        lo = std::min(lo, h - p.radius[i]);
        hi = std::max(hi, h + p.radius[i]);
        if (!p.fixed[i]) mass += p.mass[i];
    }
    for (const Wall& w : walls) {
        const double h = -w.origin.dot(down);
        lo = std::min(lo, h);
        hi = std::max(hi, h);
        b.input = std::max(b.input, w.max_surface_speed());
    }
    for (int m = 0; m < materials.size(); ++m) {
        const Material& mat = materials.material(m);
        if (mat.density > 0.0) c_max = std::max(c_max, std::sqrt(mat.youngs_modulus() / mat.density));
    }
    b.low = std::isfinite(lo) ? lo : 0.0;
    b.mass = mass;
    b.height = hi > lo ? hi - lo : 0.0;

    b.free_fall = std::sqrt(2.0 * g * b.height);
    // the largest initial overlap, as a fraction of the smaller radius
    double frac = 0.0;
    HealthReport rep;
    for (std::size_t k = 0; k < list_.size(); ++k) {
        const auto i = static_cast<std::size_t>(list_.owner[k]), j = static_cast<std::size_t>(list_.partner[k]);
        if (!p.active[i] || !p.active[j]) continue;
        const Vec3 dx = apply_image(p.x[i] - p.x[j], list_.image.empty() ? 0 : list_.image[k], domain);
        const double delta = p.radius[i] + p.radius[j] - dx.norm();
        const double fr = delta / std::min(p.radius[i], p.radius[j]);
        if (fr > frac) {
            frac = fr;
            rep.initial_overlap_a = p.id[i];
            rep.initial_overlap_b = p.id[j];
        }
    }
    for (std::size_t w = 0; w < walls.size() && w < list_.wall_candidates.size(); ++w)
        for (int ii : list_.wall_candidates[w]) {
            const auto i = static_cast<std::size_t>(ii);
            double dist = 0.0;
            Vec3 n;
            if (!walls[w].closest(p.x[i], p.radius[i], dist, n)) continue;
            const double fr = (p.radius[i] - dist) / p.radius[i];
            if (fr > frac) {
                frac = fr;
                rep.initial_overlap_a = p.id[i];
                rep.initial_overlap_b = -1;
                rep.initial_overlap_wall = static_cast<int>(w);
            }
        }
    b.release = c_max * std::pow(std::min(frac, 1.0), 1.25);
    health_base_ = b;
    // the budget: kinetic and potential energy of the free particles, the
    // elastic energy of the initial overlaps (at most that of the largest,
    // released into every free particle) and what the force sources store
    double stored = 0.0;
    for (const auto& s : sources_) stored += s->stored_energy();
    health_base_.energy = mechanical_energy() + 0.5 * mass * b.release * b.release + stored;
    input_work_ = 0.0;
    rep.initial_overlap_fraction = frac;
    health_report_ = rep;
}

double Simulation::mechanical_energy() const {
    const Particles& p = particles;
    const double g = gravity.norm();
    const Vec3 down = g > 0.0 ? Vec3(gravity / g) : Vec3::UnitZ();
    const double low = health_base_.low;
    double e = 0.0;
    for (std::size_t i = 0; i < p.size(); ++i) {
        if (!p.active[i] || p.fixed[i]) continue;
        e += 0.5 * p.mass[i] * p.v[i].squaredNorm() + 0.5 * p.inertia[i] * p.omega[i].squaredNorm() +
             p.mass[i] * g * std::max(-p.x[i].dot(down) - low, 0.0);
    }
    return e;
}

void Simulation::check_health() {
    last_check_ = steps_;
    HealthReport& rep = health_report_;
    ++rep.checks;
    const Particles& p = particles;
    const std::string at = "step " + std::to_string(steps_) + " (t = " + num(time_) + " s): ";
    auto fail = [&](const std::string& check, std::int64_t id, const std::string& what) {
        throw DivergenceError(check, steps_, id,
                              at + "check '" + check + "' failed" + (id >= 0 ? " for particle " + std::to_string(id) : "") +
                                  ": " + what + "; the run is stopped (reduce the time step, or check the input)");
    };
    // what the boundaries can give now: the fastest wall and fixed particle so far
    HealthBaseline& b = health_base_;
    for (const Wall& w : walls) b.input = std::max(b.input, w.max_surface_speed());
    for (std::size_t i = 0; i < p.size(); ++i)
        if (p.active[i] && p.fixed[i]) {
            const double s = p.v[i].norm();
            if (std::isfinite(s)) b.input = std::max(b.input, s);
        }
    // A case with no speed of its own (at rest, loaded by forces only) still
    // has a floor: k_wave_fraction of the bar wave speed sqrt(E/rho) of the
    // softest material (a grain at a tenth of its wave speed is far outside
    // the quasi-static contact mechanics the laws assume).
    double c_min = std::numeric_limits<double>::infinity();
    for (int m = 0; m < materials.size(); ++m) {
        const Material& mat = materials.material(m);
        if (mat.density > 0.0) c_min = std::min(c_min, std::sqrt(mat.youngs_modulus() / mat.density));
    }
    const double wave = std::isfinite(c_min) ? c_min : 0.0;
    const double bound = std::max(health.speed_factor * (b.v0 + b.input + b.free_fall + b.release), k_wave_fraction * wave);
    rep.speed_bound = bound;
    double v2max = 0.0;
    std::size_t imax = 0;
    for (std::size_t i = 0; i < p.size(); ++i) {
        if (!p.active[i]) continue;
        if (!finite3(p.x[i])) fail("finite", p.id[i], "its position is not a finite number");
        if (!finite3(p.v[i]) || !finite3(p.omega[i])) fail("finite", p.id[i], "its velocity is not a finite number");
        if (!finite3(p.f[i]) || !finite3(p.torque[i])) fail("finite", p.id[i], "the force on it is not a finite number");
        if (p.fixed[i]) continue;
        const double v2 = p.v[i].squaredNorm();
        if (v2 > v2max) {
            v2max = v2;
            imax = i;
        }
    }
    const double vmax = std::sqrt(v2max);
    if (bound > 0.0) rep.largest_speed_ratio = std::max(rep.largest_speed_ratio, vmax / bound);
    if (vmax > bound)
        fail("speed", p.id[imax],
             "its speed " + num(vmax) + " m/s exceeds the bound " + num(bound) + " m/s = " + num(health.speed_factor) +
                 " x (initial " + num(b.v0) + " + boundaries " + num(b.input) + " + free fall " + num(b.free_fall) +
                 " + overlap release " + num(b.release) + ") m/s, at least " + num(k_wave_fraction) +
                 " x the wave speed " + num(wave) + " m/s");
    // The overlaps at the first check and every k_overlap_every-th after it
    // (a pass over the pair list costs about a step; the finite and speed
    // checks catch a divergence between them).
    const double lim = health.max_overlap_fraction;
    const bool overlaps_due = rep.checks % k_overlap_every == 1;
    for (std::size_t k = 0; overlaps_due && k < list_.size(); ++k) {
        const auto i = static_cast<std::size_t>(list_.owner[k]), j = static_cast<std::size_t>(list_.partner[k]);
        if (!p.active[i] || !p.active[j]) continue;
        const Vec3 dx = apply_image(p.x[i] - p.x[j], list_.image.empty() ? 0 : list_.image[k], domain);
        const double rs = p.radius[i] + p.radius[j];
        const double d2 = dx.squaredNorm();
        if (d2 >= rs * rs) continue;  // not in contact
        const double rmin = std::min(p.radius[i], p.radius[j]);
        const double frac = (rs - std::sqrt(d2)) / rmin;
        rep.largest_overlap_ratio = std::max(rep.largest_overlap_ratio, frac / lim);
        if (frac > lim)
            fail("overlap", p.id[i],
                 "it overlaps particle " + std::to_string(p.id[j]) + " by " + num(frac) +
                     " of the smaller radius (limit " + num(lim) + ")");
    }
    for (std::size_t w = 0; overlaps_due && w < walls.size() && w < list_.wall_candidates.size(); ++w)
        for (int ii : list_.wall_candidates[w]) {
            const auto i = static_cast<std::size_t>(ii);
            if (!p.active[i]) continue;
            double dist = 0.0;
            Vec3 n;
            if (!walls[w].closest(p.x[i], p.radius[i], dist, n)) continue;
            const double frac = (p.radius[i] - dist) / p.radius[i];
            rep.largest_overlap_ratio = std::max(rep.largest_overlap_ratio, frac / lim);
            if (frac > lim)
                fail("overlap", p.id[i],
                     "it overlaps wall '" + walls[w].name + "' by " + num(frac) + " of its radius (limit " + num(lim) +
                         ")");
        }
    // The energy balance: every input counted (walls, fixed particles,
    // passive force sources) unless a controller moves free particles or a
    // force source is not passive.
    bool counted = !free_controllers_;
    for (const auto& s : sources_) counted = counted && s->passive();
    if (counted) {
        const double e = mechanical_energy();
        const double tol = 0.5 * b.mass * k_rest_speed * k_rest_speed;
        const double ebound = health.energy_factor * (b.energy + input_work_) + tol;
        rep.input_work = input_work_;
        if (ebound > 0.0) rep.largest_energy_ratio = std::max(rep.largest_energy_ratio, e / ebound);
        if (e > ebound)
            fail("energy", -1,
                 "the kinetic and potential energy " + num(e) + " J of the free particles grew above " + num(ebound) +
                     " J = " + num(health.energy_factor) + " x (initial " + num(b.energy) +
                     " J + work of walls and fixed particles " + num(input_work_) + " J) + " + num(tol) +
                     " J: more energy than the case had and was given");
    }
}

}  // namespace shearlab
