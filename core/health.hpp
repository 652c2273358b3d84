// Divergence and nonsense checks of the step loop (docs/reliability.md).
// Every `every` steps the simulation checks, over its active particles:
//   finite   positions, velocities, angular velocities, forces and torques
//            are finite numbers;
//   speed    no particle is faster than the bound of the case,
//              v_bound = speed_factor (v_0 + v_in + sqrt(2 |g| H) + v_release),
//            v_0 the fastest particle at initialize() (translation plus
//            omega R), v_in the fastest wall or fixed particle seen so far
//            (what the boundaries can give), H the extent of the particles and
//            walls along g (the largest free fall), and v_release the speed
//            the largest initial overlap can give back elastically:
//            the Hertz energy of an overlap delta between equal spheres,
//            (8/15) E* sqrt(R*) delta^(5/2), turned into the kinetic energy of
//            the reduced mass gives v ~ 0.6 sqrt(E*/rho) (delta/R)^(5/4), taken
//            here as c (delta_0/R)^(5/4) with c = sqrt(E/rho) of the stiffest
//            material (E >= E*: an upper bound); and at least a tenth of the
//            bar wave speed sqrt(E/rho) of the softest material (a case at rest
//            loaded only by forces has no speed of its own);
//   overlap  no pair overlaps by more than max_overlap_fraction of the smaller
//            radius, no particle and wall by more than that of its radius (at
//            the first check and every 4th after it: a pass over the pair list
//            costs about a step);
//   energy   the kinetic and gravitational potential energy of the free
//            particles, E = sum (m v^2 / 2 + I omega^2 / 2 + m |g| h), h the
//            height above the lowest particle or wall point at initialize(),
//            stays below
//              energy_factor (E_0 + W_in) + M v_rest^2 / 2,
//            E_0 = E at initialize() + M v_release^2 / 2 (the elastic energy
//            of the initial overlaps: at most that of the largest, see speed)
//            + the energy the force sources store then (bonds), W_in the
//            work of the walls and the fixed particles on the free particles
//            since initialize(), summed every step as the positive part of
//            the step's power -sum F_wall . v_wall - sum (f . v + tau . omega)
//            over the fixed particles (F the force the particles exert on
//            them), M the free mass and v_rest = 1 mm/s (a tolerance for a
//            case at rest). Sound: the elastic energy of the contacts and
//            bonds is >= 0, and contacts, dashpots, friction, local damping
//            and passive sources (ForceSource::passive(), the bonds) only
//            store or dissipate energy, so E <= E_0 + W_in exactly in
//            continuous time; energy_factor covers the time discretisation
//            (velocity Verlet's energy error, the power taken at the end of
//            each step). Dissipation makes it an upper bound that loosens as
//            the run goes on (a shear test dissipates most of W_in): it
//            catches energy created out of nothing (an unstable time step, a
//            force law or source that gives back more than it stored), not a
//            slow drift. Skipped (no count of the input) when a force source
//            is not passive or a controller sets the motion of free
//            particles (Simulation::ControllerReach::free_particles).
// A failed check throws DivergenceError naming the step, the time, the check
// and the particle (its id). The checks read the state only: results do not
// depend on them.
#pragma once

#include <cstdint>
#include <stdexcept>
#include <string>

namespace shearlab {

struct HealthLimits {
    bool enabled = true;
    std::uint64_t every = 64;          // steps between checks
    double speed_factor = 10.0;        // v_bound = factor x the case's speed scale
    // of the smaller radius: at 1 the smaller sphere's centre has reached the
    // other's surface. Soft calibrated beds under load reach 0.5 (the main
    // job: 0.50 at 12.6 mm), so the limit is above what a meaningful run does.
    double max_overlap_fraction = 1.0;
    // E <= energy_factor x (initial energy + input work) + tolerance (above);
    // 2: Verlet's energy error at the time steps used is a few percent
    double energy_factor = 2.0;
};

// What the checks saw (for run summaries and the documented margins).
struct HealthReport {
    std::uint64_t checks = 0;
    double speed_bound = 0.0;           // m/s, the bound at the last check
    double largest_speed_ratio = 0.0;   // max |v| / v_bound over the checks
    double largest_overlap_ratio = 0.0; // max (delta / r_min) / max_overlap_fraction
    double largest_energy_ratio = 0.0;  // max E / bound over the checks (energy counted)
    double input_work = 0.0;            // J, W_in at the last check
    // the largest overlap at initialize(), as a fraction of the smaller radius,
    // and who (ids; wall: the wall's index in `wall`, particle_b -1)
    double initial_overlap_fraction = 0.0;
    std::int64_t initial_overlap_a = -1, initial_overlap_b = -1;
    int initial_overlap_wall = -1;
};

class DivergenceError : public std::runtime_error {
public:
    DivergenceError(const std::string& check, std::uint64_t step, std::int64_t particle, const std::string& what)
        : std::runtime_error(what), check_(check), step_(step), particle_(particle) {}
    [[nodiscard]] const std::string& check() const { return check_; }
    [[nodiscard]] std::uint64_t step() const { return step_; }
    [[nodiscard]] std::int64_t particle() const { return particle_; }  // its id, -1 for the whole system

private:
    std::string check_;
    std::uint64_t step_;
    std::int64_t particle_;
};

}  // namespace shearlab
