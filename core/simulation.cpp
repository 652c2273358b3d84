#include "core/simulation.hpp"

#include <cmath>
#include <limits>
#include <stdexcept>

#include "core/parallel.hpp"
#include "core/timestep.hpp"

namespace shearlab {

TimeStepReport Simulation::time_step_report() const {
    TimeStepReport r;
    r.rayleigh = std::numeric_limits<double>::infinity();
    for (std::size_t i = 0; i < particles.size(); ++i) {
        const Material& m = materials.material(particles.material[i]);
        r.rayleigh = std::min(r.rayleigh, rayleigh_time_step(particles.radius[i], m.density, m.shear_modulus,
                                                             m.poisson_ratio));
    }
    r.dt = dt_;
    r.fraction = std::isfinite(r.rayleigh) ? dt_ / r.rayleigh : 0.0;
    return r;
}

void Simulation::set_time_step(double dt, bool allow_above_rayleigh) {
    if (!(dt > 0.0) || !std::isfinite(dt)) throw std::invalid_argument("time step must be a positive number of seconds");
    dt_ = dt;
    const TimeStepReport r = time_step_report();
    if (!allow_above_rayleigh && std::isfinite(r.rayleigh) && dt > r.rayleigh)
        throw std::invalid_argument("time step " + std::to_string(dt) + " s exceeds the Rayleigh step " +
                                    std::to_string(r.rayleigh) + " s (set allow_above_rayleigh to force it)");
}

void Simulation::set_time_step_fraction(double fraction) {
    if (!(fraction > 0.0 && fraction <= 1.0)) throw std::invalid_argument("Rayleigh fraction must be in (0, 1]");
    dt_ = 1.0;
    const TimeStepReport r = time_step_report();
    if (!std::isfinite(r.rayleigh)) throw std::invalid_argument("a Rayleigh fraction needs particles");
    dt_ = fraction * r.rayleigh;
}

void Simulation::initialize() {
    if (!contact_) throw std::logic_error("no contact model set");
    if (!(dt_ > 0.0)) throw std::logic_error("no time step set");
    // Every material pair that can meet must have an interaction.
    std::vector<char> present(static_cast<std::size_t>(materials.size()), 0);
    for (int m : particles.material) {
        if (m < 0 || m >= materials.size()) throw std::invalid_argument("particle material index out of range");
        present[static_cast<std::size_t>(m)] = 1;
    }
    for (int a = 0; a < materials.size(); ++a) {
        if (!present[static_cast<std::size_t>(a)]) continue;
        for (int b = 0; b < materials.size(); ++b)
            if (present[static_cast<std::size_t>(b)] && !materials.has_interaction(a, b))
                throw std::invalid_argument("no interaction defined between materials '" + materials.material(a).name +
                                            "' and '" + materials.material(b).name + "'");
        for (const Wall& w : walls)
            if (!materials.has_interaction(a, w.material))
                throw std::invalid_argument("no interaction defined between particle material '" +
                                            materials.material(a).name + "' and wall '" + w.name + "' material '" +
                                            materials.material(w.material).name + "'");
    }
    if (skin <= 0.0) skin = 0.5 * particles.min_radius();
    contact_->setup(materials, particles.size(), walls.size());
    list_ = PairList{};
    rebuild();
    compute_forces();
    initialized_ = true;
}

void Simulation::rebuild() {
    if (domain.any_periodic())
        for (std::size_t i = 0; i < particles.size(); ++i) particles.x[i] = domain.wrap(particles.x[i]);
    PairList fresh;
    grid_.build(particles, domain, skin, fresh);
    contact_->remap(list_, fresh);
    list_ = std::move(fresh);
    x_at_build_ = particles.x;
    for (auto& s : sources_) s->on_rebuild(list_);
}

void Simulation::compute_forces() {
    contact_->compute(particles, list_, walls, domain, dt_);
    for (auto& s : sources_) s->add_forces(particles, domain, dt_);
}

void Simulation::half_kick() {
    const double h = 0.5 * dt_;
    const int N = static_cast<int>(particles.size());
    Particles& p = particles;
    const Vec3 g = gravity;
#pragma omp parallel for schedule(static)
    for (int i = 0; i < N; ++i) {
        const auto u = static_cast<std::size_t>(i);
        if (p.fixed[u] || !p.active[u]) continue;
        p.v[u] += h * (p.f[u] * p.inv_mass[u] + g);
        p.omega[u] += h * p.inv_inertia[u] * p.torque[u];
    }
}

void Simulation::step() {
    if (!initialized_) initialize();
    for (auto& c : controllers_) c(*this);
    half_kick();
    const int N = static_cast<int>(particles.size());
    Particles& p = particles;
    const double dt = dt_;
#pragma omp parallel for schedule(static)
    for (int i = 0; i < N; ++i) {
        const auto u = static_cast<std::size_t>(i);
        if (!p.active[u]) continue;
        p.x[u] += dt * p.v[u];
        if (p.fixed[u]) continue;
        const Vec3& w = p.omega[u];
        Quat& q = p.q[u];
        const Quat dq(0.0, 0.5 * dt * w.x(), 0.5 * dt * w.y(), 0.5 * dt * w.z());
        q.coeffs() += (dq * q).coeffs();
        q.normalize();
    }
    for (Wall& w : walls) w.advance(dt);
    const double half_skin = 0.5 * skin;
    const std::vector<Vec3>& x0 = x_at_build_;
    const double max_d2 = parallel_max(particles.size(), [&](std::size_t i) {
        return p.active[i] ? (p.x[i] - x0[i]).squaredNorm() : 0.0;
    });
    if (max_d2 > half_skin * half_skin) rebuild();
    compute_forces();
    half_kick();
    ++steps_;
    time_ += dt_;
}

void Simulation::run(std::uint64_t n_steps) {
    for (std::uint64_t s = 0; s < n_steps; ++s) step();
}

}  // namespace shearlab
