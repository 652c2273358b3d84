#include "core/simulation.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <exception>
#include <limits>
#include <stdexcept>

#include "core/exec/parallel.hpp"
#include "core/integrator.hpp"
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
    if (!allow_above_rayleigh && std::isfinite(r.rayleigh) && dt > r.rayleigh) {
        char msg[160];
        std::snprintf(msg, sizeof msg, "time step %.6g s exceeds the Rayleigh step %.6g s of the smallest particle",
                      dt, r.rayleigh);
        throw std::invalid_argument(msg);
    }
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
    for (std::size_t i = 0; i < particles.size(); ++i) {
        particles.f[i].setZero();
        particles.torque[i].setZero();
    }
    compute_forces();
    health_baseline();
    last_check_ = steps_;
    initialized_ = true;
}

void Simulation::sort_particles_spatially() {
    if (initialized_) throw std::logic_error("sort_particles_spatially() must be called before initialize()");
    const double s = skin > 0.0 ? skin : 0.5 * particles.min_radius();
    particles.permute(particles.spatial_order(2.0 * particles.max_radius() + s));
}

void Simulation::rebuild() {
    if (domain.any_periodic())
        for (std::size_t i = 0; i < particles.size(); ++i) particles.x[i] = domain.wrap(particles.x[i]);
    PairList fresh;
    grid_.serial = serial();
    contact_->set_serial(serial());
    grid_.build(particles, domain, skin, fresh);
    fresh.wall_candidates.assign(walls.size(), {});
    for (std::size_t w = 0; w < walls.size(); ++w) {
        auto& c = fresh.wall_candidates[w];
        for (std::size_t i = 0; i < particles.size(); ++i) {
            if (!particles.active[i]) continue;
            if (walls[w].reaches(particles.x[i], particles.radius[i] + skin)) c.push_back(static_cast<int>(i));
        }
    }
    wall_origin_at_build_.clear();
    wall_turned_at_build_.clear();
    for (const Wall& w : walls) {
        wall_origin_at_build_.push_back(w.origin);
        wall_turned_at_build_.push_back(w.turned);
    }
    contact_->remap(list_, fresh);
    list_ = std::move(fresh);
    x_at_build_ = particles.x;
    fixed_list_.clear();
    for (std::size_t i = 0; i < particles.size(); ++i)
        if (particles.active[i] && particles.fixed[i]) fixed_list_.push_back(static_cast<int>(i));
    for (auto& s : sources_) s->on_rebuild(list_);
}

bool Simulation::serial() const {
    return thread_count() == 1 || particles.size() < parallel_threshold;
}

void Simulation::compute_forces() {
    contact_->set_serial(serial());
    contact_->compute(particles, list_, walls, domain, dt_);
    for (auto& s : sources_) {
        s->set_serial(serial());
        s->add_forces(particles, domain, dt_);
    }
}

RowBlock Simulation::own_particles(int n) const {
    const int t = team_index(), team = team_size();
    if (team == 1) return {0, n};
    if (list_.first.size() == static_cast<std::size_t>(n) + 1)
        return contact_ ? contact_->particle_block(list_, t, team) : row_block(list_.first, t, team);
    const IndexRange r = static_range(n, t, team);  // no list yet: an even split
    return {static_cast<int>(r.begin), static_cast<int>(r.end)};
}

bool Simulation::plain_integration() const { return plain_particles(particles, local_damping); }

void Simulation::half_kick(bool plain) {
    const double h = 0.5 * dt_;
    const int N = static_cast<int>(particles.size());
    Particles& p = particles;
    const Vec3 g = gravity;
    const bool ser = serial();
    const double alpha = local_damping;
    team_region(ser, 0, [&] {
        const double t0 = ser ? 0.0 : thread_clock();
        const RowBlock b = own_particles(N);
        kick_range(p, b.begin, b.end, plain, h, g, alpha);
        if (!ser && contact_) contact_->add_thread_time(team_index(), thread_clock() - t0);
    });
}

