#include "bond/bond_model.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>

#include "bond/bond_lanes.hpp"
#include "core/exec/parallel.hpp"
#include "core/simulation.hpp"

namespace shearlab {

BondModel::BondModel(BondTable table, BondInstallRule rule) : table_(std::move(table)), rule_(rule) {
    if (!(rule_.contact_gap >= 0.0) || !std::isfinite(rule_.contact_gap))
        throw std::invalid_argument("bond contact gap must be a finite number >= 0 m, got " +
                                    std::to_string(rule_.contact_gap));
    if (!(rule_.contact_radius_scale >= 1.0) || !std::isfinite(rule_.contact_radius_scale))
        throw std::invalid_argument(
            "bond contact radius scale must be >= 1 (the contact radius cannot be smaller than the particle), got " +
            std::to_string(rule_.contact_radius_scale));
}

std::size_t BondModel::install(const Particles& p, const Domain& d, double t) {
    const std::vector<BondCandidate> c = find_bond_candidates(p, d, table_, rule_, keys_);
    if (c.empty()) return 0;
    std::vector<std::int64_t> fresh;
    fresh.reserve(c.size());
    for (const BondCandidate& e : c) {
        append_bond(p, d, e.i, e.j, t);
        fresh.push_back(bond_key(e.i, e.j));  // ascending: candidates are sorted by (i, j)
    }
    const auto mid = static_cast<std::ptrdiff_t>(keys_.size());
    keys_.insert(keys_.end(), fresh.begin(), fresh.end());
    std::inplace_merge(keys_.begin(), keys_.begin() + mid, keys_.end());
    bonds_.build_adjacency(p.size());
    recount();
    return c.size();
}

void BondModel::add_bond(const Particles& p, const Domain& d, int i, int j, double t) {
    const int n = static_cast<int>(p.size());
    if (i < 0 || j < 0 || i >= n || j >= n || i == j)
        throw std::invalid_argument("bond between particles " + std::to_string(i) + " and " + std::to_string(j) +
                                    ": indices must be distinct and in [0, " + std::to_string(n) + ")");
    if (i > j) std::swap(i, j);
    const auto ui = static_cast<std::size_t>(i), uj = static_cast<std::size_t>(j);
    const int ma = p.material[ui], mb = p.material[uj];
    if (!table_.has(ma, mb))
        throw std::invalid_argument("bond between particles " + std::to_string(p.id[ui]) + " and " +
                                    std::to_string(p.id[uj]) + ": no bond parameters for material pair (" +
                                    std::to_string(ma) + ", " + std::to_string(mb) + ")");
    const std::int64_t key = bond_key(i, j);
    const auto pos = std::lower_bound(keys_.begin(), keys_.end(), key);
    if (pos != keys_.end() && *pos == key)
        throw std::invalid_argument("particles " + std::to_string(p.id[ui]) + " and " + std::to_string(p.id[uj]) +
                                    " are already bonded (or were, before the bond broke)");
    keys_.insert(pos, key);
    append_bond(p, d, i, j, t);
    bonds_.build_adjacency(p.size());
    recount();
}

void BondModel::append_bond(const Particles& p, const Domain& d, int i, int j, double t) {
    const auto ui = static_cast<std::size_t>(i), uj = static_cast<std::size_t>(j);
    const int s = table_.slot(p.material[ui], p.material[uj]);
    const double r_b = table_.at_slot(s).bond_radius(p.radius[ui], p.radius[uj]);
    if (!(r_b > 0.0) || !std::isfinite(r_b))
        throw std::invalid_argument("bond radius must be a finite number > 0 m, got " + std::to_string(r_b));
    Vec3 dx = p.x[ui] - p.x[uj];
    if (d.any_periodic()) dx = d.min_image(dx);
    bonds_.add(i, j, s, bond_section(r_b), ParallelBond::initial(dx), t);
}

void BondModel::add_forces(Particles& p, const Domain& d, double dt) {
    if (bonds_.size() == 0) return;
    if (bonds_.first.size() != p.size() + 1) bonds_.build_adjacency(p.size());
    if (d.any_periodic())
        evaluate_bonds<true>(p, d, dt);
    else
        evaluate_bonds<false>(p, d, dt);
    gather(p);
}

template <bool Periodic>
void BondModel::evaluate_range(const Particles& p, const Domain& d, double dt, long begin, long end, Peaks& mine) {
    const int* bi = bonds_.i.data();
    const int* bj = bonds_.j.data();
    const int* slot = bonds_.slot.data();
    const BondSection* sec = bonds_.section.data();
    BondState* state = bonds_.state.data();
    const std::uint8_t* intact = bonds_.intact.data();
    BondResult* res = bonds_.result.data();
    std::uint8_t* breaking = bonds_.breaking.data();
    const Vec3* x = p.x.data();
    const Vec3* v = p.v.data();
    const Vec3* w = p.omega.data();
    const double* rad = p.radius.data();
    const std::uint8_t* active = p.active.data();
    const BondTable& table = table_;
    double my_s = mine.sigma, my_t = mine.tau;
    long my_breaks = 0;
    BondBatch batch;
    const auto flush = [&] {
        batch.evaluate(dt);
        for (int l = 0; l < batch.size(); ++l) {
            const int b = batch.bond(l);
            batch.state(l, state[b]);
            const BondStress st = batch.stress(l);
            my_s = std::max(my_s, st.tensile);
            my_t = std::max(my_t, st.shear);
            const BondBreak br = broken(st, table.at_slot(slot[b]));
            if (br != BondBreak::none) {
                breaking[b] = static_cast<std::uint8_t>(br);
                res[b] = BondResult{};  // a bond that breaks carries nothing from now on
                ++my_breaks;
            } else {
                res[b] = batch.result(l);
            }
        }
        batch.clear();
    };
    for (long b = begin; b < end; ++b) {
        if (!intact[b]) continue;
        const int i = bi[b], j = bj[b];
        if (!active[i] || !active[j]) {
            res[b] = BondResult{};
            continue;
        }
        Vec3 dx = x[i] - x[j];
        if constexpr (Periodic) dx = d.min_image(dx);
        batch.push(static_cast<int>(b), dx, rad[i], rad[j], v[i], v[j], w[i], w[j],
                   bond_springs(table.at_slot(slot[b]), sec[b]), sec[b], state[b]);
        if (batch.full()) flush();
    }
    if (batch.size() > 0) flush();
    mine = {my_s, my_t, mine.breaks + my_breaks};
}

template <bool Periodic>
void BondModel::evaluate_bonds(const Particles& p, const Domain& d, double dt) {
    const long B = static_cast<long>(bonds_.size());
    const Peaks before{peak_sigma_, peak_tau_, 0};
    const auto fold = [](Peaks& total, const Peaks& mine) {
        total.sigma = std::max(total.sigma, mine.sigma);
        total.tau = std::max(total.tau, mine.tau);
        total.breaks += mine.breaks;
    };
    const Peaks peaks = team_reduce(serial_, before, [&](Peaks& mine) {
        const IndexRange range = static_range(B, team_index(), team_size());
        evaluate_range<Periodic>(p, d, dt, static_cast<long>(range.begin), static_cast<long>(range.end), mine);
    }, fold);
    peak_sigma_ = peaks.sigma;
    peak_tau_ = peaks.tau;
    if (peaks.breaks > 0) apply_breaks(p);
}

void BondModel::begin_team(const Particles& p, int team) {
    if (bonds_.size() > 0 && bonds_.first.size() != p.size() + 1) bonds_.build_adjacency(p.size());
    member_peaks_.assign(static_cast<std::size_t>(team), PeakSlot{});
}

void BondModel::evaluate_member(const Particles& p, const Domain& d, double dt) {
    const int t = team_index();
    Peaks& mine = member_peaks_[static_cast<std::size_t>(t)].peaks;
    mine = {peak_sigma_, peak_tau_, 0};
    if (bonds_.size() == 0) return;
    const IndexRange range = static_range(static_cast<long>(bonds_.size()), t, team_size());
    if (d.any_periodic())
        evaluate_range<true>(p, d, dt, static_cast<long>(range.begin), static_cast<long>(range.end), mine);
    else
        evaluate_range<false>(p, d, dt, static_cast<long>(range.begin), static_cast<long>(range.end), mine);
}

void BondModel::combine(const Particles& p) {
    if (bonds_.size() == 0) return;
    long breaks = 0;
    for (const PeakSlot& s : member_peaks_) {
        peak_sigma_ = std::max(peak_sigma_, s.peaks.sigma);
        peak_tau_ = std::max(peak_tau_, s.peaks.tau);
        breaks += s.peaks.breaks;
    }
    if (breaks > 0) apply_breaks(p);
}

void BondModel::gather_member(Particles& p, RowBlock block) const {
    if (bonds_.size() == 0) return;
    gather_range(p, block.begin, std::min(static_cast<long>(block.end), static_cast<long>(bonds_.first.size()) - 1));
}

void BondModel::apply_breaks(const Particles& p) {
    // serial, in bond order: the event log does not depend on the thread count
    for (std::size_t b = 0; b < bonds_.size(); ++b) {
        if (bonds_.breaking[b] == static_cast<std::uint8_t>(BondBreak::none)) continue;
        BreakEvent e;
        e.time = clock_;
        e.bond = static_cast<int>(b);
        e.i = bonds_.i[b];
        e.j = bonds_.j[b];
        e.id_i = p.id[static_cast<std::size_t>(e.i)];
        e.id_j = p.id[static_cast<std::size_t>(e.j)];
        e.mode = static_cast<BondBreak>(bonds_.breaking[b]);
        e.state = bonds_.state[b];
        e.stress = bond_stress(bonds_.state[b], bonds_.section[b]);
        events_.push_back(e);
        bonds_.intact[b] = 0;
        bonds_.mode[b] = bonds_.breaking[b];
        bonds_.breaking[b] = static_cast<std::uint8_t>(BondBreak::none);
        bonds_.state[b].fn = 0.0;  // the stored energy is released (dissipated), never returned
        bonds_.state[b].ft.setZero();
        bonds_.state[b].mn = 0.0;
        bonds_.state[b].mt.setZero();
    }
    recount();
}

void BondModel::gather_range(Particles& p, long begin, long end) const {
    const int* first = bonds_.first.data();
    const int* bond_of = bonds_.bond_of.data();
    const int* bi = bonds_.i.data();
    const std::uint8_t* intact = bonds_.intact.data();
    const BondResult* res = bonds_.result.data();
    Vec3* f = p.f.data();
    Vec3* tq = p.torque.data();
    for (long k = begin; k < end; ++k) {
        if (first[k] == first[k + 1]) continue;
        Vec3 fs = Vec3::Zero(), ts = Vec3::Zero();
        for (int s = first[k]; s < first[k + 1]; ++s) {
            const int b = bond_of[s];
            if (!intact[b]) continue;
            if (bi[b] == k) {
                fs += res[b].force_i;
                ts += res[b].torque_i;
            } else {
                fs -= res[b].force_i;
                ts += res[b].torque_j;
            }
        }
        f[k] += fs;
        tq[k] += ts;
    }
}

void BondModel::gather(Particles& p) const {
    const long N = static_cast<long>(std::min(p.size(), bonds_.first.size() - 1));
    team_region(serial_, 0, [&] {
        const IndexRange range = static_range(N, team_index(), team_size());
        gather_range(p, static_cast<long>(range.begin), static_cast<long>(range.end));
    });
}

void BondModel::recount() {
    BondCounts c;
    c.total = bonds_.size();
    for (std::size_t b = 0; b < bonds_.size(); ++b) {
        if (bonds_.intact[b]) {
            ++c.intact;
            continue;
        }
        ++c.broken;
        switch (static_cast<BondBreak>(bonds_.mode[b])) {
            case BondBreak::tension: ++c.broken_tension; break;
            case BondBreak::shear: ++c.broken_shear; break;
            case BondBreak::compression: ++c.broken_compression; break;
            case BondBreak::none: break;
        }
    }
    counts_ = c;
}

double BondModel::elastic_energy() const {
    return deterministic_sum(bonds_.size(), 0.0, [&](std::size_t b) {
        if (!bonds_.intact[b]) return 0.0;
        return ParallelBond::elastic_energy(bonds_.state[b], params(b), bonds_.section[b]);
    });
}

double BondModel::characteristic_time(const Particles& p) const {
    double t_min = std::numeric_limits<double>::infinity();
    auto inv = [&](std::size_t k, const std::vector<double>& inverse) { return p.fixed[k] ? 0.0 : inverse[k]; };
    for (std::size_t b = 0; b < bonds_.size(); ++b) {
        if (!bonds_.intact[b]) continue;
        const auto i = static_cast<std::size_t>(bonds_.i[b]), j = static_cast<std::size_t>(bonds_.j[b]);
        const double inv_m = inv(i, p.inv_mass) + inv(j, p.inv_mass);  // 1/m*
        const double inv_i = inv(i, p.inv_inertia) + inv(j, p.inv_inertia);
        if (inv_m == 0.0 && inv_i == 0.0) continue;
        t_min = std::min(t_min, bond_spring_time(params(b), bonds_.section[b], inv_m, inv_i,
                                                 std::max(p.radius[i], p.radius[j])));
    }
    return std::isfinite(t_min) ? t_min : 0.0;
}

double bond_spring_time(const BondParams& prm, const BondSection& s, double inv_m, double inv_i, double lever) {
    const double k_n = prm.normal_stiffness * s.area, k_t = prm.shear_stiffness * s.area;
    const double k_tw = prm.shear_stiffness * s.polar, k_b = prm.normal_stiffness * 0.5 * s.polar;
    // translational springs, and the rotational springs including the shear
    // spring seen through the lever arm (k_t l^2)
    const double k_rot = std::max({k_tw, k_b, k_t * lever * lever});
    double t = std::numeric_limits<double>::infinity();
    if (inv_m > 0.0) t = std::min(t, std::sqrt(1.0 / (inv_m * std::max(k_n, k_t))));
    if (inv_i > 0.0) t = std::min(t, std::sqrt(1.0 / (inv_i * k_rot)));
    return t;
}

void attach_bonds(Simulation& sim, const std::shared_ptr<BondModel>& model, double bond_time) {
    if (!model) throw std::invalid_argument("attach_bonds: no bond model");
    if (!(bond_time >= 0.0) || !std::isfinite(bond_time))
        throw std::invalid_argument("bond time must be a finite number >= 0 s");
    sim.add_force_source(model);
    auto installed = std::make_shared<bool>(false);
    sim.add_controller([model, bond_time, installed](Simulation& s) {
        // the step that starts nearest to (at most half a step before) the bond time
        if (!*installed && s.time() + 0.5 * s.dt() >= bond_time) {
            model->install(s.particles, s.domain, s.time());
            *installed = true;
        }
        model->set_clock(s.time() + s.dt());  // forces are computed at the end-of-drift positions
    });
}

}  // namespace shearlab
