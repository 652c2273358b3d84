// The step loop (no physics here): the velocity Verlet step of
// core/integrator.hpp (opening half kick and drift, forces at the new
// positions, closing half kick) on each thread's particles, wall motion, the
// Verlet-list rebuild criterion, and the calls to the contact model and the
// extra force sources.
#pragma once

#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "core/contact_model.hpp"
#include "core/domain.hpp"
#include "core/material.hpp"
#include "core/neighbor_grid.hpp"
#include "core/exec/parallel.hpp"
#include "core/health.hpp"
#include "core/particles.hpp"
#include "core/wall.hpp"

namespace shearlab {

struct TimeStepReport {
    double rayleigh = 0.0;   // smallest Rayleigh step over the particles, s
    double dt = 0.0;         // the step used, s
    double fraction = 0.0;   // dt / rayleigh
};

class Simulation {
public:
    Particles particles;
    std::vector<Wall> walls;
    MaterialTable materials;
    Domain domain;
    Vec3 gravity = Vec3::Zero();
    double skin = 0.0;  // m; 0 = half the smallest radius
    // Below this many particles the step runs on one thread: fork/join costs
    // more than it saves. Results do not depend on it (tests set 0 to force
    // the parallel paths on small systems).
    // The measurement behind the value is in docs/performance.md.
    std::size_t parallel_threshold = 1000;
    // Cundall local damping coefficient alpha in [0, 1): numerical damping for
    // quasi-static preparation (settling); 0 = off, the physical default.
    double local_damping = 0.0;
    // Divergence and nonsense checks every health.every steps
    // (core/health.hpp); a failed one throws DivergenceError.
    HealthLimits health;

    void set_contact_model(std::unique_ptr<ContactModel> m) { contact_ = std::move(m); }
    [[nodiscard]] ContactModel& contact_model() { return *contact_; }
    [[nodiscard]] const ContactModel& contact_model() const { return *contact_; }
    void add_force_source(std::shared_ptr<ForceSource> s) { sources_.push_back(std::move(s)); }
    // Called at the start of every step (prescribed motions, servo controllers),
    // on one thread while any others wait. Inside run() a controller must not
    // change the particles' fixed or active flags or local_damping (the
    // team loop reads them once per region of up to 100 steps); call step()
    // for a controller that does.
    // A controller moves walls and fixed particles (whose work on the free
    // particles the energy check counts) unless it says it sets the motion of
    // free particles too (ControllerReach::free_particles: an input the check
    // cannot count, so it is switched off).
    enum class ControllerReach { walls_and_fixed, free_particles };
    void add_controller(std::function<void(Simulation&)> c,
                        ControllerReach reach = ControllerReach::walls_and_fixed) {
        controllers_.push_back(std::move(c));
        if (reach == ControllerReach::free_particles) free_controllers_ = true;
    }

    // Fixed step in s. With `allow_above_rayleigh` false a step above the
    // Rayleigh step is refused (std::invalid_argument).
    void set_time_step(double dt, bool allow_above_rayleigh = false);
    // A fraction of the Rayleigh step of the particles present.
    void set_time_step_fraction(double fraction);
    [[nodiscard]] TimeStepReport time_step_report() const;
    [[nodiscard]] double dt() const { return dt_; }

    // Validates the set-up, builds tables and the first neighbour list, and
    // computes the forces at t = 0. Call again after adding particles.
    void initialize();
    // Renumbers the particles (their ids stay) so that neighbours are close in
    // memory; call before initialize(). Cell = 2 r_max + skin.
    void sort_particles_spatially();
    void step();
    // After-step callback of run(): called once after every step, on one
    // thread, with the step's forces, wall reactions, time and step count in
    // place; true stops the run after that step.
    using StepObserver = std::function<bool(Simulation&)>;
    // n_steps steps (the same bits as n_steps calls of step(), on any thread
    // count), or fewer when `after` says stop; returns the steps run.
    std::uint64_t run(std::uint64_t n_steps, const StepObserver& after = {});

