// Storage for the bonds of a simulation (structure of arrays, no heap per
// bond), and the rule that decides which pairs get bonded.
//
// Bonds are keyed by particle index (indices never change during a run, see
// core/particles.hpp), sorted by (i, j) with i < j in the order they were
// installed. A broken bond keeps its slot (flag `intact` = 0) so that indices
// stay stable and the CSR particle -> bond adjacency never needs a rebuild
// except when bonds are added.
//
// Install rule (EDEM / PFC conventions): with surface gap g = |x_i - x_j| - r_i - r_j,
// a pair of materials (a, b) that has bond parameters is bonded when
//     g < max(contact_gap, (contact_radius_scale - 1) (r_i + r_j))
// i.e. either the absolute gap (PFC's "gap", m) or EDEM's contact radius given
// as a multiple of the physical radius (two contact spheres of radius s r_i and
// s r_j overlap). Overlapping pairs (g < 0) always qualify.
#pragma once

#include <cstdint>
#include <vector>

#include "bond/parallel_bond.hpp"
#include "core/domain.hpp"
#include "core/particles.hpp"

namespace shearlab {

// Bond parameters for every ordered material pair (symmetric n x n table).
class BondTable {
public:
    BondTable() = default;
    explicit BondTable(int n_materials);
    void set(int a, int b, const BondParams& p);  // both (a, b) and (b, a)
    [[nodiscard]] bool has(int a, int b) const;
    [[nodiscard]] int slot(int a, int b) const { return a * n_ + b; }
    [[nodiscard]] const BondParams& at_slot(int s) const { return params_[static_cast<std::size_t>(s)]; }
    [[nodiscard]] const BondParams& at(int a, int b) const;  // throws when not set
    [[nodiscard]] int materials() const { return n_; }
    [[nodiscard]] bool empty() const;

private:
    int n_ = 0;
    std::vector<BondParams> params_;
    std::vector<std::uint8_t> defined_;
};

struct BondInstallRule {
    double contact_gap = 0.0;           // m, >= 0
    double contact_radius_scale = 1.0;  // -, >= 1
    [[nodiscard]] double max_gap(double r_i, double r_j) const;
};

struct BondList {
    // per bond
    std::vector<int> i;
    std::vector<int> j;
    std::vector<int> slot;              // material-pair slot in the BondTable
    std::vector<BondSection> section;
    std::vector<BondState> state;
    std::vector<std::uint8_t> intact;   // 1 intact, 0 broken (gone for good)
    std::vector<std::uint8_t> mode;     // BondBreak of a broken bond
    std::vector<double> birth_time;     // s
    std::vector<BondResult> result;     // loads of the last pass (zero when not intact)
    std::vector<std::uint8_t> breaking; // BondBreak found in the last pass
    // CSR particle -> bonds, ascending bond index per particle
    std::vector<int> first;             // size N+1
    std::vector<int> bond_of;           // size 2 B

    [[nodiscard]] std::size_t size() const { return i.size(); }
    void add(int pi, int pj, int pslot, const BondSection& sec, const BondState& s, double t);
    void build_adjacency(std::size_t n_particles);
};

// Pairs (i < j) that qualify for a new bond under `rule` and `table`, in
// ascending (i, j) order, skipping the pairs in `existing` (sorted keys
// bond_key(i, j) of bonds already present, intact or broken).
[[nodiscard]] inline std::int64_t bond_key(int i, int j) {
    return (static_cast<std::int64_t>(i) << 32) | static_cast<std::int64_t>(static_cast<std::uint32_t>(j));
}

struct BondCandidate {
    int i = -1;
    int j = -1;
};
[[nodiscard]] std::vector<BondCandidate> find_bond_candidates(const Particles& p, const Domain& d,
                                                              const BondTable& table, const BondInstallRule& rule,
                                                              const std::vector<std::int64_t>& existing);

}  // namespace shearlab
