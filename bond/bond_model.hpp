// The bond force source: parallel bonds (bond/parallel_bond.hpp) acting in
// parallel with the contact law, added to the particle forces after the
// contacts every step (Simulation::add_force_source).
//
// Threading (STYLE.md 2.4): phase 1 runs in parallel over bonds, each bond
// updating its own state and writing its own result and break flag; the
// breaks found are then applied serially in bond order (event log, counts);
// phase 2 runs in parallel over particles and sums each particle's bonds
// through the CSR particle -> bond adjacency in ascending bond order. No
// atomics, no per-thread buffers: results are bit-identical for any thread
// count.
//
// Time: ForceSource::add_forces has no clock, so the model keeps one. Use
// `attach_bonds` (which installs the bonds at the bond time and keeps the clock
// in step with the simulation) or call `set_clock` before each step yourself.
// The clock is the time of the positions the forces are computed at.
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "bond/bond_list.hpp"
#include "core/contact_model.hpp"
#include "core/exec/partition.hpp"

namespace shearlab {

class Simulation;

struct BreakEvent {
    double time = 0.0;           // s
    int bond = -1;               // bond index
    int i = -1;                  // particle indices
    int j = -1;
    std::int64_t id_i = 0;       // stable particle ids
    std::int64_t id_j = 0;
    BondBreak mode = BondBreak::none;
    BondState state;             // loads at the break (after the update that broke it)
    BondStress stress;           // Pa
};

struct BondCounts {
    std::size_t total = 0;
    std::size_t intact = 0;
    std::size_t broken = 0;
    std::size_t broken_tension = 0;
    std::size_t broken_shear = 0;
    std::size_t broken_compression = 0;
};

class BondModel final : public ForceSource {
public:
    BondModel(BondTable table, BondInstallRule rule);

    // Bonds every qualifying pair not bonded before (intact or broken) at time
    // t (s); returns the number of new bonds. Bonds never form on their own.
    std::size_t install(const Particles& p, const Domain& d, double t);
    // Adds one bond by hand (tests, scene files listing bonds). Throws on a bad
    // pair, a material pair without bond parameters, or a duplicate.
    void add_bond(const Particles& p, const Domain& d, int i, int j, double t);

    void add_forces(Particles& p, const Domain& d, double dt) override;
    // The team form of add_forces (ForceSource): the same bond ranges, the
    // same serial breaks, the same per-particle sums.
    [[nodiscard]] bool team_parts() const override { return true; }
    void begin_team(const Particles& p, int team) override;
    void evaluate_member(const Particles& p, const Domain& d, double dt) override;
    void combine(const Particles& p) override;
    void gather_member(Particles& p, RowBlock block) const override;
    // Springs and dashpots between bonded particles, installed unstrained.
    [[nodiscard]] bool passive() const override { return true; }
    [[nodiscard]] double stored_energy() const override { return elastic_energy(); }
    void set_clock(double t) { clock_ = t; }
    [[nodiscard]] double clock() const { return clock_; }

    [[nodiscard]] const BondList& bonds() const { return bonds_; }
    [[nodiscard]] const BondTable& table() const { return table_; }
    [[nodiscard]] const BondInstallRule& rule() const { return rule_; }
    [[nodiscard]] BondCounts counts() const { return counts_; }
    [[nodiscard]] const std::vector<BreakEvent>& break_events() const { return events_; }
    [[nodiscard]] const BondParams& params(std::size_t bond) const { return table_.at_slot(bonds_.slot[bond]); }
    // Elastic energy stored in the intact bonds, J (deterministic sum).
    [[nodiscard]] double elastic_energy() const;
    // Largest tensile and shear stress (Pa) any bond has carried so far,
    // including the update that broke it.
    [[nodiscard]] double peak_tensile_stress() const { return peak_sigma_; }
    [[nodiscard]] double peak_shear_stress() const { return peak_tau_; }
    // The shortest oscillation time sqrt(m*/k) over the bonds' springs
    // (normal, shear with its rotational coupling, twist, bending), s. Velocity
    // Verlet is stable for dt < 2 sqrt(m*/k) for one spring; a particle with
    // several bonds needs less: keep dt <= 0.2 of this value (0 when no bonds).
    // Refused by the shear protocol above k_bond_step_limit x this value.
    [[nodiscard]] double characteristic_time(const Particles& p) const;

private:
    // the peaks are maxima and the breaks a count: the same for any team
    struct Peaks {
        double sigma = 0.0, tau = 0.0;
        long breaks = 0;
    };
    template <bool Periodic>
    void evaluate_bonds(const Particles& p, const Domain& d, double dt);
    // bonds [begin, end) updated, their results and break flags written
    template <bool Periodic>
    void evaluate_range(const Particles& p, const Domain& d, double dt, long begin, long end, Peaks& mine);
    void gather_range(Particles& p, long begin, long end) const;
    struct alignas(64) PeakSlot {
        Peaks peaks;
    };
    std::vector<PeakSlot> member_peaks_;  // one per team member (team form)
    void apply_breaks(const Particles& p);
    void gather(Particles& p) const;
    void recount();
    void append_bond(const Particles& p, const Domain& d, int i, int j, double t);

    BondTable table_;
    BondInstallRule rule_;
    BondList bonds_;
    std::vector<std::int64_t> keys_;  // sorted bond_key(i, j) of every bond ever made
    std::vector<BreakEvent> events_;
    BondCounts counts_;
    double clock_ = 0.0;
    double peak_sigma_ = 0.0;
    double peak_tau_ = 0.0;
};

// The shortest oscillation time sqrt(m*/k) of one bond's springs (the term of
// BondModel::characteristic_time): inv_m = 1/m_i + 1/m_j (1/kg), inv_i the
// same for the moments of inertia (1/(kg m^2); 0 for a fixed particle), lever
// the larger radius (m). Infinity when neither particle can move.
[[nodiscard]] double bond_spring_time(const BondParams& prm, const BondSection& s, double inv_m, double inv_i,
                                      double lever);

// A time step above this multiple of the bonds' characteristic time is
// refused before a run: velocity Verlet is unstable for dt > 2 sqrt(m*/k)
// even for one isolated spring (10 times the 0.2 that is advised), so such a
// run would blow up, not give data.
inline constexpr double k_bond_step_limit = 2.0;

// Adds `model` to `sim` as a force source and a controller that installs the
// bonds at the first step starting at or after `bond_time` (s; 0 = at the first
// step) and keeps the model's clock in step with the simulation.
void attach_bonds(Simulation& sim, const std::shared_ptr<BondModel>& model, double bond_time);

}  // namespace shearlab
