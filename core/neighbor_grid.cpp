#include "core/neighbor_grid.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "core/exec/parallel_for.hpp"
#include "core/exec/team.hpp"

namespace shearlab {

namespace {

// particles a thread takes at a time in the two passes of a build (the cost
// of a particle varies with the density around it)
constexpr long k_build_chunk = 256;

struct GridShape {
    Vec3 origin;
    double cell = 0.0;
    std::array<int, 3> n{1, 1, 1};
    std::array<bool, 3> wrap{false, false, false};
};

}  // namespace

void NeighborGrid::build(const Particles& p, const Domain& d, double skin, PairList& out) {
    const int N = static_cast<int>(p.size());
    ++builds_;
    out.first.assign(static_cast<std::size_t>(N) + 1, 0);
    out.jfirst.assign(static_cast<std::size_t>(N) + 1, 0);
    out.partner.clear();
    out.owner.clear();
    out.jpair.clear();
    out.image.clear();
    if (N == 0) return;

    // Bounds: the periodic box along periodic axes, the particles' extent elsewhere.
    Vec3 lo = Vec3::Constant(1e300), hi = Vec3::Constant(-1e300);
    double rmax = 0.0;
    for (int i = 0; i < N; ++i) {
        if (!p.active[static_cast<std::size_t>(i)]) continue;
        lo = lo.cwiseMin(p.x[static_cast<std::size_t>(i)]);
        hi = hi.cwiseMax(p.x[static_cast<std::size_t>(i)]);
        rmax = std::max(rmax, p.radius[static_cast<std::size_t>(i)]);
    }
    if (rmax == 0.0) return;
    GridShape g;
    g.cell = 2.0 * rmax + skin;
    for (std::size_t a = 0; a < 3; ++a) {
        const int ai = static_cast<int>(a);
        if (d.periodic[a]) {
            const double L = d.hi[ai] - d.lo[ai];
            g.n[a] = std::max(1, static_cast<int>(std::floor(L / g.cell)));
            if (g.n[a] < 3)
                throw std::invalid_argument("periodic box is shorter than 3 neighbour cells (3 x (2 r_max + skin)) along an axis");
            g.origin[ai] = d.lo[ai];
            g.wrap[a] = true;
        } else {
            g.origin[ai] = lo[ai];
            const double span = hi[ai] - lo[ai];
            g.n[a] = std::max(1, static_cast<int>(std::floor(span / g.cell)) + 1);
        }
    }
    const double cell_len[3] = {
        g.wrap[0] ? (d.hi[0] - d.lo[0]) / g.n[0] : g.cell,
        g.wrap[1] ? (d.hi[1] - d.lo[1]) / g.n[1] : g.cell,
        g.wrap[2] ? (d.hi[2] - d.lo[2]) / g.n[2] : g.cell};
    const long n_cells = static_cast<long>(g.n[0]) * g.n[1] * g.n[2];
    if (n_cells > 200'000'000L) throw std::runtime_error("neighbour grid too large: particles spread too far apart");

    // Counting sort of particles into cells (ascending index inside a cell).
    cell_of_.assign(static_cast<std::size_t>(N), -1);
    cell_start_.assign(static_cast<std::size_t>(n_cells) + 1, 0);
    auto cell_coord = [&](const Vec3& x, std::size_t a) {
        const int ai = static_cast<int>(a);
        int c = static_cast<int>(std::floor((x[ai] - g.origin[ai]) / cell_len[a]));
        return std::clamp(c, 0, g.n[a] - 1);
    };
    for (int i = 0; i < N; ++i) {
        const auto ui = static_cast<std::size_t>(i);
        if (!p.active[ui]) continue;
        const int cx = cell_coord(p.x[ui], 0), cy = cell_coord(p.x[ui], 1), cz = cell_coord(p.x[ui], 2);
        const int c = (cz * g.n[1] + cy) * g.n[0] + cx;
        cell_of_[ui] = c;
        ++cell_start_[static_cast<std::size_t>(c) + 1];
    }
    for (long c = 0; c < n_cells; ++c) cell_start_[static_cast<std::size_t>(c) + 1] += cell_start_[static_cast<std::size_t>(c)];
    cell_items_.assign(static_cast<std::size_t>(cell_start_.back()), 0);
    {
        std::vector<int> fill(cell_start_.begin(), cell_start_.end() - 1);
        for (int i = 0; i < N; ++i) {
            const int c = cell_of_[static_cast<std::size_t>(i)];
            if (c >= 0) cell_items_[static_cast<std::size_t>(fill[static_cast<std::size_t>(c)]++)] = i;
        }
    }

    // Visits the candidate partners j > i of particle i within the cutoff.
    auto visit = [&](int i, auto&& emit) {
        const auto ui = static_cast<std::size_t>(i);
        const int c = cell_of_[ui];
        if (c < 0) return;
        const int cx = c % g.n[0], cy = (c / g.n[0]) % g.n[1], cz = c / (g.n[0] * g.n[1]);
        const Vec3 xi = p.x[ui];
        const double ri = p.radius[ui];
        int nb[3][3];
        int cnt[3];
        const int cc[3] = {cx, cy, cz};
        for (std::size_t a = 0; a < 3; ++a) {
            cnt[a] = 0;
            for (int o = -1; o <= 1; ++o) {
                int v = cc[a] + o;
                if (g.wrap[a]) v = (v + g.n[a]) % g.n[a];
                else if (v < 0 || v >= g.n[a]) continue;
                nb[a][cnt[a]++] = v;
            }
        }
        for (int az = 0; az < cnt[2]; ++az)
            for (int ay = 0; ay < cnt[1]; ++ay)
                for (int ax = 0; ax < cnt[0]; ++ax) {
                    const int cell = (nb[2][az] * g.n[1] + nb[1][ay]) * g.n[0] + nb[0][ax];
                    for (int s = cell_start_[static_cast<std::size_t>(cell)]; s < cell_start_[static_cast<std::size_t>(cell) + 1]; ++s) {
                        const int j = cell_items_[static_cast<std::size_t>(s)];
                        if (j <= i) continue;
                        const auto uj = static_cast<std::size_t>(j);
                        const Vec3 raw = xi - p.x[uj];
                        const Vec3 dx = d.any_periodic() ? d.min_image(raw) : raw;
                        const double cut = ri + p.radius[uj] + skin;
                        if (dx.squaredNorm() < cut * cut) {
                            std::uint8_t image = 0;
                            for (int a = 0; a < 3; ++a)
                                if (dx[a] != raw[a]) image |= static_cast<std::uint8_t>((dx[a] < raw[a] ? 1 : 2) << (2 * a));
                            emit(j, image);
                        }
                    }
                }
    };

    // Pass 1: count; pass 2: fill and sort each segment. Both parallel over i,
    // each i writing only its own slots, so the list is thread-count independent.
    parallel_for_dynamic(N, k_build_chunk, serial, [&](long li) {
        const int i = static_cast<int>(li);
        int count = 0;
        visit(i, [&](int, std::uint8_t) { ++count; });
        out.first[static_cast<std::size_t>(i) + 1] = count;
    });
    for (int i = 0; i < N; ++i) out.first[static_cast<std::size_t>(i) + 1] += out.first[static_cast<std::size_t>(i)];
    const auto P = static_cast<std::size_t>(out.first.back());
    out.partner.assign(P, 0);
    out.owner.assign(P, 0);
    out.image.assign(P, 0);
    team_region(serial, 0, [&] {
        std::vector<long> found;  // (j, image) packed, so that sorting by j carries the image
        team_for_dynamic(N, k_build_chunk, [&](long li) {
            const int i = static_cast<int>(li);
            found.clear();
            visit(i, [&](int j, std::uint8_t image) { found.push_back(static_cast<long>(j) << 8 | image); });
            std::sort(found.begin(), found.end());
            int k = out.first[static_cast<std::size_t>(i)];
            for (long e : found) {
                out.partner[static_cast<std::size_t>(k)] = static_cast<int>(e >> 8);
                out.image[static_cast<std::size_t>(k)] = static_cast<std::uint8_t>(e & 0xff);
                out.owner[static_cast<std::size_t>(k)] = i;
                ++k;
            }
        });
    });

    // Reverse incidence, ascending pair index per particle.
    for (std::size_t k = 0; k < P; ++k) ++out.jfirst[static_cast<std::size_t>(out.partner[k]) + 1];
    for (int i = 0; i < N; ++i) out.jfirst[static_cast<std::size_t>(i) + 1] += out.jfirst[static_cast<std::size_t>(i)];
    out.jpair.assign(P, 0);
    std::vector<int> fill(out.jfirst.begin(), out.jfirst.end() - 1);
    for (std::size_t k = 0; k < P; ++k)
        out.jpair[static_cast<std::size_t>(fill[static_cast<std::size_t>(out.partner[k])]++)] = static_cast<int>(k);
}

void match_pairs(const PairList& old, const PairList& now, std::vector<int>& old_index, bool serial) {
    old_index.assign(now.size(), -1);
    const int N = static_cast<int>(now.particles());
    const int N_old = static_cast<int>(old.particles());
    parallel_for(N, serial, [&](long li) {
        const int i = static_cast<int>(li);
        if (i >= N_old) return;
        int a = old.first[static_cast<std::size_t>(i)];
        const int a_end = old.first[static_cast<std::size_t>(i) + 1];
        for (int k = now.first[static_cast<std::size_t>(i)]; k < now.first[static_cast<std::size_t>(i) + 1]; ++k) {
            const int j = now.partner[static_cast<std::size_t>(k)];
            while (a < a_end && old.partner[static_cast<std::size_t>(a)] < j) ++a;
            if (a < a_end && old.partner[static_cast<std::size_t>(a)] == j) old_index[static_cast<std::size_t>(k)] = a;
        }
    });
}

}  // namespace shearlab
