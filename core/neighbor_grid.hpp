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
// second member, ascending), used by the deterministic gather.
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
    // Per wall, the particles (ascending) within r + skin of it at the build:
    // only these are tested against the wall until the next build.
    std::vector<std::vector<int>> wall_candidates;
    [[nodiscard]] std::size_t size() const { return partner.size(); }
    [[nodiscard]] std::size_t particles() const { return first.empty() ? 0 : first.size() - 1; }
};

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
