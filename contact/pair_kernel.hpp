// The force loop for one contact law (owner computes; STYLE.md 2.4 asks for
// a fixed summation order, this keeps it without a gather). The particles are
// split into contiguous index blocks, one per thread, balanced by pairs plus
// particles (the integration loops use the same blocks, so a particle's data
// stays with one core). Every pair (i < j) is evaluated by the thread owning
// i, in row order, and added to i, and to j if j is in the same block.
// A pair whose j lies in a later block (a cross pair: a thin layer, the
// particles being sorted spatially) is evaluated a second time by the thread
// owning j, from the same inputs, before that thread starts its rows: it adds
// the force to j only and never writes the pair's history. It reads the
// history the owner published at the end of the previous step (two buffers,
// alternating), so the two evaluations are bit-identical. No barrier, no
// kept results, no cache line written by two threads.
// Every particle thus sums its pairs in ascending pair order (as j, then as
// i), then its walls, whatever the number of threads or the block bounds: 1
// and N threads give bit-identical trajectories. No atomics, no per-thread
// force copies.
// Evaluation is batched: the touching pairs of a run of rows (128 listed
// pairs, ~64 contacts) are gathered into lane groups and evaluated together
// (pair_batch.hpp; 4 or 8 contacts per SIMD instruction for the laws with a
// lane form, batch_laws.hpp), then summed in the order above. Wall contacts are
// batched the same way (sphere-wall lanes).
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <stdexcept>
#include <string>
#include <vector>

