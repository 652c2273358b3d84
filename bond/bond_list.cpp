#include "bond/bond_list.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

#include "core/neighbor_grid.hpp"

namespace shearlab {

BondTable::BondTable(int n_materials)
    : n_(n_materials),
      params_(static_cast<std::size_t>(n_materials) * static_cast<std::size_t>(n_materials)),
      defined_(params_.size(), 0) {
    if (n_materials < 0) throw std::invalid_argument("bond table: negative number of materials");
}

void BondTable::set(int a, int b, const BondParams& p) {
    if (a < 0 || b < 0 || a >= n_ || b >= n_)
        throw std::invalid_argument("bond table: material index out of range (" + std::to_string(a) + ", " +
                                    std::to_string(b) + ") for " + std::to_string(n_) + " materials");
    params_[static_cast<std::size_t>(slot(a, b))] = p;
    params_[static_cast<std::size_t>(slot(b, a))] = p;
    defined_[static_cast<std::size_t>(slot(a, b))] = 1;
    defined_[static_cast<std::size_t>(slot(b, a))] = 1;
}

bool BondTable::has(int a, int b) const {
    if (a < 0 || b < 0 || a >= n_ || b >= n_) return false;
    return defined_[static_cast<std::size_t>(slot(a, b))] != 0;
}

const BondParams& BondTable::at(int a, int b) const {
    if (!has(a, b))
        throw std::invalid_argument("no bond parameters for material pair (" + std::to_string(a) + ", " +
                                    std::to_string(b) + ")");
    return params_[static_cast<std::size_t>(slot(a, b))];
}

bool BondTable::empty() const { return std::find(defined_.begin(), defined_.end(), 1) == defined_.end(); }

double BondInstallRule::max_gap(double r_i, double r_j) const {
    return std::max(contact_gap, (contact_radius_scale - 1.0) * (r_i + r_j));
}

void BondList::add(int pi, int pj, int pslot, const BondSection& sec, const BondState& s, double t) {
    i.push_back(pi);
    j.push_back(pj);
    slot.push_back(pslot);
    section.push_back(sec);
    state.push_back(s);
    intact.push_back(1);
    mode.push_back(static_cast<std::uint8_t>(BondBreak::none));
    birth_time.push_back(t);
    result.push_back(BondResult{});
    breaking.push_back(static_cast<std::uint8_t>(BondBreak::none));
}

void BondList::build_adjacency(std::size_t n_particles) {
    first.assign(n_particles + 1, 0);
    for (std::size_t b = 0; b < size(); ++b) {
        ++first[static_cast<std::size_t>(i[b]) + 1];
        ++first[static_cast<std::size_t>(j[b]) + 1];
    }
    for (std::size_t k = 0; k < n_particles; ++k) first[k + 1] += first[k];
    bond_of.assign(2 * size(), 0);
    std::vector<int> fill(first.begin(), first.end() - 1);
    // ascending bond index for every particle: a fixed summation order
    for (std::size_t b = 0; b < size(); ++b) {
        bond_of[static_cast<std::size_t>(fill[static_cast<std::size_t>(i[b])]++)] = static_cast<int>(b);
        bond_of[static_cast<std::size_t>(fill[static_cast<std::size_t>(j[b])]++)] = static_cast<int>(b);
    }
}

std::vector<BondCandidate> find_bond_candidates(const Particles& p, const Domain& d, const BondTable& table,
                                                const BondInstallRule& rule,
                                                const std::vector<std::int64_t>& existing) {
    std::vector<BondCandidate> out;
    if (p.size() < 2 || table.empty()) return out;
    const double rmax = p.max_radius();
    // search radius of the cell list; the exact test per pair follows
    const double skin = std::max(0.0, rule.max_gap(rmax, rmax)) * (1.0 + 1e-12) + 1e-15;
    NeighborGrid grid;
    PairList list;
    grid.build(p, d, skin, list);
    for (std::size_t k = 0; k < list.size(); ++k) {
        const int a = list.owner[k];
        const int b = list.partner[k];
        const auto ua = static_cast<std::size_t>(a), ub = static_cast<std::size_t>(b);
        if (!table.has(p.material[ua], p.material[ub])) continue;
        Vec3 dx = p.x[ua] - p.x[ub];
        if (d.any_periodic()) dx = d.min_image(dx);
        const double gap = dx.norm() - p.radius[ua] - p.radius[ub];
        if (!(gap < rule.max_gap(p.radius[ua], p.radius[ub]))) continue;
        const std::int64_t key = bond_key(a, b);
        if (std::binary_search(existing.begin(), existing.end(), key)) continue;
        out.push_back({a, b});
    }
    std::sort(out.begin(), out.end(),
              [](const BondCandidate& x, const BondCandidate& y) { return x.i != y.i ? x.i < y.i : x.j < y.j; });
    return out;
}

}  // namespace shearlab
