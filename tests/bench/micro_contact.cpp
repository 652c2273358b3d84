// Google Benchmark micro-benchmarks of the hot kernels (built as
// shearlab_microbench when the benchmark package is found):
//   BM_HertzMindlinEvaluate   ContactLaw<Hertz, Mindlin, NoRolling>::evaluate over
//                             a batch of 4096 random contacts (geometry included),
//                             reported as contacts per second;
//   BM_HertzMindlinEpsd       the same law with the EPSD rolling spring;
//   BM_BatchLanes/W/F         the same law through PairBatch (the engine's path:
//                             64 contacts gathered, lane form evaluated), W = 1
//                             for sphere-wall lanes, F = 0: evaluation only (the
//                             batch filled once), contacts per second;
//   BM_NeighborBuild/N        NeighborGrid::build of a random packing of N spheres
//                             (radius 1.33-3 mm, 30 % solid fraction, skin 0.665 mm:
//                             ~1.7 list pairs per particle), particles per second.
// Run: build/shearlab_microbench [--benchmark_filter=...]; set OMP_NUM_THREADS
// for the neighbour build.
#include <benchmark/benchmark.h>

#include <random>
#include <vector>

#include "contact/contact_geometry.hpp"
#include "contact/contact_law.hpp"
#include "contact/pair_batch.hpp"
#include "contact/pair_input.hpp"
#include "core/neighbor_grid.hpp"
#include "core/particles.hpp"

namespace shearlab {
namespace {

struct PairState {
    Vec3 dx, vi, vj, wi, wj;
    double dist, ri, rj, mi, mj;
};

std::vector<PairState> random_pairs(std::size_t n) {
    std::mt19937_64 rng(1);
    std::uniform_real_distribution<double> u(-1.0, 1.0), r(1.33e-3, 3e-3), ov(1e-7, 5e-5);
    std::vector<PairState> out(n);
    for (auto& s : out) {
        s.ri = r(rng);
        s.rj = r(rng);
        s.mi = 1800.0 * 4.18879 * s.ri * s.ri * s.ri;
        s.mj = 1800.0 * 4.18879 * s.rj * s.rj * s.rj;
        const Vec3 nrm = Vec3(u(rng), u(rng), u(rng)).normalized();
        s.dist = s.ri + s.rj - ov(rng);
        s.dx = s.dist * nrm;
        s.vi = 0.05 * Vec3(u(rng), u(rng), u(rng));
        s.vj = 0.05 * Vec3(u(rng), u(rng), u(rng));
        s.wi = 20.0 * Vec3(u(rng), u(rng), u(rng));
        s.wj = 20.0 * Vec3(u(rng), u(rng), u(rng));
    }
    return out;
}

template <class Law>
void bench_law(benchmark::State& state) {
    InteractionProps ip;
    ip.restitution = 0.5;
    ip.friction = 0.5;
    ip.rolling_friction = 0.05;
    const Material soil{"soil", 1.488e7, 0.25, 1800.0};
    const auto p = Law::mix(PairInput{soil, soil, ip});
    const auto pairs = random_pairs(4096);
    std::vector<typename Law::History> hist(pairs.size());
    std::vector<ContactForce> res(pairs.size());
    for (auto _ : state) {
        for (std::size_t k = 0; k < pairs.size(); ++k) {
            const PairState& s = pairs[k];
            const ContactGeometry g = pair_geometry(s.dx, s.dist, s.ri, s.rj, s.mi, s.mj, s.vi, s.vj, s.wi, s.wj);
            res[k] = Law::evaluate(g, p, hist[k], 5e-6);
        }
        benchmark::DoNotOptimize(res.data());
        benchmark::ClobberMemory();
    }
    state.SetItemsProcessed(static_cast<std::int64_t>(state.iterations()) * static_cast<std::int64_t>(pairs.size()));
}

void BM_HertzMindlinEvaluate(benchmark::State& state) { bench_law<HertzMindlin>(state); }
void BM_HertzMindlinEpsd(benchmark::State& state) {
    bench_law<ContactLaw<HertzNormal, MindlinTangential, EpsdRolling>>(state);
}
BENCHMARK(BM_HertzMindlinEvaluate);
BENCHMARK(BM_HertzMindlinEpsd);

void BM_BatchLanes(benchmark::State& state) {
    const bool walls = state.range(0) != 0;
    InteractionProps ip;
    ip.restitution = 0.5;
    ip.friction = 0.5;
    const Material soil{"soil", 1.488e7, 0.25, 1800.0};
    const auto prm = HertzMindlin::mix(PairInput{soil, soil, ip});
    constexpr int n = 64;
    const auto pairs = random_pairs(n);
    Particles p;
    for (int c = 0; c < n; ++c) {
        const PairState& s = pairs[static_cast<std::size_t>(c)];
        p.add(2 * c, 0, s.ri, 1800.0, s.dx, s.vi, s.wi);
        p.add(2 * c + 1, 0, s.rj, 1800.0, Vec3::Zero(), s.vj, s.wj);
    }
    const bool refill = state.range(1) != 0;
    PairBatch<HertzMindlin> b;
    for (auto _ : state) {
        if (refill || b.size() == 0) b.clear();
        for (int c = 0; c < n && b.size() < n; ++c) {
            const PairState& s = pairs[static_cast<std::size_t>(c)];
            if (walls)
                b.push_wall(c, 2 * c, 0, 0, s.dist - s.rj, s.dx / s.dist, Vec3::Zero(), {});
            else
                b.push(c, 2 * c, 2 * c + 1, 0, s.dx, s.dist * s.dist, {});
        }
        if (walls)
            b.evaluate_walls(p, &prm, 0, 5e-6);
        else
            b.evaluate(p, &prm, 0, 5e-6);
        double sum = 0.0;
        for (int l = 0; l < n; ++l) sum += b.lane(l).fn();
        benchmark::DoNotOptimize(sum);
    }
    state.SetItemsProcessed(static_cast<std::int64_t>(state.iterations()) * n);
}
BENCHMARK(BM_BatchLanes)->Args({0, 1})->Args({1, 1})->Args({0, 0});

void BM_NeighborBuild(benchmark::State& state) {
    const auto n = static_cast<int>(state.range(0));
    // random packing at ~30 % solid fraction in a cube
    const double mean_vol = 4.18879 * 1.1e-8;  // 4/3 pi <r^3>, r uniform in 1.33-3 mm
    const double side = std::cbrt(n * mean_vol / 0.3);
    std::mt19937_64 rng(2);
    std::uniform_real_distribution<double> u(0.0, 1.0), r(1.33e-3, 3e-3);
    Particles p;
    p.reserve(static_cast<std::size_t>(n));
    for (int i = 0; i < n; ++i) p.add(i, 0, r(rng), 1800.0, side * Vec3(u(rng), u(rng), u(rng)));
    Domain d;
    NeighborGrid grid;
    PairList list;
    for (auto _ : state) {
        grid.build(p, d, 0.665e-3, list);
        benchmark::DoNotOptimize(list.partner.data());
    }
    state.counters["pairs"] = static_cast<double>(list.size());
    state.SetItemsProcessed(static_cast<std::int64_t>(state.iterations()) * n);
}
BENCHMARK(BM_NeighborBuild)->Arg(1500)->Arg(20000)->Arg(100000)->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace shearlab

BENCHMARK_MAIN();