#include "contact/contact_geometry.hpp"
#include "contact/pair_batch.hpp"
#include "contact/pair_input.hpp"
#include "core/contact_model.hpp"
#include "core/exec/parallel.hpp"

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
        uniform_particles_ = 0;
        hist_.clear();
        touch_.clear();
        pf_.clear();
        recorded_ = false;
        plan_team_ = 0;
    }

    [[nodiscard]] bool defined(int a, int b) const {
        return defined_[static_cast<std::size_t>(a) * n_mat_ + static_cast<std::size_t>(b)] != 0;
    }

    void remap(const PairList& old_list, const PairList& new_list) override {
        uniform_particles_ = 0;  // look at the materials again after every rebuild
        match_pairs(old_list, new_list, map_, serial_);
        std::vector<History> h(new_list.size());
        std::vector<std::uint8_t> t(new_list.size(), 0);
        const long P = static_cast<long>(new_list.size());
        parallel_for(P, serial_, [&](long k) {
            const int o = map_[static_cast<std::size_t>(k)];
            if (o >= 0 && static_cast<std::size_t>(o) < hist_.size()) {
                h[static_cast<std::size_t>(k)] = hist_[static_cast<std::size_t>(o)];
                t[static_cast<std::size_t>(k)] = touch_[static_cast<std::size_t>(o)];
            }
        });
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
        pf_.assign(record_ ? new_list.size() : 0, PairForce{});
        recorded_ = false;
        plan_team_ = 0;  // cross pairs are found again for the new list
        index_walls(new_list, new_list.particles());
    }

    void compute(Particles& p, const PairList& list, std::vector<Wall>& walls, const Domain& d,
                 double dt) override {
        const int team = prepare(p, list, walls, d);
        team_region(serial_, team, [&] { sweep_member(p, list, walls, d, dt); });
        // the blocks and cross pairs were made for `team` threads
        if (sweep_team_ != team)
            throw std::runtime_error("contact kernel: OpenMP ran " + std::to_string(sweep_team_) + " threads, " +
                                     std::to_string(team) + " were requested (is OMP_DYNAMIC set?)");
        finish(list, walls, static_cast<int>(p.size()));
    }

    int prepare(Particles& p, const PairList& list, std::vector<Wall>& walls, const Domain& d) override {
        if (list.size() >= (std::size_t{1} << 30))  // the sweep marks new contacts in the index's low bit
            throw std::length_error("contact kernel: " + std::to_string(list.size()) +
                                    " listed pairs; at most 2^30 are supported");
        if (hist_.size() != list.size()) {  // first call after setup
            hist_.assign(list.size(), History{});
            touch_.assign(list.size(), 0);
            plan_team_ = 0;
        }
        if (record_ && pf_.size() != list.size()) pf_.assign(list.size(), PairForce{});
        recorded_ = record_;
        if (wall_first_.size() != p.size() + 1) index_walls(list, p.size());
        const int team = serial_ ? 1 : thread_count();
        batches_.resize(static_cast<std::size_t>(team));
        wall_batches_.resize(batches_.size());
        select_.resize(batches_.size());
        counts_.resize(batches_.size());
        if (uniform_particles_ != p.size()) {  // once per neighbour build
            uniform_param_ = single_material_pair(p);
            uniform_particles_ = p.size();
        }
        uniform_wall_param_ = single_wall_pair(walls);
        wall_chunk_.resize(walls.size());
        for (auto& wc : wall_chunk_) wc.resize((p.size() + k_wall_chunk - 1) / k_wall_chunk);
        blocks_.check_team(team);
        // every k_rebalance_passes sweeps the blocks follow the threads'
        // measured speeds; any partition gives the same results
        if (blocks_.rebalance(team)) plan_team_ = 0;
        if (plan_team_ != team) plan_cross_pairs(list, team);  // after a rebuild or a re-balance
        periodic_ = d.any_periodic();
        return team;
    }

    void sweep_member(Particles& p, const PairList& list, const std::vector<Wall>& walls, const Domain& d,
                      double dt) override {
        Counts& c = counts_[static_cast<std::size_t>(team_index())];
        c.pairs = 0;
        c.walls = 0;
        if (periodic_)
            sweep<true>(p, list, walls, d, dt, c.pairs, c.walls);
        else
            sweep<false>(p, list, walls, d, dt, c.pairs, c.walls);
    }

    void finish(const PairList& list, std::vector<Wall>& walls, int n) override {
        ++sweeps_;
        blocks_.count_pass();
        long pairs = 0, wall_pairs = 0;
        for (int t = 0; t < sweep_team_; ++t) {
            pairs += counts_[static_cast<std::size_t>(t)].pairs;
            wall_pairs += counts_[static_cast<std::size_t>(t)].walls;
        }
        n_pair_contacts_ = static_cast<std::size_t>(pairs);
        n_wall_contacts_ = static_cast<std::size_t>(wall_pairs);
        reduce_walls(list, walls, n);
    }

    [[nodiscard]] RowBlock particle_block(const PairList& list, int t, int team) const override {
        return blocks_.block(list.first, t, team);
    }
    void add_thread_time(int t, double seconds) override { blocks_.add_time(t, seconds); }
    void set_thread_shares(const std::vector<double>& shares) override {
        blocks_.fix_shares(shares);
        plan_team_ = 0;
    }

    [[nodiscard]] std::size_t pair_contacts() const override { return n_pair_contacts_; }
    [[nodiscard]] std::size_t wall_contacts() const override { return n_wall_contacts_; }

    void for_each_contact(const PairList& list, const std::function<void(const ContactRecord&)>& fn) const override {
        if (!recorded_)
            throw std::logic_error("for_each_contact: call record_contacts(true) before the step whose contacts are wanted");
        for (std::size_t k = 0; k < list.size() && k < touch_.size(); ++k) {
            if (!touch_[k]) continue;
            ContactRecord r;
            r.i = list.owner[k];
            r.j = list.partner[k];
            r.force_on_i = pf_[k].f;
            r.fn = pf_[k].fn;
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

    // Per particle, the walls (ascending) it is a candidate for: the walls are
    // evaluated right after the particle's pairs, in wall index order.
    void index_walls(const PairList& list, std::size_t n) {
        wall_first_.assign(n + 1, 0);
        for (const auto& cand : list.wall_candidates)
            for (int i : cand) ++wall_first_[static_cast<std::size_t>(i) + 1];
        for (std::size_t i = 0; i < n; ++i) wall_first_[i + 1] += wall_first_[i];
        wall_ids_.assign(static_cast<std::size_t>(wall_first_.back()), 0);
        std::vector<int> fill(wall_first_.begin(), wall_first_.end() - 1);
        for (std::size_t w = 0; w < list.wall_candidates.size(); ++w)
            for (int i : list.wall_candidates[w])
                wall_ids_[static_cast<std::size_t>(fill[static_cast<std::size_t>(i)]++)] = static_cast<int>(w);
    }

    // The whole force pass of one thread (see the header). `count` and
    // `wall_count` are the thread's contact counts. The touching pairs of a
    // run of rows are gathered into the thread's batch and evaluated together
    // (pair_batch.hpp); the results are then summed in pair order.
    template <bool Periodic>
    [[gnu::flatten]] void sweep(Particles& p, const PairList& list, const std::vector<Wall>& walls, const Domain& d,
                                double dt, long& count, long& wall_count) {
        const int n_threads = team_size();
        const double t_start = n_threads > 1 ? thread_clock() : 0.0;
        const RowBlock blk = particle_block(list, team_index(), n_threads);
        PairBatch<Law>& batch = batches_[static_cast<std::size_t>(team_index())];
        PairBatch<Law>& wbatch = wall_batches_[static_cast<std::size_t>(team_index())];
        const int* first = list.first.data();
        const int* partner = list.partner.data();
        const std::uint8_t* image = list.image.data();
        const Vec3* x = p.x.data();
        const double* rad = p.radius.data();
        const int* mat = p.material.data();
        Vec3* f = p.f.data();
        Vec3* tq = p.torque.data();
        History* hist = hist_.data();
        std::uint8_t* touch = touch_.data();
        PairForce* pf = pf_.data();
        const bool record = recorded_;
        const Params* table = table_.data();
        const std::size_t nm = n_mat_;
        // Separation dx = x_i - x_j (minimum image) and r2 = |dx|^2 of pair k;
        // true if the spheres touch.
        const auto separation = [&](int i, int j, int k, Vec3& dx, double& r2) {
            dx = x[i] - x[j];
            if constexpr (Periodic)
                if (image[k]) dx = apply_image(dx, image[k], d);
            r2 = dx.squaredNorm();
            const double rs = rad[i] + rad[j];
            return r2 < rs * rs;
        };
        const bool uniform = uniform_param_ >= 0;  // one material pair: the lanes ignore param
        const auto param = [&](int i, int j) {
            return uniform ? 0 : static_cast<int>(static_cast<std::size_t>(mat[i]) * nm) + mat[j];
        };
        const int* owner = list.owner.data();
        // Tests the pairs k0 <= k < k1: those whose spheres touch join the
        // batch (touch flag set). Branch-free: whether two spheres touch is
        // close to a coin toss in a dense bed, which no branch predictor
        // learns over a list of 10^5 pairs. Every pair's index is written to
        // the next free slot, which advances only if the spheres touch, with
        // a flag for a contact that did not touch at the last step: it starts
        // from a zero history (a contact that ends leaves its history behind,
        // never read again: touch_ says it is not in contact). The touching
        // pairs then join the batch.
        std::vector<int>& sel = select_[static_cast<std::size_t>(team_index())];
        static const History k_fresh{};
        const auto gather = [&](int k0, int k1) {
            const auto span = static_cast<std::size_t>(k1 - k0);
            if (sel.size() < span) sel.resize(span);
            int* touching = sel.data();
            int n_touching = 0;
            for (int k = k0; k < k1; ++k) {
                Vec3 dx;
                double r2 = 0.0;
                const bool t = separation(owner[k], partner[k], k, dx, r2);
                touching[n_touching] = 2 * k + (touch[k] == 0 ? 1 : 0);
                n_touching += t ? 1 : 0;
                touch[k] = t ? 1 : 0;
            }
            // the separation again: cheaper than keeping it for every listed
            // pair (staging every pair into a lane cost the small bed 8 %)
            auto app = batch.appender(n_touching);
            for (int c = 0; c < n_touching; ++c) {
                const int k = touching[c] >> 1, i = owner[k], j = partner[k];
                Vec3 dx;
                double r2 = 0.0;
                separation(i, j, k, dx, r2);
                app.push(k, i, j, param(i, j), dx[0], dx[1], dx[2], r2, (touching[c] & 1) ? k_fresh : hist[k]);
            }
            batch.commit(app);
        };
        const int* cross_slot = cross_.slot.data();
        const History* pub_old = pub_[(sweeps_ + 1) & 1].data();  // published at the previous step
        if (n_threads > 1 && blk.begin > 0) {
            // The cross pairs reaching into this block, j by j in ascending
            // pair order (listed by plan_cross_pairs): they come first in
            // each of these particles' sums. Tested branch-free like the rows.
            const std::vector<int>& inc = cross_.incoming[static_cast<std::size_t>(team_index())];
            const int n_inc = static_cast<int>(inc.size());
            for (int c0 = 0; c0 < n_inc; c0 += k_batch_pairs_target) {
                const int n = std::min(k_batch_pairs_target, n_inc - c0);
                const int* ks = inc.data() + c0;
                if (sel.size() < static_cast<std::size_t>(n)) sel.resize(static_cast<std::size_t>(n));
                int* touching = sel.data();
                int n_touching = 0;
                for (int c = 0; c < n; ++c) {
                    const int k = ks[c];
                    Vec3 dx;
                    double r2 = 0.0;
                    touching[n_touching] = k;
                    n_touching += separation(owner[k], partner[k], k, dx, r2) ? 1 : 0;
                }
                batch.clear();
                auto app = batch.appender(n_touching);
                for (int q = 0; q < n_touching; ++q) {
                    const int k = touching[q], i = owner[k], j = partner[k];
                    Vec3 dx;
                    double r2 = 0.0;
                    separation(i, j, k, dx, r2);
                    app.push(k, i, j, param(i, j), dx[0], dx[1], dx[2], r2, pub_old[cross_slot[k]]);
                }
                batch.commit(app);
                batch.evaluate(p, table, uniform_param_, dt);
                for (int l = 0; l < batch.size(); ++l) {
                    const auto out = batch.lane(l);
                    const int j = batch.partner(l);
                    f[j] -= out.force();
                    tq[j] += out.torque_j();
                }
            }
        }
        // Runs of rows; each run's pairs and wall contacts are gathered,
        // evaluated, then summed: the pairs in pair order (j receives its
        // share if it is in this block), then the wall contacts (by row, in
        // wall order). No later row adds to a particle of the run except as
        // its i, so each particle still sums its pairs before its walls, in
        // the order the header gives.
        for (int r0 = blk.begin; r0 < blk.end;) {
            batch.clear();
            wbatch.clear();
            int r1 = r0;
            while (r1 < blk.end && first[r1] - first[r0] < k_batch_pairs_target) ++r1;
            gather(first[r0], first[r1]);
            for (int r = r0; r < r1; ++r) gather_walls(p, walls, r, wbatch);
            batch.evaluate(p, table, uniform_param_, dt);
            wbatch.evaluate_walls(p, table, uniform_wall_param_, dt);
            count += batch.size();
            wall_count += wbatch.size();
            const int n_lanes = batch.size(), n_wall_lanes = wbatch.size();
            // raw doubles: through Vec3 temporaries GCC spilled the force to
            // the stack and read it back (a store-forwarding stall a lane)
            double* fd = f->data();
            double* td = tq->data();
            constexpr int L = k_simd_lanes;
            // The sums of the row's own particle i are kept in registers while
            // its pairs come (they come row by row): the same additions in the
            // same order as adding into memory, without a store and a load a
            // lane. No lane of the run writes to that i as a partner (j != i),
            // and the partners' sums go to memory at once.
            int cur = -1;
            double s0 = 0.0, s1 = 0.0, s2 = 0.0, u0 = 0.0, u1 = 0.0, u2 = 0.0;
            const auto flush = [&] {
                if (cur < 0) return;
                double* fi = fd + 3 * static_cast<std::size_t>(cur);
                double* ti = td + 3 * static_cast<std::size_t>(cur);
                fi[0] = s0;
                fi[1] = s1;
                fi[2] = s2;
                ti[0] = u0;
                ti[1] = u1;
                ti[2] = u2;
            };
            for (int l = 0; l < n_lanes; ++l) {
                const int i = batch.owner(l), j = batch.partner(l);
                const int k = batch.pair(l);
                const double* b = batch.fields(l);
                // every field is read before any sum is written (the sums
                // could alias the batch as far as the compiler knows)
                const double f0 = b[BF_F * L], f1 = b[(BF_F + 1) * L], f2 = b[(BF_F + 2) * L];
                const double a0 = b[BF_TI * L], a1 = b[(BF_TI + 1) * L], a2 = b[(BF_TI + 2) * L];
                const double c0 = b[BF_TJ * L], c1 = b[(BF_TJ + 1) * L], c2 = b[(BF_TJ + 2) * L];
                if (i != cur) {
                    flush();
                    cur = i;
                    const double* fi = fd + 3 * static_cast<std::size_t>(i);
                    const double* ti = td + 3 * static_cast<std::size_t>(i);
                    s0 = fi[0];
                    s1 = fi[1];
                    s2 = fi[2];
                    u0 = ti[0];
                    u1 = ti[1];
                    u2 = ti[2];
                }
                s0 += f0;
                s1 += f1;
                s2 += f2;
                u0 += a0;
                u1 += a1;
                u2 += a2;
                if (j < blk.end) {  // else j's thread adds it (a cross pair)
                    double* fj = fd + 3 * static_cast<std::size_t>(j);
                    double* tj = td + 3 * static_cast<std::size_t>(j);
                    fj[0] -= f0;
                    fj[1] -= f1;
                    fj[2] -= f2;
                    tj[0] += c0;
                    tj[1] += c1;
                    tj[2] += c2;
                }
                if (record) pf[k] = {Vec3(f0, f1, f2), b[BF_FN * L]};  // for for_each_contact
                auto* hk = reinterpret_cast<double*>(hist + k);
                for (int q = 0; q < PairBatch<Law>::NH; ++q) hk[q] = b[(BF_HIST + q) * L];
            }
            flush();
            for (int wl = 0; wl < n_wall_lanes; ++wl) add_wall(p, walls, wbatch, wl);
            r0 = r1;
        }
        // publish this block's cross-pair histories for the next step
        if (n_threads > 1) {
            History* pub_new = pub_[sweeps_ & 1].data();
            for (int i = blk.begin; i < blk.end; ++i)
                for (int k = first[i + 1] - 1; k >= first[i] && partner[k] >= blk.end; --k)
                    pub_new[cross_slot[k]] = touch[k] ? hist[k] : k_fresh;  // as the owner will read it
        }
        sum_wall_chunks(list, blk, static_cast<int>(p.size()));
        if (team_index() == 0) sweep_team_ = n_threads;
        if (n_threads > 1) blocks_.add_time(team_index(), thread_clock() - t_start);
    }

    // The cross pairs of a team of `team` threads (i and j in different
    // blocks) and their slots in the published-history buffers, which are
    // filled with the current histories (the previous step's, for the readers).
    void plan_cross_pairs(const PairList& list, int team) {
        std::vector<RowBlock> blocks(static_cast<std::size_t>(team));
        for (int t = 0; t < team; ++t) blocks[static_cast<std::size_t>(t)] = particle_block(list, t, team);
        cross_.build(list.first, list.partner, list.owner, list.jfirst, list.jpair, blocks);
        for (auto& pb : pub_) pb.assign(static_cast<std::size_t>(cross_.count), History{});
        auto& old = pub_[(sweeps_ + 1) & 1];
        for (std::size_t k = 0; k < cross_.slot.size(); ++k)
            if (cross_.slot[k] >= 0) old[static_cast<std::size_t>(cross_.slot[k])] = touch_[k] ? hist_[k] : History{};
        plan_team_ = team;
    }

    // The wall contacts of particle i into the batch, in wall index order;
    // only the candidates listed at the last neighbour build are tested. A
    // wall no longer touched loses its history.
    void gather_walls(const Particles& p, const std::vector<Wall>& walls, int i, PairBatch<Law>& wbatch) {
        const auto ui = static_cast<std::size_t>(i);
        for (int s = wall_first_[ui]; s < wall_first_[ui + 1]; ++s) {
            const auto wi = static_cast<std::size_t>(wall_ids_[static_cast<std::size_t>(s)]);
            const Wall& wall = walls[wi];
            double dist = 0.0;
            Vec3 nrm;
            if (wall.closest(p.x[ui], p.radius[ui], dist, nrm)) {
                const auto s_mat = static_cast<int>(static_cast<std::size_t>(p.material[ui]) * n_mat_) + wall.material;
                // a turning wall moves at its surface point nearest the centre
                const Vec3 vw = wall.turning() ? wall.point_velocity(p.x[ui] - dist * nrm) : wall.velocity;
                wbatch.push_wall(s, i, static_cast<int>(wi), s_mat, dist, nrm, vw, wall_hist_[wi][ui]);
            } else if (wall_touch_[wi][ui]) {
                wall_hist_[wi][ui] = History{};
                wall_touch_[wi][ui] = 0;
            }
        }
    }

    // Wall lane l (a contact of its owner i) added to i; the wall receives
    // -( F, (x_i - o) x F + tau_i ) about its origin o (reduce_walls).
    void add_wall(Particles& p, const std::vector<Wall>& walls, const PairBatch<Law>& wbatch, int l) {
        const auto ui = static_cast<std::size_t>(wbatch.owner(l));
        const auto wi = static_cast<std::size_t>(wbatch.partner(l));
        const auto out = wbatch.lane(l);
        const Vec3 fc = out.force();
        const Vec3 ti = out.torque_i();
        p.f[ui] += fc;
        p.torque[ui] += ti;
        wall_f_[wi][ui] = fc;
        wall_t_[wi][ui] = (p.x[ui] - walls[wi].origin).cross(fc) + ti;
        wall_k_[wi][ui] = out.kn();
        wall_touch_[wi][ui] = 1;
        out.history(wall_hist_[wi][ui]);
    }

    // Wall reactions: summed in particle order within fixed chunks of
    // k_wall_chunk particles, then chunk by chunk, whatever the number of
    // threads. A chunk that lies inside one thread's block is summed by that
    // thread at the end of its sweep (its particles' wall results are still
    // in its cache); the few chunks across a block boundary are summed here.
    static constexpr int k_wall_chunk = 64;
    struct ChunkRange {
        int lo = 0, hi = 0;  // chunks [lo, hi)
    };
    // The chunks wholly inside [b.begin, b.end) of n particles (the last,
    // shorter chunk ends at n).
    [[nodiscard]] static ChunkRange inner_chunks(const RowBlock& b, int n) {
        const int lo = (b.begin + k_wall_chunk - 1) / k_wall_chunk;
        const int hi = b.end == n ? (n + k_wall_chunk - 1) / k_wall_chunk : b.end / k_wall_chunk;
        return {lo, std::max(lo, hi)};
    }
    // Sum of wall wi's touching candidates with index in [lo, hi), ascending.
    [[nodiscard]] WallSum wall_sum(const std::vector<int>& cand, std::size_t wi, int lo, int hi) const {
        WallSum s;
        const auto& touch = wall_touch_[wi];
        for (auto it = std::lower_bound(cand.begin(), cand.end(), lo); it != cand.end() && *it < hi; ++it) {
            const auto ui = static_cast<std::size_t>(*it);
            if (!touch[ui]) continue;
            s.f += wall_f_[wi][ui];
            s.t += wall_t_[wi][ui];
            s.k += wall_k_[wi][ui];
            ++s.n;
        }
        return s;
    }
    // In the sweep: this thread's chunk sums.
    void sum_wall_chunks(const PairList& list, const RowBlock& blk, int n) {
        const ChunkRange cr = inner_chunks(blk, n);
        for (std::size_t wi = 0; wi < wall_chunk_.size() && wi < list.wall_candidates.size(); ++wi)
            for (int c = cr.lo; c < cr.hi; ++c)
                wall_chunk_[wi][static_cast<std::size_t>(c)] =
                    wall_sum(list.wall_candidates[wi], wi, c * k_wall_chunk, std::min(n, (c + 1) * k_wall_chunk));
    }
    void reduce_walls(const PairList& list, std::vector<Wall>& walls, int n) {
        const int n_chunks = (n + k_wall_chunk - 1) / k_wall_chunk;
        // which chunks the threads summed
        chunk_done_.assign(static_cast<std::size_t>(n_chunks), 0);
        for (int t = 0; t < sweep_team_; ++t) {
            const ChunkRange cr = inner_chunks(particle_block(list, t, sweep_team_), n);
            for (int c = cr.lo; c < cr.hi; ++c) chunk_done_[static_cast<std::size_t>(c)] = 1;
        }
        for (std::size_t wi = 0; wi < walls.size(); ++wi) {
            WallSum total;
            for (int c = 0; c < n_chunks; ++c)
                total += chunk_done_[static_cast<std::size_t>(c)]
                             ? wall_chunk_[wi][static_cast<std::size_t>(c)]
                             : wall_sum(list.wall_candidates[wi], wi, c * k_wall_chunk,
                                        std::min(n, (c + 1) * k_wall_chunk));
            walls[wi].force = -total.f;
            walls[wi].torque = -total.t;
            walls[wi].contacts = static_cast<int>(total.n);
            walls[wi].stiffness = total.k;
        }
    }

    // The table index every pair uses when all particles are of one material
    // (the lanes then read one parameter set), else -1.
    [[nodiscard]] int single_material_pair(const Particles& p) const {
        if (p.material.empty()) return -1;
        const int m = p.material[0];
        for (int q : p.material)
            if (q != m) return -1;
        return static_cast<int>(static_cast<std::size_t>(m) * n_mat_ + static_cast<std::size_t>(m));
    }

    // The table index every sphere-wall contact uses when the particles are
    // of one material and the walls of one, else -1.
    [[nodiscard]] int single_wall_pair(const std::vector<Wall>& walls) const {
        if (uniform_param_ < 0 || walls.empty()) return -1;
        const int m = walls[0].material;
        for (const Wall& w : walls)
            if (w.material != m) return -1;
        return uniform_param_ / static_cast<int>(n_mat_) * static_cast<int>(n_mat_) + m;
    }

    // listed pairs tested per run of rows (about half of them touch): enough
    // to fill the SIMD groups, few enough for the batch to stay in L1 cache
    // (128 with 8 lanes per group, 256 with 16)
    static constexpr int k_batch_pairs_target = 16 * k_simd_lanes;

    std::string label_;
    std::vector<PairBatch<Law>> batches_;  // one per thread
    std::vector<PairBatch<Law>> wall_batches_;  // one per thread: sphere-wall contacts
    std::vector<std::vector<int>> select_;      // one per thread: touching / ended pairs of a run of rows
    int uniform_param_ = -1;
    int uniform_wall_param_ = -1;
    std::size_t uniform_particles_ = 0;  // particle count uniform_param_ was found for (0: not yet)
    std::size_t n_mat_ = 0;
    std::vector<Params> table_;
    std::vector<std::uint8_t> defined_;
    std::vector<History> hist_;
    std::vector<std::uint8_t> touch_;
    // cross pairs (i and j in different blocks) and their published
    // histories, two buffers used alternately (sweeps_ parity)
    CrossPairPlan cross_;
    std::vector<History> pub_[2];
    int plan_team_ = 0;  // team size cross_ was made for (0: stale)
    BalancedBlocks blocks_;  // the particles of each thread (particle_block), timed by sweep and integration
    struct alignas(64) Counts {
        long pairs = 0;  // contacts of the thread's last sweep
        long walls = 0;
    };
    std::vector<Counts> counts_;  // one per thread
    bool periodic_ = false;       // the domain of the last prepare()
    std::uint64_t sweeps_ = 0;
    struct PairForce {
        Vec3 f = Vec3::Zero();
        double fn = 0.0;
    };
    std::vector<PairForce> pf_;  // every touching pair, for for_each_contact (when recording)
    bool recorded_ = false;      // pf_ holds the last step's forces
    std::vector<int> map_;
    std::vector<std::vector<History>> wall_hist_;
    std::vector<std::vector<std::uint8_t>> wall_touch_;
    std::vector<std::vector<Vec3>> wall_f_;
    std::vector<std::vector<Vec3>> wall_t_;
    std::vector<std::vector<double>> wall_k_;
    std::vector<std::vector<WallSum>> wall_chunk_;  // [wall][chunk]: sums of k_wall_chunk particles
    std::vector<std::uint8_t> chunk_done_;           // chunks summed by the threads this step
    int sweep_team_ = 1;                             // threads of the last sweep
    std::vector<int> wall_first_;  // per particle CSR into wall_ids_
    std::vector<int> wall_ids_;
    std::size_t n_pair_contacts_ = 0;
    std::size_t n_wall_contacts_ = 0;
};

}  // namespace shearlab
