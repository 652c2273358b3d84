// Batched evaluation of particle-particle contacts (the SIMD half of the force
// loop; pair_kernel.hpp decides the order in which the results are summed).
//
// The touching pairs of a run of rows are gathered into lanes. Lanes come in
// groups of k_simd_lanes; inside a group each field is a contiguous column of
// k_simd_lanes doubles (field f of lane l at f * k_simd_lanes + l), so one
// `omp simd` loop over the lanes of a group evaluates 4 or 8 contacts per
// instruction (BatchLaw<Law>, batch_laws.hpp). A law without a lane form is
// evaluated lane by lane with its own scalar code. The law's Params and
// History are plain structs of doubles; they move in and out field by field.
//
// Reproducibility: every pair contact is evaluated by this one path, in whole
// lane groups (the unused lanes of the last group hold an earlier contact or a
// stand-in; their results, possibly NaN, are ignored, and lanes never mix), so
// a contact's result never depends on where it falls in a batch, how many
// contacts share it, or the thread count.
#pragma once

#include <algorithm>
#include <cstddef>
#include <vector>

#include "contact/batch_laws.hpp"
#include "contact/contact_geometry.hpp"
#include "core/particles.hpp"

namespace shearlab {

template <class T>
inline constexpr int doubles_in = static_cast<int>(sizeof(T) / sizeof(double));

// One per thread (alignas: two threads' batches never share a cache line).
template <class Law>
class alignas(64) PairBatch {
public:
    using Params = typename Law::Params;
    using History = typename Law::History;
    static constexpr int NP = doubles_in<Params>;
    static constexpr int NH = doubles_in<History>;
    static_assert(sizeof(Params) == sizeof(double) * NP && alignof(Params) <= alignof(double),
                  "a contact law's Params must be a plain struct of doubles");
    static_assert(sizeof(History) == sizeof(double) * NH && alignof(History) <= alignof(double),
                  "a contact law's History must be a plain struct of doubles");

    // fields per lane (BatchField, batch_laws.hpp): separation, results, history
    static constexpr int N_FIELDS = BF_HIST + NH;

    // The results of one lane.
    class Lane {
    public:
        explicit Lane(const double* b) : b_(b) {}
        [[nodiscard]] Vec3 force() const { return get3(BF_F); }
        [[nodiscard]] Vec3 torque_i() const { return get3(BF_TI); }
        [[nodiscard]] Vec3 torque_j() const { return get3(BF_TJ); }
        [[nodiscard]] double fn() const { return b_[BF_FN * k_simd_lanes]; }
        [[nodiscard]] double kn() const { return b_[BF_KN * k_simd_lanes]; }
        void history(History& h) const {
            auto* hp = reinterpret_cast<double*>(&h);
            for (int q = 0; q < NH; ++q) hp[q] = b_[(BF_HIST + q) * k_simd_lanes];
        }

    private:
        [[nodiscard]] Vec3 get3(int f) const {
            return Vec3(b_[f * k_simd_lanes], b_[(f + 1) * k_simd_lanes], b_[(f + 2) * k_simd_lanes]);
        }
        const double* b_;
    };

    void clear() { n_ = 0; }
    [[nodiscard]] int size() const { return n_; }

    // Appends pair k = (i, j) that touches (dx = x_i - x_j, r2 = |dx|^2 <
    // (r_i + r_j)^2); `param` indexes the material-pair table of evaluate().
    void push(int k, int i, int j, int param, const Vec3& dx, double r2, const History& h) {
        double* b = append(k, i, j, param, h);
        for (int a = 0; a < 3; ++a) b[(BF_DX + a) * k_simd_lanes] = dx[a];
        b[BF_R2 * k_simd_lanes] = r2;
    }

    // Appends many pairs with no capacity check and no write to the batch
    // per lane: reserve `extra` lanes with appender(), push() into it (the
    // same fields as PairBatch::push), then commit(). Its pointers and count
    // are locals of the caller's loop, which a store through the batch's own
    // index arrays could otherwise alias (GCC reloaded them every lane).
    class Appender {
    public:
        void push(int k, int i, int j, int param, double dx, double dy, double dz, double r2, const History& h) {
            double* b = write_lane(pair_, owner_, partner_, param_, buf_, n_++, k, i, j, param, h);
            b[BF_DX * k_simd_lanes] = dx;
            b[(BF_DX + 1) * k_simd_lanes] = dy;
            b[(BF_DX + 2) * k_simd_lanes] = dz;
            b[BF_R2 * k_simd_lanes] = r2;
        }

