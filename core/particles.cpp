#include "core/particles.hpp"

#include <algorithm>
#include <array>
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
    qw.push_back(1.0);
    qx.push_back(0.0);
    qy.push_back(0.0);
    qz.push_back(0.0);
    f.push_back(Vec3::Zero());
    torque.push_back(Vec3::Zero());
    return x.size() - 1;
}

void Particles::reserve(std::size_t n) {
    id.reserve(n); material.reserve(n); radius.reserve(n); mass.reserve(n);
    inv_mass.reserve(n); inertia.reserve(n); inv_inertia.reserve(n); fixed.reserve(n);
    active.reserve(n); x.reserve(n); v.reserve(n); omega.reserve(n);
    qw.reserve(n); qx.reserve(n); qy.reserve(n); qz.reserve(n);
    f.reserve(n); torque.reserve(n);
}

namespace {
template <class T>
void apply(std::vector<T>& v, const std::vector<std::size_t>& order) {
    std::vector<T> out;
    out.reserve(order.size());
    for (std::size_t k : order) out.push_back(v[k]);
    v = std::move(out);
}
}  // namespace

void Particles::permute(const std::vector<std::size_t>& order) {
    if (order.size() != size()) throw std::invalid_argument("permutation size does not match the particle count");
    apply(id, order); apply(material, order); apply(radius, order); apply(mass, order);
    apply(inv_mass, order); apply(inertia, order); apply(inv_inertia, order); apply(fixed, order);
    apply(active, order); apply(x, order); apply(v, order); apply(omega, order);
    apply(qw, order); apply(qx, order); apply(qy, order); apply(qz, order);
    apply(f, order); apply(torque, order);
}

std::vector<std::size_t> Particles::spatial_order(double cell) const {
    std::vector<std::size_t> order(size());
    for (std::size_t i = 0; i < order.size(); ++i) order[i] = i;
    if (size() == 0 || !(cell > 0.0)) return order;
    Vec3 lo = x.front(), hi = x.front();
    for (const Vec3& p : x) {
        lo = lo.cwiseMin(p);
        hi = hi.cwiseMax(p);
    }
    std::vector<std::array<long, 3>> key(size());
    for (std::size_t i = 0; i < size(); ++i)
        for (int a = 0; a < 3; ++a)
            key[i][static_cast<std::size_t>(a)] = static_cast<long>(std::floor((x[i][a] - lo[a]) / cell));
    // The axis with the most cells varies slowest and the one with the fewest
    // fastest: neighbours across the slow axis are then the fewest particles
    // apart in memory (a flat bed sorted z-slowest puts its vertical
    // neighbours a whole layer, ~10,000 particles at 100k, away). Ties keep z,
    // y, x.
    std::array<int, 3> axes{2, 1, 0};
    const auto cells = [&](int a) { return std::floor((hi[a] - lo[a]) / cell); };
    std::stable_sort(axes.begin(), axes.end(), [&](int a, int b) { return cells(a) > cells(b); });
    std::stable_sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) {
        for (int ax : axes) {
            const auto u = static_cast<std::size_t>(ax);
            if (key[a][u] != key[b][u]) return key[a][u] < key[b][u];
        }
        return false;
    });
    return order;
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
