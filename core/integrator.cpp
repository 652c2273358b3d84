#include "core/integrator.hpp"

#include <algorithm>
#include <cmath>
#include <iterator>

#include "core/exec/simd.hpp"

namespace shearlab {

namespace {
// Cundall's local non-viscous damping (Cundall 1987; PFC, YADE NewtonIntegrator):
// each component of the unbalanced force loses alpha |F_k| against the motion.
inline Vec3 local_damped(const Vec3& f, const Vec3& v, double alpha) {
    Vec3 out;
    for (int k = 0; k < 3; ++k) {
        const double sgn = v[k] > 0.0 ? 1.0 : (v[k] < 0.0 ? -1.0 : 0.0);
        out[k] = f[k] - alpha * std::abs(f[k]) * sgn;
    }
    return out;
}

// q += (0, a) q with a = (dt/2) w, then renormalised (first order; the
// orientation is a diagnostic and a frame for bonds, not an input to the
// forces). |q|^2 = 1 + e, e = O((h |w|)^2): for |e| < 1e-5 the series
// 1 - e/2 + 3e^2/8 equals 1/sqrt(1 + e) to rounding (next term 5|e|^3/16 <
// 1e-15). Both are computed and one selected, so that the vectorised loop
// and the particle-by-particle one share this code and its bits.
[[gnu::always_inline]] inline void turn_orientation(double& qw, double& qx, double& qy, double& qz, double ax,
                                                    double ay, double az) {
    const double nw = qw - ax * qx - ay * qy - az * qz;
    const double nx = qx + ax * qw + ay * qz - az * qy;
    const double ny = qy - ax * qz + ay * qw + az * qx;
    const double nz = qz + ax * qy - ay * qx + az * qw;
    const double n2 = nw * nw + nx * nx + ny * ny + nz * nz;
    const double e = n2 - 1.0;
    const double series = 1.0 - e * (0.5 - 0.375 * e);
    const double exact = 1.0 / std::sqrt(n2);
    const double inv = std::abs(e) < 1e-5 ? series : exact;
    qw = nw * inv;
    qx = nx * inv;
    qy = ny * inv;
    qz = nz * inv;
}

// One particle's closing half kick: v += dt/2 (F/m + g), w += dt/2 T/I.
[[gnu::always_inline]] inline void kick_particle(Particles& p, std::size_t u, double h, const Vec3& g, double alpha) {
    if (p.fixed[u] || !p.active[u]) return;
    if (alpha > 0.0) {
        p.v[u] += h * (local_damped(p.f[u] + p.mass[u] * g, p.v[u], alpha) * p.inv_mass[u]);
        p.omega[u] += h * p.inv_inertia[u] * local_damped(p.torque[u], p.omega[u], alpha);
    } else {
        p.v[u] += h * (p.f[u] * p.inv_mass[u] + g);
        p.omega[u] += h * p.inv_inertia[u] * p.torque[u];
    }
}

// One particle's opening half kick, drift and orientation update; zeroes its
// force and torque for the next sweep. Returns its squared displacement since
// the last neighbour build (x0), 0 if inactive.
[[gnu::always_inline]] inline double drift_particle(Particles& p, std::size_t u, double dt, double h, const Vec3& g, double alpha,
                             const Vec3* x0) {
    if (!p.active[u]) return 0.0;
    Vec3& v = p.v[u];
    Vec3& x = p.x[u];
    if (!p.fixed[u]) {
        const double im = p.inv_mass[u], ii = h * p.inv_inertia[u];
        if (alpha > 0.0) {  // Cundall local damping: fold it into the force and torque
            p.f[u] = local_damped(p.f[u] + p.mass[u] * g, v, alpha) - p.mass[u] * g;
            p.torque[u] = local_damped(p.torque[u], p.omega[u], alpha);
        }
        const Vec3& f = p.f[u];
        const Vec3& t = p.torque[u];
        v[0] += h * (f[0] * im + g[0]);
        v[1] += h * (f[1] * im + g[1]);
        v[2] += h * (f[2] * im + g[2]);
        Vec3& w = p.omega[u];
        w[0] += ii * t[0];
        w[1] += ii * t[1];
        w[2] += ii * t[2];
        turn_orientation(p.qw[u], p.qx[u], p.qy[u], p.qz[u], h * w[0], h * w[1], h * w[2]);
    }
    x[0] += dt * v[0];
    x[1] += dt * v[1];
    x[2] += dt * v[2];
    const double d0 = x[0] - x0[u][0], d1 = x[1] - x0[u][1], d2 = x[2] - x0[u][2];
    // the contact model accumulates into zeroed arrays (ContactModel::compute)
    p.f[u].setZero();
    p.torque[u].setZero();
    return d0 * d0 + d1 * d1 + d2 * d2;
}

// The particle loops when there is no local damping and every particle is
// active and free (plain_particles: a property of the whole system, so every
// thread count takes the same path): branch-free loops over raw doubles that
// GCC vectorises across particles (one particle at a time they cost ~9 ns
// each here, half of it the orientation). The arithmetic is kick_particle's and drift_particle's,
// statement by statement. Every particle must go through the same vector
// code (for_each_chunk): GCC contracts the scalar remainder and peeling loops
// into FMAs differently, and a particle's bits would then depend on where the
// thread blocks end, i.e. on the thread count.
constexpr int k_chunk = 16;

// The raw doubles of k_chunk particles (3 per vector, 4 per quaternion).
struct Chunk {
    double* v;
    double* x;
    double* f;
    const double* x0;
    const double* im;
    double* w;
    double* t;
    const double* ii;
    double* qw;  // the orientation by component
    double* qx;
    double* qy;
    double* qz;
};

// Closing half kick (Closing) then opening half kick and drift of the
// translation of one chunk; returns the largest squared displacement since x0
// of its first n_real particles (the others pad a partial chunk: they fall
// under gravity, and their displacement must not depend on where a thread's
// block ends).
template <bool Closing>
[[gnu::noipa]] double translation_chunk(const Chunk& c, int n_real, double dt, double h, double g0, double g1,
                                        double g2) {
    double* __restrict V = c.v;
    double* __restrict X = c.x;
    double* __restrict F = c.f;
    const double* __restrict X0 = c.x0;
    const double* __restrict IM = c.im;
    return simd_max<k_chunk>([&](int u) {
        const int k = 3 * u;
        const double im = IM[u];
        const double f0 = F[k], f1 = F[k + 1], f2 = F[k + 2];
        double v0 = V[k], v1 = V[k + 1], v2 = V[k + 2];
        if constexpr (Closing) {
            v0 += h * (f0 * im + g0);
            v1 += h * (f1 * im + g1);
            v2 += h * (f2 * im + g2);
        }
        v0 += h * (f0 * im + g0);
        v1 += h * (f1 * im + g1);
        v2 += h * (f2 * im + g2);
        V[k] = v0;
        V[k + 1] = v1;
        V[k + 2] = v2;
        const double x0n = X[k] + dt * v0, x1n = X[k + 1] + dt * v1, x2n = X[k + 2] + dt * v2;
        X[k] = x0n;
        X[k + 1] = x1n;
        X[k + 2] = x2n;
        const double d0 = x0n - X0[k], d1 = x1n - X0[k + 1], d2 = x2n - X0[k + 2];
        F[k] = 0.0;
        F[k + 1] = 0.0;
        F[k + 2] = 0.0;
        return u < n_real ? d0 * d0 + d1 * d1 + d2 * d2 : 0.0;
    });
}

// The same for the rotation: closing half kick (Closing), opening half kick
// and the orientation update of drift_particle (its series branch a select).
template <bool Closing>
[[gnu::noipa]] void rotation_chunk(const Chunk& c, double h) {
    double* __restrict W = c.w;
    double* __restrict T = c.t;
    double* __restrict QW = c.qw;
    double* __restrict QX = c.qx;
    double* __restrict QY = c.qy;
    double* __restrict QZ = c.qz;
    const double* __restrict II = c.ii;
    simd_for<k_chunk>([&](int u) {
        const int k = 3 * u;
        const double ii = h * II[u];
        const double t0 = T[k], t1 = T[k + 1], t2 = T[k + 2];
        double w0 = W[k], w1 = W[k + 1], w2 = W[k + 2];
        if constexpr (Closing) {
            w0 += ii * t0;
            w1 += ii * t1;
            w2 += ii * t2;
        }
        w0 += ii * t0;
        w1 += ii * t1;
        w2 += ii * t2;
        W[k] = w0;
        W[k + 1] = w1;
        W[k + 2] = w2;
        T[k] = 0.0;
        T[k + 1] = 0.0;
        T[k + 2] = 0.0;
    });
    // the orientation with the new spin (a loop of its own; the quaternions
    // are stored by component: as groups of 4 doubles GCC vectorised the
    // update within each quaternion, and a particle's bits then depended on
    // its place in the chunk)
    simd_for<k_chunk>([&](int u) {
        const int k = 3 * u;
        const double w0 = W[k], w1 = W[k + 1], w2 = W[k + 2];
        turn_orientation(QW[u], QX[u], QY[u], QZ[u], h * w0, h * w1, h * w2);
    });
}

// The closing half kick alone (kick_particle) of one chunk.
[[gnu::noipa]] void kick_chunk(const Chunk& c, double h, double g0, double g1, double g2) {
    double* __restrict V = c.v;
    double* __restrict W = c.w;
    const double* __restrict F = c.f;
    const double* __restrict T = c.t;
    const double* __restrict IM = c.im;
    const double* __restrict II = c.ii;
    simd_for<k_chunk>([&](int u) {
        const int k = 3 * u;
        const double im = IM[u], ii = h * II[u];
        V[k] += h * (F[k] * im + g0);
        V[k + 1] += h * (F[k + 1] * im + g1);
        V[k + 2] += h * (F[k + 2] * im + g2);
        W[k] += ii * T[k];
        W[k + 1] += ii * T[k + 1];
        W[k + 2] += ii * T[k + 2];
    });
}

// Calls fn(chunk, n_real) for the particles [b, e) of p, k_chunk at a time (x0: the
// positions at the last build; null for a kick, which reads none): in place,
// and a last partial chunk through a copy padded with zero vectors and unit
// quaternions, which is copied back. With a fixed trip count GCC makes each
// chunk function one block of vector code (no remainder, no peeling for
// alignment), so every particle runs the same instructions.
template <class Fn>
void for_each_chunk(Particles& p, int b, int e, const Vec3* x0, Fn&& fn) {
    const auto at = [&](int u) {
        const auto k = static_cast<std::size_t>(u);
        return Chunk{p.v[k].data(), p.x[k].data(), p.f[k].data(), x0 ? x0[k].data() : nullptr,
                     &p.inv_mass[k], p.omega[k].data(), p.torque[k].data(), &p.inv_inertia[k],
                     &p.qw[k], &p.qx[k], &p.qy[k], &p.qz[k]};
    };
    int u = b;
    for (; u + k_chunk <= e; u += k_chunk) fn(at(u), k_chunk);
    const int n = e - u;
    if (n <= 0) return;
    constexpr int n3 = 3 * k_chunk;
    double v[n3] = {}, x[n3] = {}, f[n3] = {}, xb[n3] = {}, w[n3] = {}, t[n3] = {};
    double im[k_chunk] = {}, ii[k_chunk] = {}, qw[k_chunk], qx[k_chunk] = {}, qy[k_chunk] = {}, qz[k_chunk] = {};
    std::fill(std::begin(qw), std::end(qw), 1.0);
    const Chunk src = at(u);
    const Chunk pad{v, x, f, xb, im, w, t, ii, qw, qx, qy, qz};
    // the fields of n particles from one chunk to another
    const auto move = [n](const Chunk& from, const Chunk& to) {
        const auto m3 = [n](const double* a, double* b_) { std::copy(a, a + 3 * n, b_); };
        const auto m1 = [n](const double* a, double* b_) { std::copy(a, a + n, b_); };
        m3(from.v, to.v);
        m3(from.x, to.x);
        m3(from.f, to.f);
        m3(from.w, to.w);
        m3(from.t, to.t);
        m1(from.qw, to.qw);
        m1(from.qx, to.qx);
        m1(from.qy, to.qy);
        m1(from.qz, to.qz);
    };
    move(src, pad);
    std::copy(src.im, src.im + n, im);
    std::copy(src.ii, src.ii + n, ii);
    if (src.x0) std::copy(src.x0, src.x0 + 3 * n, xb);
    fn(pad, n);
    move(pad, src);
}

}  // namespace

bool plain_particles(const Particles& p, double alpha) {
    if (alpha > 0.0) return false;
    unsigned bad = 0;
    const std::size_t n = p.size();
    for (std::size_t u = 0; u < n; ++u) bad |= static_cast<unsigned>(p.fixed[u]) | (1u - p.active[u]);
    return bad == 0;
}

void kick_range(Particles& p, int b, int e, bool plain, double h, const Vec3& g, double alpha) {
    if (!plain) {
        for (int i = b; i < e; ++i) kick_particle(p, static_cast<std::size_t>(i), h, g, alpha);
        return;
    }
    for_each_chunk(p, b, e, nullptr, [&](const Chunk& c, int) { kick_chunk(c, h, g[0], g[1], g[2]); });
}

double drift_range(Particles& p, int b, int e, bool plain, bool closing, double dt, double h, const Vec3& g,
                   double alpha, const Vec3* x0) {
    if (plain) {
        double m = 0.0;
        for_each_chunk(p, b, e, x0, [&](const Chunk& c, int n_real) {
            const double mc = closing ? translation_chunk<true>(c, n_real, dt, h, g[0], g[1], g[2])
                                      : translation_chunk<false>(c, n_real, dt, h, g[0], g[1], g[2]);
            m = std::max(m, mc);
            if (closing)
                rotation_chunk<true>(c, h);
            else
                rotation_chunk<false>(c, h);
        });
        return m;
    }
    double m = 0.0;
    for (int i = b; i < e; ++i) {
        const auto u = static_cast<std::size_t>(i);
        if (closing) kick_particle(p, u, h, g, alpha);
        m = std::max(m, drift_particle(p, u, dt, h, g, alpha, x0));
    }
    return m;
}

}  // namespace shearlab