    private:
        friend class PairBatch;
        Appender(PairBatch& b)
            : pair_(b.pair_.data()), owner_(b.owner_.data()), partner_(b.partner_.data()), param_(b.param_.data()),
              buf_(b.buf_.data()), n_(b.n_) {}
        int* pair_;
        int* owner_;
        int* partner_;
        int* param_;
        double* buf_;
        int n_;
    };
    [[nodiscard]] Appender appender(int extra) {
        while (n_ + extra > cap_) grow();
        return Appender(*this);
    }
    void commit(const Appender& a) { n_ = a.n_; }

    // Appends the contact of sphere i with wall `wall` (slot: the caller's
    // index of the pair): `dist` from the centre to the closest wall point,
    // `n` the unit normal from the wall to the centre, `v_wall` the wall's
    // velocity there (wall_geometry). A batch holds pairs or wall contacts,
    // never both.
    void push_wall(int slot, int i, int wall, int param, double dist, const Vec3& n, const Vec3& v_wall,
                   const History& h) {
        double* b = append(slot, i, wall, param, h);
        for (int a = 0; a < 3; ++a) {
            b[(BF_DX + a) * k_simd_lanes] = n[a];
            b[(BF_VW + a) * k_simd_lanes] = v_wall[a];
        }
        b[BF_R2 * k_simd_lanes] = dist;
    }

    // Evaluates every lane; the particles' v, w, radius and mass and the
    // material-pair parameters are read by index (history updated in place).
    // `uniform` >= 0: every lane uses table[uniform].
    void evaluate(const Particles& p, const Params* table, int uniform, double dt) { run<false>(p, table, uniform, dt); }
    // The same for a batch of sphere-wall contacts (push_wall).
    void evaluate_walls(const Particles& p, const Params* table, int uniform, double dt) {
        run<true>(p, table, uniform, dt);
    }

    [[nodiscard]] Lane lane(int l) const { return Lane(at(l)); }
    // lane l's fields as raw doubles: field f (BatchField) at [f * k_simd_lanes]
    [[nodiscard]] const double* fields(int l) const { return at(l); }
    [[nodiscard]] int pair(int l) const { return pair_[static_cast<std::size_t>(l)]; }
    [[nodiscard]] int owner(int l) const { return owner_[static_cast<std::size_t>(l)]; }
    [[nodiscard]] int partner(int l) const { return partner_[static_cast<std::size_t>(l)]; }

private:
    // Lane l's indices and history into the given arrays (the batch's, or an
    // Appender's copies of their pointers); returns the lane's first field.
    static double* write_lane(int* pair, int* owner, int* partner, int* param_of, double* buf, int l, int k, int i,
                              int j, int param, const History& h) {
        const auto u = static_cast<std::size_t>(l);
        pair[u] = k;
        owner[u] = i;
        partner[u] = j;
        param_of[u] = param;
        double* b = buf + offset(l);
        const auto* hp = reinterpret_cast<const double*>(&h);
        for (int q = 0; q < NH; ++q) b[(BF_HIST + q) * k_simd_lanes] = hp[q];
        return b;
    }

    // A new lane with its indices and history; returns its first field.
    double* append(int k, int i, int j, int param, const History& h) {
        if (n_ == cap_) grow();
        return write_lane(pair_.data(), owner_.data(), partner_.data(), param_.data(), buf_.data(), n_++, k, i, j,
                          param, h);
    }

    template <bool Walls>
    void run(const Particles& p, const Params* table, int uniform, double dt) {
        if (n_ == 0) return;
        BatchSource src;
        src.v = p.v.empty() ? nullptr : p.v[0].data();
        src.w = p.omega.empty() ? nullptr : p.omega[0].data();
        src.radius = p.radius.data();
        src.mass = p.mass.data();
        src.table = reinterpret_cast<const double*>(uniform >= 0 ? table + uniform : table);
        src.table_stride = NP;
        src.uniform = uniform >= 0;
        const int groups = (n_ + k_simd_lanes - 1) / k_simd_lanes;
        for (int g = 0; g < groups; ++g) {
            const std::size_t l0 = static_cast<std::size_t>(g) * k_simd_lanes;
            const LaneGroup grp{buf_.data() + static_cast<std::size_t>(g) * k_group, owner_.data() + l0,
                                partner_.data() + l0, param_.data() + l0};
            if constexpr (BatchLaw<Law>::available) {
                if constexpr (Walls)
                    BatchLaw<Law>::evaluate_walls(grp, src, dt);
                else
                    BatchLaw<Law>::evaluate(grp, src, dt);
            } else {
                const int used = std::min(k_simd_lanes, n_ - static_cast<int>(l0));
                for (int l = 0; l < used; ++l) scalar_lane<Walls>(grp, l, src, dt);
            }
        }
    }

