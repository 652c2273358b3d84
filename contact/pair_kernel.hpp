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
        hist_.clear();
        touch_.clear();
        res_.clear();
    }

    [[nodiscard]] bool defined(int a, int b) const {
        return defined_[static_cast<std::size_t>(a) * n_mat_ + static_cast<std::size_t>(b)] != 0;
    }

    void remap(const PairList& old_list, const PairList& new_list) override {
        match_pairs(old_list, new_list, map_);
        std::vector<History> h(new_list.size());
        std::vector<std::uint8_t> t(new_list.size(), 0);
        const long P = static_cast<long>(new_list.size());
#pragma omp parallel for schedule(static)
        for (long k = 0; k < P; ++k) {
            const int o = map_[static_cast<std::size_t>(k)];
            if (o >= 0 && static_cast<std::size_t>(o) < hist_.size()) {
                h[static_cast<std::size_t>(k)] = hist_[static_cast<std::size_t>(o)];
                t[static_cast<std::size_t>(k)] = touch_[static_cast<std::size_t>(o)];
            }
        }
        hist_ = std::move(h);
        touch_ = std::move(t);
        res_.assign(new_list.size(), ContactForce{});
    }

    void compute(Particles& p, const PairList& list, std::vector<Wall>& walls, const Domain& d,
                 double dt) override {
        if (d.any_periodic())
            pairs<true>(p, list, d, dt);
        else
            pairs<false>(p, list, d, dt);
        gather(p, list, walls, dt);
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
    template <bool Periodic>
    void pairs(const Particles& p, const PairList& list, const Domain& d, double dt) {
        if (hist_.size() != list.size()) {  // first call after setup
            hist_.assign(list.size(), History{});
            touch_.assign(list.size(), 0);
            res_.assign(list.size(), ContactForce{});
        }
        const int N = static_cast<int>(list.particles());
        long count = 0;
        const Vec3* x = p.x.data();
        const Vec3* v = p.v.data();
        const Vec3* w = p.omega.data();
        const double* rad = p.radius.data();
        const double* mass = p.mass.data();
        const int* mat = p.material.data();
        const int* first = list.first.data();
        const int* partner = list.partner.data();
        History* hist = hist_.data();
        std::uint8_t* touch = touch_.data();
        ContactForce* res = res_.data();
        const Params* table = table_.data();
        const std::size_t nm = n_mat_;
#pragma omp parallel for schedule(static) reduction(+ : count)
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
                touch[k] = 1;
                ++count;
            }
        }
        n_pair_contacts_ = static_cast<std::size_t>(count);
    }

    void gather(Particles& p, const PairList& list, std::vector<Wall>& walls, double dt) {
        const int N = static_cast<int>(p.size());
        const std::size_t nw = walls.size();
        const Wall* wl = walls.data();
        long wall_count = 0;
#pragma omp parallel for schedule(static) reduction(+ : wall_count)
        for (int i = 0; i < N; ++i) {
            const auto ui = static_cast<std::size_t>(i);
            Vec3 f = Vec3::Zero(), t = Vec3::Zero();
            if (!p.active[ui]) {
                p.f[ui] = f;
                p.torque[ui] = t;
                continue;
            }
            for (int k = list.first[ui]; k < list.first[ui + 1]; ++k)
                if (touch_[static_cast<std::size_t>(k)]) {
                    f += res_[static_cast<std::size_t>(k)].f;
                    t += res_[static_cast<std::size_t>(k)].torque_i;
                }
            for (int s = list.jfirst[ui]; s < list.jfirst[ui + 1]; ++s) {
                const auto k = static_cast<std::size_t>(list.jpair[static_cast<std::size_t>(s)]);
                if (touch_[k]) {
                    f -= res_[k].f;
                    t += res_[k].torque_j;
                }
            }
            for (std::size_t wi = 0; wi < nw; ++wi) {
                double dist = 0.0;
                Vec3 n;
                const double ri = p.radius[ui];
                if (wl[wi].closest(p.x[ui], ri, dist, n)) {
                    const ContactGeometry g = wall_geometry(dist, n, ri, p.mass[ui], p.v[ui], p.omega[ui], wl[wi].velocity);
                    const std::size_t s = static_cast<std::size_t>(p.material[ui]) * n_mat_ + static_cast<std::size_t>(wl[wi].material);
                    const ContactForce c = Law::evaluate(g, table_[s], wall_hist_[wi][ui], dt);
                    f += c.f;
                    t += c.torque_i;
                    // reaction on the wall about its origin: -( (x_i - o) x F + tau_i )
                    wall_f_[wi][ui] = c.f;
                    wall_t_[wi][ui] = (p.x[ui] - wl[wi].origin).cross(c.f) + c.torque_i;
                    wall_touch_[wi][ui] = 1;
                    ++wall_count;
                } else if (wall_touch_[wi][ui]) {
                    wall_hist_[wi][ui] = History{};
                    wall_touch_[wi][ui] = 0;
                }
            }
            p.f[ui] = f;
            p.torque[ui] = t;
        }
        n_wall_contacts_ = static_cast<std::size_t>(wall_count);
        for (std::size_t wi = 0; wi < nw; ++wi) {
            const auto& touch = wall_touch_[wi];
            const auto& wf = wall_f_[wi];
            const auto& wt = wall_t_[wi];
            walls[wi].force = -deterministic_sum(p.size(), Vec3(Vec3::Zero()),
                                                 [&](std::size_t i) { return touch[i] ? wf[i] : Vec3(Vec3::Zero()); });
            walls[wi].torque = -deterministic_sum(p.size(), Vec3(Vec3::Zero()),
                                                  [&](std::size_t i) { return touch[i] ? wt[i] : Vec3(Vec3::Zero()); });
            walls[wi].contacts = static_cast<int>(deterministic_sum(p.size(), std::size_t{0},
                                                                    [&](std::size_t i) { return std::size_t{touch[i]}; }));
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
    std::size_t n_pair_contacts_ = 0;
    std::size_t n_wall_contacts_ = 0;
};

}  // namespace shearlab
