// Neighbour search: a linked-cell grid builds a Verlet half list of pairs
// (i < j) whose surfaces are closer than the skin. The list is rebuilt only
// when some particle has moved more than half the skin since the last build
// (the classic Verlet criterion), so no contact can be missed in between.
//
// The list is CSR by the first index: the partners of i are
// partner[first[i] .. first[i+1]), sorted ascending. That makes the pair order a
// pure function of the positions (never of the thread count) and lets contact
// history move from an old list to a new one by a two-pointer merge per i.
// `jfirst/jpair` is the reverse incidence (the pairs in which a particle is the
// second member, ascending). `image` records, per pair, the periodic shift
// that gives the minimum image of x_i - x_j: positions are wrapped only at a
// build and then move less than half a skin, so the shift found at the build
// holds until the next one, and the force loop needs no per-pair min_image.
#pragma once

#include <cstdint>
#include <vector>

#include "core/domain.hpp"
#include "core/particles.hpp"

namespace shearlab {

struct PairList {
    std::vector<int> first;    // size N+1
    std::vector<int> partner;  // size P: j of each pair
    std::vector<int> owner;    // size P: i of each pair
    std::vector<int> jfirst;   // size N+1
    std::vector<int> jpair;    // size P: pair indices where the particle is j
    std::vector<std::uint8_t> image;  // size P: 0, or per axis a (bits 2a, 2a+1) 1: -L, 2: +L
    // Per wall, the particles (ascending) within r + skin of it at the build:
    // only these are tested against the wall until the next build.
    std::vector<std::vector<int>> wall_candidates;
    [[nodiscard]] std::size_t size() const { return partner.size(); }
    [[nodiscard]] std::size_t particles() const { return first.empty() ? 0 : first.size() - 1; }
};

// x_i - x_j of a pair shifted to its minimum image: the same arithmetic as
// Domain::min_image (d -= L or d += L, L = hi - lo) on the axes that change.
[[nodiscard]] inline Vec3 apply_image(Vec3 dx, std::uint8_t image, const Domain& d) {
    for (int a = 0; a < 3; ++a) {
        const int s = (image >> (2 * a)) & 3;
        if (s == 1) dx[a] -= d.hi[a] - d.lo[a];
        else if (s == 2) dx[a] += d.hi[a] - d.lo[a];
    }
    return dx;
}

// Maps every pair of `now` to its index in `old` (-1 if new). Deterministic,
// parallel over the first index.
void match_pairs(const PairList& old, const PairList& now, std::vector<int>& old_index, bool serial = false);

class NeighborGrid {
public:
    // Builds the half list of all active pairs with |xi - xj| < ri + rj + skin.
    void build(const Particles& p, const Domain& d, double skin, PairList& out);
    [[nodiscard]] std::size_t builds() const { return builds_; }
    bool serial = false;  // build on one thread (same list either way)

private:
    std::vector<int> cell_start_;
    std::vector<int> cell_items_;
    std::vector<int> cell_of_;
    std::size_t builds_ = 0;
};

}  // namespace shearlab