    [[nodiscard]] double time() const { return time_; }
    [[nodiscard]] std::uint64_t steps() const { return steps_; }
    [[nodiscard]] std::size_t rebuilds() const { return grid_.builds(); }
    // Steps run() ran in a team region (several threads, one region for many
    // steps; see run_team) rather than as step() calls.
    [[nodiscard]] std::uint64_t team_steps() const { return team_steps_; }
    [[nodiscard]] const PairList& pair_list() const { return list_; }
    // Active contacts (pairs + walls) at the last force evaluation; 0 before a
    // contact model is set.
    [[nodiscard]] std::size_t contacts() const {
        return contact_ ? contact_->pair_contacts() + contact_->wall_contacts() : 0;
    }
    // Rebuild the neighbour list now (e.g. after moving particles by hand).
    void rebuild();
    // Runs the checks of core/health.hpp now (also done every health.every
    // steps); throws DivergenceError.
    void check_health();
    [[nodiscard]] const HealthReport& health_report() const { return health_report_; }
    // The positive work of the walls and fixed particles on the free ones
    // since initialize(), J (counted while health checks are enabled).
    [[nodiscard]] double input_work() const { return input_work_; }

private:
    void compute_forces();
    [[nodiscard]] bool serial() const;
    // The closing half kick; `plain`: plain_integration() (the caller has it).
    void half_kick(bool plain);
    // True if the vectorised particle loops apply: no local damping, every
    // particle active and free (a property of the whole system).
    [[nodiscard]] bool plain_integration() const;
    double advance_walls();  // moves every wall by one step; returns the largest squared wall displacement since the last build
    // std::invalid_argument for a wall that turns without a reach (serial, before a step)
    void check_turning_walls() const;
    [[nodiscard]] bool needs_rebuild(double max_d2, double wall_d2) const;
    [[nodiscard]] bool team_loop() const;  // run() may keep one team of threads for many steps
    void run_team(std::uint64_t n_steps);
    // The team loop with controllers, force sources or an observer inside it.
    std::uint64_t run_team_staged(std::uint64_t n_steps, const StepObserver& after);
    // The end of a step after its drift: forces, closing half kick, input
    // work, step count and time (step(), and a team loop's step interrupted
    // by a neighbour build).
    void end_step(bool plain);
    // Each member's displacement since the last build, and the walls'.
    struct TeamDrift {
        struct alignas(64) Slot {
            double d2 = 0.0;
        };
        explicit TeamDrift(int team) : d2(static_cast<std::size_t>(team)) {}
        std::vector<Slot> d2;
        double wall_d2 = 0.0;
    };
    // [A] of a team loop's step, by member t: member 0 moves the walls, each
    // member drifts its own particles (with the last step's closing half kick
    // first when `kick`); after a barrier every member takes the same
    // decision: true when the neighbour list must be rebuilt.
    bool team_drift(TeamDrift& td, int t, bool plain, bool kick, const Vec3* x0, SpinBarrier& barrier);
    static void check_team_size(bool right_team, int team);  // std::runtime_error for another size (OMP_DYNAMIC)
    void health_baseline();     // the case's scales for the checks, at initialize()
    // kinetic energy of the free particles and their potential energy above
    // the lowest point at initialize() (0 below it), J
    [[nodiscard]] double mechanical_energy() const;
    void maybe_check_health() {
        if (health.enabled && steps_ - last_check_ >= health.every) check_health();
    }
    // Adds this step's work of the walls and the fixed particles on the free
    // particles, its positive part (core/health.hpp), after the forces of the
    // step are known; the fixed particles are those of the last rebuild.
    void account_input() {
        if (!health.enabled) return;
        double p = 0.0;
        for (const Wall& w : walls) p -= w.force.dot(w.velocity) + w.torque.dot(w.angular_velocity);
        for (const int i : fixed_list_)
            p -= particles.f[static_cast<std::size_t>(i)].dot(particles.v[static_cast<std::size_t>(i)]) +
                 particles.torque[static_cast<std::size_t>(i)].dot(particles.omega[static_cast<std::size_t>(i)]);
        if (p > 0.0) input_work_ += p * dt_;
    }
    static constexpr std::uint64_t k_team_steps = 100;  // steps per team region at most (re-balancing between)
    // Inside a parallel region: the particles this thread integrates, the
    // same contiguous block the contact kernel sweeps for it
    // (ContactModel::particle_block), so that each particle's data stays with one core all step
    // (a particle integrated on one core and swept on the other costs cache
    // line transfers every step).
    [[nodiscard]] RowBlock own_particles(int n) const;

    std::unique_ptr<ContactModel> contact_;
    std::vector<std::shared_ptr<ForceSource>> sources_;
    std::vector<std::function<void(Simulation&)>> controllers_;
    bool free_controllers_ = false;  // a controller sets free particles' motion
    NeighborGrid grid_;
    PairList list_;
    std::vector<Vec3> x_at_build_;
    std::vector<Vec3> wall_origin_at_build_;
    std::vector<double> wall_turned_at_build_;
    double dt_ = 0.0;
    double time_ = 0.0;
    std::uint64_t steps_ = 0;
    std::uint64_t team_steps_ = 0;
    bool initialized_ = false;
    // the checks' baseline (core/health.hpp)
    struct HealthBaseline {
        double v0 = 0.0, free_fall = 0.0, release = 0.0, input = 0.0, energy = 0.0, height = 0.0;
        double low = 0.0;   // the lowest point along g at initialize(): potential energy 0
        double mass = 0.0;  // of the free particles
    } health_base_;
    double input_work_ = 0.0;       // J, since initialize(): see account_input()
    std::vector<int> fixed_list_;   // active fixed particles at the last rebuild
    HealthReport health_report_;
    std::uint64_t last_check_ = 0;
};

}  // namespace shearlab
