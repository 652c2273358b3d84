// A 4 x 4 x 4 block of unequal spheres with weak bonds hitting the floor, run
// with 1 and with 2 threads: positions, spins, bond loads and the break log
// must be bit-identical (STYLE.md 2.4). Shared by tests/physics and tests/slow.
#pragma once

#include <gtest/gtest.h>

#include <cstdint>
#include <cstdio>
#include <vector>

#include "bond_rig.hpp"
#include "core/wall.hpp"

namespace shearlab::bondtest {

constexpr double k_block_dt = 1e-7;

struct Snapshot {
    std::vector<Vec3> x, w;
    std::vector<BondState> bonds;
    std::vector<BreakEvent> events;
    std::uint64_t team_steps = 0;
};

inline Snapshot block_run(int threads, int steps) {
    BondParams p = bondtest::strong_params(0.0);
    p.radius = 0.0;
    p.radius_scale = 0.6;
    p.normal_strength = 2e6;
    p.shear_strength = 2e6;
    Rig rig(p, k_block_dt, {0.0, 1.1});
    const ThreadGuard guard(threads);
    rig.sim.parallel_threshold = 0;  // 64 spheres: force the threaded contact and bond paths
    rig.sim.gravity = Vec3(0, 0, -9.81);
    rig.sim.walls.push_back(make_plane("floor", 0, Vec3::Zero(), Vec3::UnitZ()));
    int k = 0;
    for (int a = 0; a < 4; ++a)
        for (int b = 0; b < 4; ++b)
            for (int c = 0; c < 4; ++c, ++k) {
                const double r = 1e-3 * (1.0 + 0.08 * static_cast<double>((k * 37) % 11 - 5) / 5.0);
                rig.add(r, Vec3(2.2e-3 * a, 2.2e-3 * b, 1.09e-3 + 2.2e-3 * c), Vec3(0.5, 0.0, -4.0),
                        Vec3(0.0, 30.0 * (k % 3), 0.0));
            }
    rig.start();
    rig.sim.run(static_cast<std::uint64_t>(steps));
    Snapshot s;
    s.x = rig.sim.particles.x;
    s.w = rig.sim.particles.omega;
    s.bonds = rig.bonds->bonds().state;
    s.events = rig.bonds->break_events();
    s.team_steps = rig.sim.team_steps();
    std::printf("[bond] block (%d thread(s)): %zu bonds, %zu broken\n", threads, rig.bonds->counts().total,
                rig.bonds->counts().broken);
    return s;
}

inline void expect_thread_invariance(int steps) {
    const Snapshot one = block_run(1, steps), two = block_run(2, steps);
    // two threads run the bonds and their controller inside one team of
    // threads for many steps (Simulation::run), one thread step by step
    EXPECT_EQ(one.team_steps, 0u);
    EXPECT_EQ(two.team_steps, static_cast<std::uint64_t>(steps));
    ASSERT_GT(one.events.size(), 0u) << "the test needs some breaks";
    ASSERT_LT(one.events.size(), one.bonds.size()) << "and some intact bonds";
    ASSERT_EQ(one.x.size(), two.x.size());
    for (std::size_t k = 0; k < one.x.size(); ++k) {
        EXPECT_EQ(one.x[k], two.x[k]) << k;  // bitwise
        EXPECT_EQ(one.w[k], two.w[k]) << k;
    }
    ASSERT_EQ(one.bonds.size(), two.bonds.size());
    for (std::size_t b = 0; b < one.bonds.size(); ++b) {
        EXPECT_EQ(one.bonds[b].fn, two.bonds[b].fn) << b;
        EXPECT_EQ(one.bonds[b].ft, two.bonds[b].ft) << b;
        EXPECT_EQ(one.bonds[b].mt, two.bonds[b].mt) << b;
    }
    ASSERT_EQ(one.events.size(), two.events.size());
    for (std::size_t e = 0; e < one.events.size(); ++e) {
        EXPECT_EQ(one.events[e].bond, two.events[e].bond);
        EXPECT_EQ(one.events[e].time, two.events[e].time);
        EXPECT_EQ(one.events[e].mode, two.events[e].mode);
    }
}

}  // namespace shearlab::bondtest