    // doubles per lane group: N_FIELDS columns of k_simd_lanes lanes
    static constexpr std::size_t k_group = static_cast<std::size_t>(N_FIELDS) * k_simd_lanes;

    // Lane l of a group with the law's scalar code (laws without a BatchLaw form).
    template <bool Walls>
    static void scalar_lane(const LaneGroup& grp, int l, const BatchSource& src, double dt) {
        double* b = grp.b + l;
        const auto at = [&](int f) -> double& { return b[f * k_simd_lanes]; };
        const auto vec = [](const double* a, int i) { return Vec3(a[3 * i], a[3 * i + 1], a[3 * i + 2]); };
        const int i = grp.owner[l], j = grp.partner[l];
        const Vec3 dx(at(BF_DX), at(BF_DX + 1), at(BF_DX + 2));
        ContactGeometry g;
        if constexpr (Walls) {
            g = wall_geometry(at(BF_R2), dx, src.radius[i], src.mass[i], vec(src.v, i), vec(src.w, i),
                              Vec3(at(BF_VW), at(BF_VW + 1), at(BF_VW + 2)));
        } else {
            g = pair_geometry(dx, std::sqrt(at(BF_R2)), src.radius[i], src.radius[j], src.mass[i], src.mass[j],
                              vec(src.v, i), vec(src.v, j), vec(src.w, i), vec(src.w, j));
        }
        const Params& prm = reinterpret_cast<const Params*>(src.table)[src.uniform ? 0 : grp.param[l]];
        History h;
        auto* hp = reinterpret_cast<double*>(&h);
        for (int q = 0; q < NH; ++q) hp[q] = at(BF_HIST + q);
        const ContactForce out = Law::evaluate(g, prm, h, dt);
        for (int q = 0; q < NH; ++q) at(BF_HIST + q) = hp[q];
        for (int a = 0; a < 3; ++a) {
            at(BF_F + a) = out.f[a];
            at(BF_TI + a) = out.torque_i[a];
            if constexpr (!Walls) at(BF_TJ + a) = out.torque_j[a];
        }
        at(BF_FN) = out.fn;
        at(BF_KN) = out.kn;
    }

    // Adds lane groups. The unused lanes of the last group are evaluated
    // too by a lane form (results ignored): at first they hold a stand-in
    // (pair 0-0 at unit separation, zero history).
    void grow() {
        const int add = std::max(cap_, 8 * k_simd_lanes);
        buf_.resize(buf_.size() + static_cast<std::size_t>(add / k_simd_lanes) * k_group, 0.0);
        for (int l = cap_; l < cap_ + add; ++l) {
            at(l)[BF_DX * k_simd_lanes] = 1.0;
            at(l)[BF_R2 * k_simd_lanes] = 1.0;
        }
        cap_ += add;
        for (auto* v : {&pair_, &owner_, &partner_, &param_}) v->resize(static_cast<std::size_t>(cap_), 0);
    }

    // lane l's first field; field f is at [f * k_simd_lanes]
    static_assert((k_simd_lanes & (k_simd_lanes - 1)) == 0, "lanes per group must be a power of two");
    [[nodiscard]] static std::size_t offset(int l) {
        const auto u = static_cast<std::size_t>(l);
        return u / k_simd_lanes * k_group + u % k_simd_lanes;
    }
    double* at(int l) { return buf_.data() + offset(l); }
    [[nodiscard]] const double* at(int l) const { return buf_.data() + offset(l); }

    std::vector<double> buf_;  // lane groups, one after the other
    std::vector<int> pair_, owner_, partner_, param_;  // per lane: pair index, i, j, material pair
    int cap_ = 0;
    int n_ = 0;
};

}  // namespace shearlab
