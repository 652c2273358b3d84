// Velocity Verlet for translation and rotation, as LAMMPS fix nve/sphere:
//   v += dt/2 (F/m + g);  w += dt/2 T/I;  x += dt v;  q += dt/2 (0,w) q, normalised
//   forces at the new positions (with the half-step velocities)
//   v += dt/2 (F/m + g);  w += dt/2 T/I
// SI units (s, m/s^2). Particles flagged `fixed` move with their prescribed
// velocity; inactive particles do not move. With Cundall local damping
// (alpha > 0; Cundall 1987, as PFC and YADE's NewtonIntegrator) each component
// of the unbalanced force and torque loses alpha |F_k| against the motion.
//
// Two forms of the same arithmetic: particle by particle, and branch-free
// loops over chunks of 16 particles that GCC vectorises (when no particle is
// fixed or inactive and there is no local damping: plain_particles, a
// property of the whole system, so every thread count takes the same form).
// Each function works on a contiguous range [b, e) of particles, the range
// one thread owns (core/simulation.cpp splits the particles).
#pragma once

#include "core/particles.hpp"
#include "core/vec.hpp"

namespace shearlab {

// True if the vectorised loops apply to the whole system: no local damping,
// every particle active and free. (GCC does not vectorise the loops with
// selects for the other particles.)
[[nodiscard]] bool plain_particles(const Particles& p, double alpha);

// The closing half kick of the particles [b, e) (h = dt/2, g gravity), in
// chunks if `plain` (plain_particles), else particle by particle.
void kick_range(Particles& p, int b, int e, bool plain, double h, const Vec3& g, double alpha);

// Closing half kick (if `closing`: the previous step's, folded into this
// pass), opening half kick, drift and orientation of the particles [b, e);
// zeroes their forces and torques for the next force evaluation. Returns the
// largest squared displacement since the last neighbour build (x0: the
// positions then). In chunks if `plain` (plain_particles).
[[nodiscard]] double drift_range(Particles& p, int b, int e, bool plain, bool closing, double dt, double h,
                                 const Vec3& g, double alpha, const Vec3* x0);

}  // namespace shearlab
