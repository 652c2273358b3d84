#include "core/particles.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace shearlab {

std::size_t Particles::add(std::int64_t pid, int mat, double r, double rho, const Vec3& pos,
                           const Vec3& vel, const Vec3& w) {
    if (!(r > 0.0)) throw std::invalid_argument("particle radius must be > 0 m");
    if (!(rho > 0.0)) throw std::invalid_argument("particle density must be > 0 kg/m^3");
    const double m = rho * 4.0 / 3.0 * k_pi * r * r * r;
    const double inert = 0.4 * m * r * r;
    id.push_back(pid);
    material.push_back(mat);
    radius.push_back(r);
    mass.push_back(m);
    inv_mass.push_back(1.0 / m);
    inertia.push_back(inert);
    inv_inertia.push_back(1.0 / inert);
    fixed.push_back(0);
    active.push_back(1);
    x.push_back(pos);
    v.push_back(vel);
    omega.push_back(w);
    q.push_back(Quat::Identity());
    f.push_back(Vec3::Zero());
    torque.push_back(Vec3::Zero());
    return x.size() - 1;
}

void Particles::reserve(std::size_t n) {
    id.reserve(n); material.reserve(n); radius.reserve(n); mass.reserve(n);
    inv_mass.reserve(n); inertia.reserve(n); inv_inertia.reserve(n); fixed.reserve(n);
    active.reserve(n); x.reserve(n); v.reserve(n); omega.reserve(n); q.reserve(n);
    f.reserve(n); torque.reserve(n);
}

double Particles::max_radius() const {
    double r = 0.0;
    for (double ri : radius) r = std::max(r, ri);
    return r;
}

double Particles::min_radius() const {
    if (radius.empty()) return 0.0;
    return *std::min_element(radius.begin(), radius.end());
}

double Particles::kinetic_energy() const {
    double e = 0.0;
    for (std::size_t i = 0; i < size(); ++i) {
        if (!active[i]) continue;
        e += 0.5 * mass[i] * v[i].squaredNorm() + 0.5 * inertia[i] * omega[i].squaredNorm();
    }
    return e;
}

double Particles::max_speed() const {
    double s = 0.0;
    for (std::size_t i = 0; i < size(); ++i)
        if (active[i]) s = std::max(s, v[i].squaredNorm());
    return std::sqrt(s);
}

}  // namespace shearlab