double Simulation::advance_walls() {
    double wall_d2 = 0.0;
    for (std::size_t w = 0; w < walls.size(); ++w) {
        walls[w].advance(dt_);
        if (w >= wall_origin_at_build_.size()) continue;  // a wall added since the build: needs_rebuild sees it
        double d2 = (walls[w].origin - wall_origin_at_build_[w]).squaredNorm();
        // a turning wall: its surface moves by at most reach times the angle turned
        if (const double turn = walls[w].turned - wall_turned_at_build_[w]; turn > 0.0) {
            // (a controller that turned a wall without a reach: rebuild every step)
            const double d = walls[w].reach > 0.0 ? std::sqrt(d2) + walls[w].reach * turn
                                                  : std::numeric_limits<double>::infinity();
            d2 = d * d;
        }
        wall_d2 = std::max(wall_d2, d2);
    }
    return wall_d2;
}

bool Simulation::needs_rebuild(double max_d2, double wall_d2) const {
    // a particle and a wall approach by at most the sum of their displacements
    const double reach = std::sqrt(max_d2) + std::sqrt(wall_d2);
    return reach > 0.5 * skin || walls.size() != wall_origin_at_build_.size();
}

void Simulation::check_turning_walls() const {
    for (const Wall& w : walls)
        if (w.turning() && !(w.reach > 0.0))
            throw std::invalid_argument("wall '" + w.name + "' turns but has no reach (the largest distance from its "
                                        "origin at which a particle can touch it, m, > 0)");
}

void Simulation::step() {
    if (!initialized_) initialize();
    for (auto& c : controllers_) c(*this);
    check_turning_walls();
    // First half kick, drift and the largest displacement since the last
    // neighbour build, in one pass over the particles.
    const int N = static_cast<int>(particles.size());
    Particles& p = particles;
    const double dt = dt_;
    const double h = 0.5 * dt_;
    const Vec3 g = gravity;
    const Vec3* x0 = x_at_build_.data();
    const double alpha = local_damping;
    const bool plain = plain_integration();  // nothing below changes the flags
    const bool ser = serial();
    const double max_d2 = team_reduce(
        ser, 0.0,
        [&](double& my_d2) {
            const double t0 = ser ? 0.0 : thread_clock();
            const RowBlock blk = own_particles(N);
            my_d2 = drift_range(p, blk.begin, blk.end, plain, false, dt, h, g, alpha, x0);
            if (!ser && contact_) contact_->add_thread_time(team_index(), thread_clock() - t0);
        },
        [](double& m, double d) { m = std::max(m, d); });
    if (needs_rebuild(max_d2, advance_walls())) rebuild();
    end_step(plain);
    maybe_check_health();
}

void Simulation::end_step(bool plain) {
    compute_forces();
    half_kick(plain);
    account_input();
    ++steps_;
    time_ += dt_;
}

bool Simulation::team_drift(TeamDrift& td, int t, bool plain, bool kick, const Vec3* x0, SpinBarrier& barrier) {
    const double t0 = thread_clock();
    if (t == 0) td.wall_d2 = advance_walls();
    const RowBlock blk = own_particles(static_cast<int>(particles.size()));
    td.d2[static_cast<std::size_t>(t)].d2 =
        drift_range(particles, blk.begin, blk.end, plain, kick, dt_, 0.5 * dt_, gravity, local_damping, x0);
    contact_->add_thread_time(t, thread_clock() - t0);
    barrier.wait(t);
    double max_d2 = 0.0;
    for (const TeamDrift::Slot& sl : td.d2) max_d2 = std::max(max_d2, sl.d2);
    return needs_rebuild(max_d2, td.wall_d2);
}

void Simulation::check_team_size(bool right_team, int team) {
    if (!right_team)
        throw std::runtime_error("run: OpenMP ran a team of another size than the " + std::to_string(team) +
                                 " threads requested (is OMP_DYNAMIC set?)");
}

bool Simulation::team_loop() const {
    return !serial() && std::all_of(sources_.begin(), sources_.end(), [](const auto& s) { return s->team_parts(); });
}

std::uint64_t Simulation::run(std::uint64_t n_steps, const StepObserver& after) {
    if (!initialized_) initialize();
    if (n_steps == 0) return 0;
    check_turning_walls();
    if (!team_loop()) {
        for (std::uint64_t s = 0; s < n_steps; ++s) {
            step();
            if (after && after(*this)) return s + 1;
        }
        return n_steps;
    }
    if (controllers_.empty() && sources_.empty() && !after) {
        run_team(n_steps);
        return n_steps;
    }
    return run_team_staged(n_steps, after);
}

