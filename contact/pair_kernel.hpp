// The force loop for one contact law (compute-then-gather, STYLE.md 2.4,
// after MUSEN CalculateForcesPP):
//   phase 1, parallel over the first index i of the half list: evaluate each
//     pair, update its own history, write its own result slot;
//   phase 2, parallel over particles: sum the particle's pair results in the
//     fixed CSR order (+ as i, - as j), evaluate its wall contacts, and assign.
// No atomics, no per-thread copies; the summation order does not depend on the
// thread count, so 1 and N threads give bit-identical trajectories.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "contact/contact_geometry.hpp"
#include "contact/pair_input.hpp"
#include "core/contact_model.hpp"
#include "core/parallel.hpp"

namespace shearlab {

template <class Law>
class PairKernel final : public ContactModel {
public:
    using Params = typename Law::Params;
    using History = typename Law::History;

    explicit PairKernel(std::string label) : label_(std::move(label)) {}
    [[nodiscard]] std::string name() const override { return label_; }

    void setup(const MaterialTable& mats, std::size_t n_particles, std::size_t n_walls) override {
        n_mat_ = static_cast<std::size_t>(mats.size());
        table_.assign(n_mat_ * n_mat_, Params{});
        defined_.assign(n_mat_ * n_mat_, 0);
        for (int a = 0; a < mats.size(); ++a)
            for (int b = 0; b < mats.size(); ++b) {
                if (!mats.has_interaction(a, b)) continue;
                const auto s = static_cast<std::size_t>(a) * n_mat_ + static_cast<std::size_t>(b);
                table_[s] = Law::mix(PairInput{mats.material(a), mats.material(b), mats.interaction(a, b)});
                defined_[s] = 1;
            }
        wall_hist_.assign(n_walls, std::vector<History>(n_particles));
        wall_touch_.assign(n_walls, std::vector<std::uint8_t>(n_particles, 0));
        wall_f_.assign(n_walls, std::vector<Vec3>(n_particles, Vec3::Zero()));
        wall_t_.assign(n_walls, std::vector<Vec3>(n_particles, Vec3::Zero()));
        wall_k_.assign(n_walls, std::vector<double>(n_particles, 0.0));
        hist_.clear();
        touch_.clear();
        res_.clear();
    }

    [[nodiscard]] bool defined(int a, int b) const {
        return defined_[static_cast<std::size_t>(a) * n_mat_ + static_cast<std::size_t>(b)] != 0;
    }

    void remap(const PairList& old_list, const PairList& new_list) override {
        match_pairs(old_list, new_list, map_, serial_);
        std::vector<History> h(new_list.size());
        std::vector<std::uint8_t> t(new_list.size(), 0);
        const long P = static_cast<long>(new_list.size());
#pragma omp parallel for schedule(static) if (!serial_)
        for (long k = 0; k < P; ++k) {
            const int o = map_[static_cast<std::size_t>(k)];
            if (o >= 0 && static_cast<std::size_t>(o) < hist_.size()) {
                h[static_cast<std::size_t>(k)] = hist_[static_cast<std::size_t>(o)];
                t[static_cast<std::size_t>(k)] = touch_[static_cast<std::size_t>(o)];
            }
        }
        hist_ = std::move(h);
        touch_ = std::move(t);
        // a particle no longer near a wall has no contact history with it
        for (std::size_t w = 0; w < wall_touch_.size() && w < new_list.wall_candidates.size(); ++w) {
            std::vector<std::uint8_t> keep(wall_touch_[w].size(), 0);
            for (int i : new_list.wall_candidates[w]) keep[static_cast<std::size_t>(i)] = 1;
            for (std::size_t i = 0; i < keep.size(); ++i)
                if (!keep[i] && wall_touch_[w][i]) {
                    wall_touch_[w][i] = 0;
                    wall_hist_[w][i] = History{};
                }
        }
        res_.assign(new_list.size(), ContactForce{});
    }

    void compute(Particles& p, const PairList& list, std::vector<Wall>& walls, const Domain& d,
                 double dt) override {
        if (hist_.size() != list.size()) {  // first call after setup
            hist_.assign(list.size(), History{});
            touch_.assign(list.size(), 0);
            res_.assign(list.size(), ContactForce{});
        }
        const std::size_t n_chunks = (p.size() + k_reduce_chunk - 1) / k_reduce_chunk;
        partial_.assign(n_chunks * walls.size(), WallSum{});
        long pair_count = 0, wall_count = 0;
        if (serial_ || thread_count() == 1) {
            // One thread: accumulate each pair straight into both particles, in
            // ascending pair order. For every particle this is exactly the order
            // of the gather below (its pairs as j all precede its pairs as i), so
            // both paths give bit-identical forces.
            if (d.any_periodic())
                pairs<true, true>(p, list, d, dt, pair_count);
            else
                pairs<false, true>(p, list, d, dt, pair_count);
            add_walls(p, list, walls, dt, wall_count);
            reduce_walls(p.size(), walls.size());
        } else {
            // One parallel region: the implicit barrier after each `omp for`
            // orders the phases; fork/join is paid once.
#pragma omp parallel
            {
                if (d.any_periodic())
                    pairs<true, false>(p, list, d, dt, pair_count);
                else
                    pairs<false, false>(p, list, d, dt, pair_count);
                gather(p, list);
                add_walls(p, list, walls, dt, wall_count);
                reduce_walls(p.size(), walls.size());
            }
        }
        n_pair_contacts_ = static_cast<std::size_t>(pair_count);
        n_wall_contacts_ = static_cast<std::size_t>(wall_count);
        for (std::size_t wi = 0; wi < walls.size(); ++wi) {
            WallSum total;
            for (std::size_t c = 0; c < n_chunks; ++c) total += partial_[c * walls.size() + wi];
            walls[wi].force = -total.f;
            walls[wi].torque = -total.t;
            walls[wi].contacts = static_cast<int>(total.n);
            walls[wi].stiffness = total.k;
        }
    }

