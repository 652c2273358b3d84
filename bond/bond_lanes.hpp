// Batched evaluation of parallel bonds: the bonds of a block are gathered into
// groups of k_simd_lanes lanes, and one vector loop (simd_for) runs
// parallel_bond_kernel (bond/parallel_bond.hpp) and the peak stresses of the
// group across its lanes, as the contact lanes of contact/pair_batch.hpp do.
// Inside a group every field is a contiguous column (field f of lane l at
// f * k_simd_lanes + l).
//
// Reproducibility: every bond goes through this one path in whole groups
// (the unused lanes of the last group repeat a real bond; their results are
// ignored, lanes never mix), so a bond's result does not depend on where it
// falls in a group, how many bonds share it, or the thread count. A bond whose
// spin in the step exceeds the series limit of the finite rotations is
// evaluated again with the exact (trigonometric) form from its inputs: the
// results equal ParallelBond::evaluate bit for bit
// (tests/unit/test_bond_lanes.cpp).
#pragma once

#include <algorithm>

#include "bond/parallel_bond.hpp"
#include "core/exec/simd.hpp"

namespace shearlab {

class alignas(64) BondBatch {
public:
    // The fields of a lane.
    enum Field : int {
        DX = 0, RI = 3, RJ = 4, VI = 5, VJ = 8, WI = 11, WJ = 14,  // kinematics
        KN = 17, KT = 18, KTW = 19, KB = 20,                         // springs
        RAD = 21, AREA = 22, POLAR = 23,                             // section
        FN = 24, FT = 25, MN = 28, MT = 29, AXIS = 32, LEN = 35,     // state before the step
        OUT = 12,                                                    // state after: field + OUT
        F = 48, TI = 51, TJ = 54,                                    // loads on i and j
        SIG = 57, TAU = 58, SIGC = 59, T2 = 60,                      // stresses, largest rotation^2
        N_FIELDS = 61
    };

    void clear() { n_ = 0; }
    [[nodiscard]] int size() const { return n_; }
    [[nodiscard]] bool full() const { return n_ == k_simd_lanes; }
    [[nodiscard]] int bond(int l) const { return bond_[l]; }

    // Appends bond `b`: its separation dx = x_i - x_j, the kinematics of its
    // two particles, springs, section and state.
    void push(int b, const Vec3& dx, double r_i, double r_j, const Vec3& v_i, const Vec3& v_j, const Vec3& w_i,
              const Vec3& w_j, const BondSprings& k, const BondSection& sec, const BondState& s) {
        const int l = n_++;
        bond_[l] = b;
        set3(DX, l, dx);
        at(RI, l) = r_i;
        at(RJ, l) = r_j;
        set3(VI, l, v_i);
        set3(VJ, l, v_j);
        set3(WI, l, w_i);
        set3(WJ, l, w_j);
        at(KN, l) = k.k_n;
        at(KT, l) = k.k_t;
        at(KTW, l) = k.k_tw;
        at(KB, l) = k.k_b;
        at(RAD, l) = sec.radius;
        at(AREA, l) = sec.area;
        at(POLAR, l) = sec.polar;
        at(FN, l) = s.fn;
        set3(FT, l, s.ft);
        at(MN, l) = s.mn;
        set3(MT, l, s.mt);
        set3(AXIS, l, s.axis);
        at(LEN, l) = s.length;
    }

    // Evaluates every lane (the unused ones repeat lane 0).
    void evaluate(double dt) {
        for (int l = n_; l < k_simd_lanes; ++l)
            for (int f = 0; f < N_FIELDS; ++f) at(f, l) = at(f, 0);
        double* __restrict b = b_;
        simd_for<k_simd_lanes>([&](int l) { lane<false>(b, l, dt); });
        // a lane past the series limit: the exact form, from the same inputs
        for (int l = 0; l < n_; ++l)
            if (!(at(T2, l) < k_rotation_series_limit)) lane<true>(b_, l, dt);
    }

    // The results of lane l after evaluate().
    void state(int l, BondState& s) const {
        s.fn = at(FN + OUT, l);
        s.ft = get3(FT + OUT, l);
        s.mn = at(MN + OUT, l);
        s.mt = get3(MT + OUT, l);
        s.axis = get3(AXIS + OUT, l);
        s.length = at(LEN + OUT, l);
    }
    [[nodiscard]] BondResult result(int l) const { return {get3(F, l), get3(TI, l), get3(TJ, l)}; }
    [[nodiscard]] BondStress stress(int l) const { return {at(SIG, l), at(TAU, l), at(SIGC, l)}; }

private:
    [[nodiscard]] double& at(int f, int l) { return b_[f * k_simd_lanes + l]; }
    [[nodiscard]] double at(int f, int l) const { return b_[f * k_simd_lanes + l]; }
    void set3(int f, int l, const Vec3& v) {
        at(f, l) = v.x();
        at(f + 1, l) = v.y();
        at(f + 2, l) = v.z();
    }
    [[nodiscard]] Vec3 get3(int f, int l) const { return {at(f, l), at(f + 1, l), at(f + 2, l)}; }
    // One lane: the kernel and the stresses, columns in, columns out.
    template <bool Exact>
    [[gnu::always_inline]] static inline void lane(double* __restrict b, int l, double dt) {
        const auto c = [&](int f) -> double& { return b[f * k_simd_lanes + l]; };
        const auto v3 = [&](int f) { return BondV3{c(f), c(f + 1), c(f + 2)}; };
        const auto put3 = [&](int f, const BondV3& v) {
            c(f) = v.x;
            c(f + 1) = v.y;
            c(f + 2) = v.z;
        };
        const BondKin in{v3(DX), c(RI), c(RJ), v3(VI), v3(VJ), v3(WI), v3(WJ)};
        const BondSprings k{c(KN), c(KT), c(KTW), c(KB)};
        BondLoadState s{c(FN), v3(FT), c(MN), v3(MT), v3(AXIS), c(LEN)};
        BondLoads out;
        c(T2) = parallel_bond_kernel<Exact>(k, in, dt, s, out);
        double sig, tau, sigc;
        bond_stress_kernel(s, c(RAD), c(AREA), c(POLAR), sig, tau, sigc);
        c(FN + OUT) = s.fn;
        put3(FT + OUT, s.ft);
        c(MN + OUT) = s.mn;
        put3(MT + OUT, s.mt);
        put3(AXIS + OUT, s.axis);
        c(LEN + OUT) = s.length;
        put3(F, out.force_i);
        put3(TI, out.torque_i);
        put3(TJ, out.torque_j);
        c(SIG) = sig;
        c(TAU) = tau;
        c(SIGC) = sigc;
    }

    alignas(64) double b_[N_FIELDS * k_simd_lanes] = {};
    int bond_[k_simd_lanes] = {};
    int n_ = 0;
};

}  // namespace shearlab
