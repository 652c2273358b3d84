// Shared set-up for the bond physics tests: a Simulation with one material
// ("rock"), Hertz-Mindlin contacts, and a BondModel attached at t = 0.
#pragma once

#include <cmath>
#include <functional>
#include <memory>
#include <vector>

#include "bond/bond_model.hpp"
#include "contact/registry.hpp"
#include "core/exec/parallel.hpp"
#include "core/simulation.hpp"

namespace shearlab::bondtest {

inline Material rock() { return {"rock", 1.0e9, 0.25, 2600.0}; }  // G Pa, nu, rho kg/m^3

inline BondParams strong_params(double r_b) {
    BondParams p;
    p.radius = r_b;
    p.normal_stiffness = 2e12;  // N/m^3
    p.shear_stiffness = 8e11;   // N/m^3
    p.normal_strength = 1e30;   // Pa: unbreakable unless a test says otherwise
    p.shear_strength = 1e30;
    return p;
}

// The bond of the unit tests' 1 mm spheres (one material): radius 0.5 mm,
// stiffnesses 1e12 N/m^3, both strengths `strength` Pa.
inline BondTable unit_bond_table(double strength = 1e6) {
    BondParams p;
    p.radius = 0.5e-3;
    p.normal_stiffness = 1e12;
    p.shear_stiffness = 1e12;
    p.normal_strength = strength;
    p.shear_strength = strength;
    BondTable t(1);
    t.set(0, 0, p);
    return t;
}

// Extra forces from a callback (tip loads, drag).
class CallbackForce final : public ForceSource {
public:
    explicit CallbackForce(std::function<void(Particles&)> f) : f_(std::move(f)) {}
    void add_forces(Particles& p, const Domain&, double) override { f_(p); }

private:
    std::function<void(Particles&)> f_;
};

// Runs the enclosing test with `n` OpenMP threads and restores the previous
// count afterwards. Two-particle systems run serially: with two threads the
// OpenMP barriers cost more than the physics, badly so on a loaded machine.
class ThreadGuard {
public:
    explicit ThreadGuard(int n) : prev_(thread_count()) { set_thread_count(n); }
    ThreadGuard(ThreadGuard&& o) noexcept : prev_(o.prev_) { o.prev_ = 0; }
    ThreadGuard(const ThreadGuard&) = delete;
    ThreadGuard& operator=(const ThreadGuard&) = delete;
    ThreadGuard& operator=(ThreadGuard&&) = delete;
    ~ThreadGuard() {
        if (prev_ > 0) set_thread_count(prev_);
    }

private:
    int prev_;
};

struct Rig {
    ThreadGuard threads{1};
    Simulation sim;
    std::shared_ptr<BondModel> bonds;

    Rig(const BondParams& p, double dt, BondInstallRule rule = {2e-6, 1.0}, double restitution = 0.5) {
        const int m = sim.materials.add(rock());
        InteractionProps ip;
        ip.restitution = restitution;
        ip.friction = 0.5;
        sim.materials.set_interaction(m, m, ip);
        sim.set_contact_model(make_contact_model(LawSpec{}));
        BondTable t(1);
        t.set(0, 0, p);
        bonds = std::make_shared<BondModel>(t, rule);
        attach_bonds(sim, bonds, 0.0);
        dt_ = dt;
    }
    int add(double r, const Vec3& x, const Vec3& v = Vec3::Zero(), const Vec3& w = Vec3::Zero(), bool fixed = false) {
        const auto k = sim.particles.add(static_cast<std::int64_t>(sim.particles.size()), 0, r, rock().density, x, v, w);
        sim.particles.fixed[k] = fixed ? 1 : 0;
        return static_cast<int>(k);
    }
    void add_force(std::function<void(Particles&)> f) { sim.add_force_source(std::make_shared<CallbackForce>(std::move(f))); }
    // Sets the step (bond springs are far stiffer than the Rayleigh estimate
    // assumes, so the Rayleigh check is waived) and initialises.
    void start() {
        sim.set_time_step(dt_, true);
        sim.initialize();
    }
    // Steps until the first break (or max_steps); returns whether one happened.
    bool run_until_break(int max_steps) {
        for (int k = 0; k < max_steps; ++k) {
            sim.step();
            if (!bonds->break_events().empty()) return true;
        }
        return false;
    }

private:
    double dt_;
};

}  // namespace shearlab::bondtest