    [[nodiscard]] std::size_t pair_contacts() const override { return n_pair_contacts_; }
    [[nodiscard]] std::size_t wall_contacts() const override { return n_wall_contacts_; }

    void for_each_contact(const PairList& list, const std::function<void(const ContactRecord&)>& fn) const override {
        for (std::size_t k = 0; k < list.size() && k < touch_.size(); ++k) {
            if (!touch_[k]) continue;
            ContactRecord r;
            r.i = list.owner[k];
            r.j = list.partner[k];
            r.force_on_i = res_[k].f;
            r.fn = res_[k].fn;
            r.tangential_spring = hist_[k].tangential.spring;
            fn(r);
        }
        for (std::size_t w = 0; w < wall_touch_.size(); ++w)
            for (std::size_t i = 0; i < wall_touch_[w].size(); ++i) {
                if (!wall_touch_[w][i]) continue;
                ContactRecord r;
                r.i = static_cast<int>(i);
                r.j = -1 - static_cast<int>(w);
                r.force_on_i = wall_f_[w][i];
                r.fn = 0.0;
                r.tangential_spring = wall_hist_[w][i].tangential.spring;
                fn(r);
            }
    }

private:
    struct WallSum {
        Vec3 f = Vec3::Zero();
        Vec3 t = Vec3::Zero();
        long n = 0;
        double k = 0.0;
        WallSum& operator+=(const WallSum& o) {
            f += o.f;
            t += o.t;
            n += o.n;
            k += o.k;
            return *this;
        }
    };

    // Phase 1. Direct = false: inside the parallel region, each pair writes its
    // own result slot (gathered in phase 2). Direct = true: called outside any
    // parallel region (the orphaned `omp for` then runs on one thread), each
    // pair's force also goes straight to both particles in ascending pair
    // order, the gather's order, so both paths give bit-identical forces.
    template <bool Periodic, bool Direct>
    [[gnu::flatten]] void pairs(Particles& p, const PairList& list, const Domain& d, double dt, long& count) {
        const int N = static_cast<int>(list.particles());
        const Vec3* x = p.x.data();
        const Vec3* v = p.v.data();
        const Vec3* w = p.omega.data();
        const double* rad = p.radius.data();
        const double* mass = p.mass.data();
        const int* mat = p.material.data();
        const int* first = list.first.data();
        const int* partner = list.partner.data();
        Vec3* f = p.f.data();
        Vec3* tq = p.torque.data();
        History* hist = hist_.data();
        std::uint8_t* touch = touch_.data();
        ContactForce* res = res_.data();
        const Params* table = table_.data();
        const std::size_t nm = n_mat_;
#pragma omp for schedule(static) reduction(+ : count)
        for (int i = 0; i < N; ++i) {
            const int k_end = first[i + 1];
            if (first[i] == k_end) continue;
            const Vec3 xi = x[i];
            const double ri = rad[i];
            const std::size_t row = static_cast<std::size_t>(mat[i]) * nm;
            for (int k = first[i]; k < k_end; ++k) {
                const int j = partner[k];
                Vec3 dx = xi - x[j];
                if constexpr (Periodic) dx = d.min_image(dx);
                const double r2 = dx.squaredNorm();
                const double rs = ri + rad[j];
                if (r2 >= rs * rs) {
                    if (touch[k]) {
                        hist[k] = History{};
                        touch[k] = 0;
                    }
                    continue;
                }
                const double dist = std::sqrt(r2);
                const ContactGeometry g = pair_geometry(dx, dist, ri, rad[j], mass[i], mass[j], v[i], v[j], w[i], w[j]);
                res[k] = Law::evaluate(g, table[row + static_cast<std::size_t>(mat[j])], hist[k], dt);
                if constexpr (Direct) {
                    f[i] += res[k].f;
                    tq[i] += res[k].torque_i;
                    f[j] -= res[k].f;
                    tq[j] += res[k].torque_j;
                }
                touch[k] = 1;
                ++count;
            }
        }
    }