// The steps of run() on several threads, one parallel region for many steps
// (a fork and join costs 3.4 us on the 2-vCPU machines here, a spin barrier
// 0.3 us; a 1,000-particle step is ~70 us on two threads). Each step is
//   [A] closing half kick of the previous step, opening half kick and drift
//       of the thread's own particles (one pass); member 0 also moves the walls
//   barrier; every member takes the same rebuild decision from the
//       published displacements
//   [B] the contact sweep of the thread's block (ContactModel::sweep_member)
//   barrier; member 0 then sums the wall reactions (ContactModel::finish)
//       while the others go on to the next step's [A]
// which is the same arithmetic as step() (the closing kick is only moved into
// the next pass), so run(n) and n calls of step() give the same bits. The
// region ends for a neighbour build (done serially, with all threads, then
// the step goes on at [B]) and every k_team_steps steps, where
// ContactModel::prepare may move the thread blocks to re-balance.
void Simulation::run_team(std::uint64_t n_steps) {
    const int team = thread_count();
    const int N = static_cast<int>(particles.size());
    Particles& p = particles;
    const double dt = dt_;
    TeamDrift td(team);
    std::uint64_t done = 0;
    bool kick_pending = false;  // the last swept step still lacks its closing half kick
    bool sweep_first = false;   // the region starts at [B] (after a neighbour build)
    while (done < n_steps) {
        contact_->set_serial(false);
        if (contact_->prepare(p, list_, walls, domain) != team) {  // no team split: the plain steps
            if (kick_pending) half_kick(plain_integration());
            if (sweep_first) {
                end_step(plain_integration());
                ++done;
            }
            for (; done < n_steps; ++done) step();
            return;
        }
        const std::uint64_t chunk_end = std::min(n_steps, done + k_team_steps);
        const Vec3* x0 = x_at_build_.data();
        const bool plain = plain_integration();  // nothing changes the flags inside the region
        SpinBarrier barrier(team);
        bool rebuild_now = false;
        std::uint64_t reached = done;
        const bool right_team = exact_team_region(team, [&] {
            const int t = team_index();
            {
                std::uint64_t s = done;
                bool kick = kick_pending, sweep_now = sweep_first, rebuild_here = false;
                while (s < chunk_end) {
                    if (!sweep_now && team_drift(td, t, plain, kick, x0, barrier)) {
                        rebuild_here = true;
                        break;
                    }
                    sweep_now = false;
                    contact_->sweep_member(p, list_, walls, domain, dt);
                    barrier.wait(t);
                    if (t == 0) {
                        contact_->finish(list_, walls, N);
                        account_input();
                        ++steps_;
                        time_ += dt_;
                    }
                    kick = true;
                    ++s;
                }
                if (t == 0) {
                    reached = s;
                    rebuild_now = rebuild_here;
                }
            }
        });
        check_team_size(right_team, team);
        // a region ends after a sweep (its closing kick pending) or, for a
        // neighbour build, after a drift pass (which applied any pending kick)
        kick_pending = !rebuild_now;
        team_steps_ += reached - done;
        done = reached;
        sweep_first = rebuild_now;
        if (rebuild_now) rebuild();
        // checked between regions (at most k_team_steps apart; the state
        // may still lack its closing half kick, which the checks tolerate)
        maybe_check_health();
    }
    if (kick_pending) half_kick(plain_integration());
    maybe_check_health();
}

