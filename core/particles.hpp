// Particle store: structure of arrays (one std::vector per field), after the
// per-atom arrays of LAMMPS and MUSEN's SceneTypes. Hot kinematic fields are
// separate from cold ones so that the force loop streams only what it needs.
//
// Conventions: SI units; `id` is the stable, user-visible identifier; the
// array index never changes during a run (particles that leave a domain are
// flagged, not erased), so pair lists and bonds can be keyed by index.
#pragma once

#include <cstdint>
#include <vector>

#include "core/vec.hpp"

namespace shearlab {

struct Particles {
    // identity and constants
    std::vector<std::int64_t> id;
    std::vector<int> material;
    std::vector<double> radius;
    std::vector<double> mass;
    std::vector<double> inv_mass;
    std::vector<double> inertia;      // moment of inertia of a solid sphere, 2/5 m R^2
    std::vector<double> inv_inertia;
    std::vector<std::uint8_t> fixed;  // 1: position and velocity prescribed (not integrated)
    std::vector<std::uint8_t> active; // 0: removed from the simulation (left the domain)
    // state
    std::vector<Vec3> x;
    std::vector<Vec3> v;
    std::vector<Vec3> omega;
    // orientation (body to world), a unit quaternion stored by component so
    // that the integrator vectorises across particles (orientation())
    std::vector<double> qw, qx, qy, qz;
    // accumulators, zeroed every step
    std::vector<Vec3> f;
    std::vector<Vec3> torque;

    [[nodiscard]] std::size_t size() const { return x.size(); }
    [[nodiscard]] Quat orientation(std::size_t i) const { return Quat(qw[i], qx[i], qy[i], qz[i]); }

    // Adds a solid sphere of density rho; returns its index.
    std::size_t add(std::int64_t pid, int mat, double r, double rho, const Vec3& pos,
                    const Vec3& vel = Vec3::Zero(), const Vec3& w = Vec3::Zero());

    void reserve(std::size_t n);
    // Reorders every field: new index k holds the particle that was at order[k].
    void permute(const std::vector<std::size_t>& order);
    // The order that groups particles by cells of size `cell`, the axis with
    // the most cells slowest and the one with the fewest fastest, stable inside
    // a cell: neighbours end up close in memory (cf. LAMMPS atom sort).
    [[nodiscard]] std::vector<std::size_t> spatial_order(double cell) const;
    [[nodiscard]] double max_radius() const;
    [[nodiscard]] double min_radius() const;
    [[nodiscard]] double kinetic_energy() const;          // translational + rotational, J
    [[nodiscard]] double max_speed() const;               // m/s, active particles
};

}  // namespace shearlab