    // Phase 2 (inside the parallel region): per-particle sums in ascending pair
    // order (pairs as j first: they all precede the particle's own segment).
    void gather(Particles& p, const PairList& list) {
        const int N = static_cast<int>(p.size());
        const std::uint8_t* touch = touch_.data();
        const ContactForce* res = res_.data();
#pragma omp for schedule(static)
        for (int i = 0; i < N; ++i) {
            const auto ui = static_cast<std::size_t>(i);
            Vec3 f = Vec3::Zero(), t = Vec3::Zero();
            for (int s = list.jfirst[ui]; s < list.jfirst[ui + 1]; ++s) {
                const int k = list.jpair[static_cast<std::size_t>(s)];
                if (touch[k]) {
                    f -= res[k].f;
                    t += res[k].torque_j;
                }
            }
            for (int k = list.first[ui]; k < list.first[ui + 1]; ++k)
                if (touch[k]) {
                    f += res[k].f;
                    t += res[k].torque_i;
                }
            p.f[ui] += f;
            p.torque[ui] += t;
        }
    }

    // Wall contacts, added after the pair forces, wall by wall (so for every
    // particle in wall index order, whatever the thread count). Only the
    // candidates listed at the last neighbour build are tested.
    [[gnu::flatten]] void add_walls(Particles& p, const PairList& list, const std::vector<Wall>& walls, double dt,
                                    long& wall_count) {
        const std::size_t nw = walls.size();
        for (std::size_t wi = 0; wi < nw; ++wi) {
            const Wall& wall = walls[wi];
            const std::vector<int>& cand = list.wall_candidates[wi];
            const int nc = static_cast<int>(cand.size());
            auto& hist = wall_hist_[wi];
            auto& touch = wall_touch_[wi];
            auto& wf = wall_f_[wi];
            auto& wt = wall_t_[wi];
            auto& wk = wall_k_[wi];
#pragma omp for schedule(static) reduction(+ : wall_count)
            for (int c = 0; c < nc; ++c) {
                const auto ui = static_cast<std::size_t>(cand[static_cast<std::size_t>(c)]);
                const double ri = p.radius[ui];
                double dist = 0.0;
                Vec3 n;
                if (wall.closest(p.x[ui], ri, dist, n)) {
                    const ContactGeometry g = wall_geometry(dist, n, ri, p.mass[ui], p.v[ui], p.omega[ui], wall.velocity);
                    const std::size_t s = static_cast<std::size_t>(p.material[ui]) * n_mat_ + static_cast<std::size_t>(wall.material);
                    const ContactForce cf = Law::evaluate(g, table_[s], hist[ui], dt);
                    p.f[ui] += cf.f;
                    p.torque[ui] += cf.torque_i;
                    // the wall receives -( F, (x_i - o) x F + tau_i ) about its origin o
                    wf[ui] = cf.f;
                    wt[ui] = (p.x[ui] - wall.origin).cross(cf.f) + cf.torque_i;
                    wk[ui] = cf.kn;
                    touch[ui] = 1;
                    ++wall_count;
                } else if (touch[ui]) {
                    hist[ui] = History{};
                    touch[ui] = 0;
                }
            }
        }
    }

    // Phase 3 (inside the parallel region): wall reactions summed per fixed
    // chunk of particles; the chunks are added in order by the caller, so the
    // total does not depend on the thread count.
    void reduce_walls(std::size_t n, std::size_t nw) {
        if (nw == 0) return;
        const long n_chunks = static_cast<long>((n + k_reduce_chunk - 1) / k_reduce_chunk);
#pragma omp for schedule(static)
        for (long c = 0; c < n_chunks; ++c) {
            const std::size_t b = static_cast<std::size_t>(c) * k_reduce_chunk;
            const std::size_t e = std::min(n, b + k_reduce_chunk);
            for (std::size_t wi = 0; wi < nw; ++wi) {
                WallSum s;
                const auto& touch = wall_touch_[wi];
                for (std::size_t i = b; i < e; ++i)
                    if (touch[i]) {
                        s.f += wall_f_[wi][i];
                        s.t += wall_t_[wi][i];
                        s.k += wall_k_[wi][i];
                        ++s.n;
                    }
                partial_[static_cast<std::size_t>(c) * nw + wi] = s;
            }
        }
    }

    std::string label_;
    std::size_t n_mat_ = 0;
    std::vector<Params> table_;
    std::vector<std::uint8_t> defined_;
    std::vector<History> hist_;
    std::vector<std::uint8_t> touch_;
    std::vector<ContactForce> res_;
    std::vector<int> map_;
    std::vector<std::vector<History>> wall_hist_;
    std::vector<std::vector<std::uint8_t>> wall_touch_;
    std::vector<std::vector<Vec3>> wall_f_;
    std::vector<std::vector<Vec3>> wall_t_;
    std::vector<std::vector<double>> wall_k_;
    std::vector<WallSum> partial_;
    std::size_t n_pair_contacts_ = 0;
    std::size_t n_wall_contacts_ = 0;
};

}  // namespace shearlab