// run() with controllers, force sources or an observer, on one team for
// many steps. Each step is step()'s arithmetic in step()'s order:
//   member 0: the controllers (the state complete: the last step's forces,
//       wall reactions and closing kick are in place)
//   barrier; [A] member 0 moves the walls; every member drifts its own
//       particles (opening half kick and drift)
//   barrier; every member takes the same rebuild decision
//   [B] the contact sweep of the member's block
//   barrier; member 0 sums the wall reactions (ContactModel::finish); every
//       member evaluates its share of each force source
//   barrier; member 0 combines them (the serial part); barrier; every member
//       gathers the sources' forces on its own particles and applies their
//       closing half kick
//   barrier; member 0 counts the step's input work, the step and the time,
//       and calls the observer
// so run(n) and n calls of step() give the same bits. The region ends for a
// neighbour build after [A] (done serially, then the step goes on at [B]),
// every k_team_steps steps, and when the observer says stop.
std::uint64_t Simulation::run_team_staged(std::uint64_t n_steps, const StepObserver& after) {
    const int team = thread_count();
    const int N = static_cast<int>(particles.size());
    Particles& p = particles;
    const double dt = dt_, h = 0.5 * dt_;
    const Vec3 g = gravity;
    const double alpha = local_damping;
    TeamDrift td(team);
    std::uint64_t done = 0;
    bool sweep_first = false;  // the region starts at [B] (after a neighbour build)
    bool stop = false;
    while (done < n_steps && !stop) {
        contact_->set_serial(false);
        if (contact_->prepare(p, list_, walls, domain) != team) {
            if (sweep_first) {  // the rest of a step begun at [A], interrupted by a neighbour build
                end_step(plain_integration());
                ++done;
                stop = after && after(*this);
            }
            while (done < n_steps && !stop) {
                step();
                ++done;
                stop = after && after(*this);
            }
            return done;
        }
        for (auto& src : sources_) {
            src->set_serial(false);
            src->begin_team(p, team);
        }
        const std::uint64_t chunk_end = std::min(n_steps, done + k_team_steps);
        const Vec3* x0 = x_at_build_.data();
        const bool plain = plain_integration();  // nothing changes the flags inside the region
        const bool with_sources = !sources_.empty();
        SpinBarrier barrier(team);
        bool rebuild_now = false;
        std::uint64_t reached = done;
        // An exception may not leave an OpenMP region: what member 0 calls
        // (controllers, the sources' serial part, the observer) is caught,
        // the run stops after the step and rethrows it after the region.
        std::exception_ptr failure;
        const auto guarded = [&](auto&& call) {
            try {
                call();
            } catch (...) {
                if (!failure) failure = std::current_exception();
                stop = true;
            }
        };
        const bool right_team = exact_team_region(team, [&] {
            const int t = team_index();
            std::uint64_t s = done;
            bool sweep_now = sweep_first, rebuild_here = false;
            while (s < chunk_end) {
                if (!sweep_now) {
                    if (t == 0 && !stop) guarded([&] {
                        for (auto& c : controllers_) c(*this);
                    });
                    barrier.wait(t);
                    if (stop) break;  // set by member 0 before the wait
                    if (team_drift(td, t, plain, false, x0, barrier)) {
                        rebuild_here = true;
                        break;
                    }
                }
                sweep_now = false;
                contact_->sweep_member(p, list_, walls, domain, dt);
                barrier.wait(t);
                const double t1 = thread_clock();
                if (t == 0) contact_->finish(list_, walls, N);
                const RowBlock blk = own_particles(N);
                if (with_sources) {
                    for (auto& src : sources_) src->evaluate_member(p, domain, dt);
                    barrier.wait(t);
                    if (t == 0) guarded([&] {
                        for (auto& src : sources_) src->combine(p);
                    });
                    barrier.wait(t);
                    for (auto& src : sources_) src->gather_member(p, blk);
                }
                kick_range(p, blk.begin, blk.end, plain, h, g, alpha);
                contact_->add_thread_time(t, thread_clock() - t1);
                barrier.wait(t);
                if (t == 0) {
                    account_input();
                    ++steps_;
                    time_ += dt_;
                    if (after) guarded([&] { stop = after(*this) || stop; });
                }
                ++s;
            }
            if (t == 0) {
                reached = s;
                rebuild_now = rebuild_here;
            }
        });
        check_team_size(right_team, team);
        if (failure) std::rethrow_exception(failure);
        team_steps_ += reached - done;
        done = reached;
        sweep_first = rebuild_now;
        if (rebuild_now) rebuild();  // the step goes on at [B] in the next region
        maybe_check_health();
    }
    maybe_check_health();
    return done;
}

}  // namespace shearlab
