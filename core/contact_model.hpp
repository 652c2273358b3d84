// The type-erased interface between the step loop and a contact law. The
// concrete class (contact/pair_kernel.hpp) is a template over the law, so the
// virtual call happens once per step around the whole loop, never per contact.
#pragma once

#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "core/domain.hpp"
#include "core/material.hpp"
#include "core/neighbor_grid.hpp"
#include "core/exec/parallel.hpp"
#include "core/particles.hpp"
#include "core/wall.hpp"

namespace shearlab {

// One active contact, for output and tests.
struct ContactRecord {
    int i = -1;
    int j = -1;  // particle index, or -1 - wall_index for a wall contact
    Vec3 force_on_i = Vec3::Zero();
    double fn = 0.0;
    Vec3 tangential_spring = Vec3::Zero();
};

// Whether a model's loops run on one thread: the simulation says when its
// system is too small for threads to pay. Both paths give bit-identical
// results; this only chooses the faster one.
class SerialSwitch {
public:
    void set_serial(bool serial) { serial_ = serial; }
    [[nodiscard]] bool serial() const { return serial_; }

protected:
    bool serial_ = true;
};

class ContactModel : public SerialSwitch {
public:
    virtual ~ContactModel() = default;
    [[nodiscard]] virtual std::string name() const = 0;
    // Precomputes the material-pair tables; sizes the wall histories.
    virtual void setup(const MaterialTable& mats, std::size_t n_particles, std::size_t n_walls) = 0;
    // Carries contact history from the old pair list to the new one.
    virtual void remap(const PairList& old_list, const PairList& new_list) = 0;
    // Adds the contact forces and torques to p.f and p.torque, which the caller
    // has zeroed, and assigns every wall's reaction.
    virtual void compute(Particles& p, const PairList& list, std::vector<Wall>& walls, const Domain& d,
                         double dt) = 0;

    // compute() in three parts, for a step loop that keeps one team of
    // threads for many steps (Simulation::run): prepare() once, serially,
    // before the team starts and again after every neighbour build (it may
    // move the thread blocks: the re-balancing happens only here);
    // sweep_member() by every member of the team, every step; finish() by one
    // member after all of them have swept (wall reactions, counts). compute()
    // must equal prepare + sweep_member on every thread + finish. A model
    // without the split returns 0 from prepare() and the loop calls compute().
    // prepare() returns the team size the blocks were made for.
    virtual int prepare(Particles& p, const PairList& list, std::vector<Wall>& walls, const Domain& d) {
        (void)p;
        (void)list;
        (void)walls;
        (void)d;
        return 0;
    }
    virtual void sweep_member(Particles& p, const PairList& list, const std::vector<Wall>& walls, const Domain& d,
                              double dt) {
        (void)p;
        (void)list;
        (void)walls;
        (void)d;
        (void)dt;
    }
    virtual void finish(const PairList& list, std::vector<Wall>& walls, int n_particles) {
        (void)list;
        (void)walls;
        (void)n_particles;
    }
    // The particles member t of a team of `team` threads handles in compute();
    // the step loop integrates the same ones on the same thread.
    [[nodiscard]] virtual RowBlock particle_block(const PairList& list, int t, int team) const {
        return row_block(list.first, t, team);
    }
    // Fractions of the work given to each thread (sum 1; empty: equal, and
    // re-balanced from the measured times). Results never depend on them.
    virtual void set_thread_shares(const std::vector<double>& shares) { (void)shares; }
    // Time thread t of a team spent on its particles outside compute() (the
    // integration loops), so that the shares balance the whole step. Called
    // from inside the parallel region by that thread.
    virtual void add_thread_time(int t, double seconds) {
        (void)t;
        (void)seconds;
    }
    [[nodiscard]] virtual std::size_t pair_contacts() const = 0;
    [[nodiscard]] virtual std::size_t wall_contacts() const = 0;
    // Keep every contact's force of the last step for for_each_contact. Off
    // by default: storing it costs a write per contact per step (at 20,000
    // particles 2 MB of memory traffic a step) that only outputs and tests use.
    void record_contacts(bool on) { record_ = on; }
    [[nodiscard]] bool recording_contacts() const { return record_; }
    // The contacts of the last step; std::logic_error unless record_contacts(true)
    // was set before that step.
    virtual void for_each_contact(const PairList& list, const std::function<void(const ContactRecord&)>& fn) const = 0;

protected:
    bool record_ = false;
};

// Extra forces added after the contacts (bonds, body forces, ...).
class ForceSource : public SerialSwitch {
public:
    virtual ~ForceSource() = default;
    virtual void on_rebuild(const PairList&) {}
    // Adds into p.f and p.torque; must be deterministic for any thread count.
    virtual void add_forces(Particles& p, const Domain& d, double dt) = 0;
    // add_forces in three parts, for the step loop that keeps one team of
    // threads for many steps (Simulation::run). A source that has them says
    // so in team_parts(); without them the loop is not used (every step then
    // calls add_forces). begin_team() runs serially before each team region;
    // inside it, every step, every member calls evaluate_member() (its share,
    // by team_index() and team_size(), kept inside the source), then after a
    // barrier member 0 calls combine() (the serial part), then after another
    // barrier every member calls gather_member() on its own particle block,
    // adding into p.f and p.torque of those particles only. Together they
    // must give add_forces' bits for any team.
    [[nodiscard]] virtual bool team_parts() const { return false; }
    virtual void begin_team(const Particles& p, int team) {
        (void)p;
        (void)team;
    }
    virtual void evaluate_member(const Particles& p, const Domain& d, double dt) {
        (void)p;
        (void)d;
        (void)dt;
    }
    virtual void combine(const Particles& p) { (void)p; }
    virtual void gather_member(Particles& p, RowBlock block) const {
        (void)p;
        (void)block;
    }
    // True if the forces act between particles only and store energy
    // (springs) or dissipate it (dashpots), never giving back more than they
    // stored: no energy input, so the energy check of core/health.hpp stays
    // on. False (the default) switches that check off.
    [[nodiscard]] virtual bool passive() const { return false; }
    // The energy the source stores now (J), read once at initialize() for the
    // energy check's budget.
    [[nodiscard]] virtual double stored_energy() const { return 0.0; }
};

}  // namespace shearlab
