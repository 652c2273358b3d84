// Particles::spatial_order: cells of the given size, the axis with the most
// cells slowest and the one with the fewest fastest, so that neighbours across
// the slow axis are the fewest particles apart in memory (a flat bed sorted
// z-slowest was 19-21 % slower at 20,000 particles, README benchmark).
#include <gtest/gtest.h>

#include <algorithm>
#include <random>
#include <vector>

#include "core/particles.hpp"

namespace shearlab {
namespace {

TEST(Particles, SpatialOrderRunsTheLongestAxisSlowestAndTheShortestFastest) {
    // one sphere at the centre of each cell of a 20 (x) x 5 (y) x 2 (z) block, shuffled
    constexpr double cell = 1.0;  // m: cell bounds and centres exact in binary
    std::vector<Vec3> centres;
    for (int ix = 0; ix < 20; ++ix)
        for (int iy = 0; iy < 5; ++iy)
            for (int iz = 0; iz < 2; ++iz) centres.emplace_back((ix + 0.5) * cell, (iy + 0.5) * cell, (iz + 0.5) * cell);
    std::mt19937 rng(3);
    std::shuffle(centres.begin(), centres.end(), rng);
    Particles p;
    for (std::size_t i = 0; i < centres.size(); ++i)
        p.add(static_cast<std::int64_t>(i), 0, 0.4, 1000.0, centres[i]);
    const auto order = p.spatial_order(cell);
    ASSERT_EQ(order.size(), centres.size());
    std::vector<std::array<int, 3>> keys;
    for (std::size_t k : order) {
        const Vec3& c = p.x[k];
        keys.push_back({static_cast<int>(c.x() / cell), static_cast<int>(c.y() / cell), static_cast<int>(c.z() / cell)});
    }
    // lexicographic in (x, y, z): x slowest, z fastest; every cell once
    EXPECT_TRUE(std::is_sorted(keys.begin(), keys.end()));
    EXPECT_EQ(std::adjacent_find(keys.begin(), keys.end()), keys.end());
    // the same block turned to stand upright (z longest) sorts z slowest
    Particles q;
    for (std::size_t i = 0; i < centres.size(); ++i)
        q.add(static_cast<std::int64_t>(i), 0, 0.4, 1000.0, Vec3(centres[i].z(), centres[i].y(), centres[i].x()));
    const auto order_q = q.spatial_order(cell);
    std::vector<std::array<int, 3>> kq;
    for (std::size_t k : order_q) {
        const Vec3& c = q.x[k];
        kq.push_back({static_cast<int>(c.z() / cell), static_cast<int>(c.y() / cell), static_cast<int>(c.x() / cell)});
    }
    EXPECT_TRUE(std::is_sorted(kq.begin(), kq.end()));
}

}  // namespace
}  // namespace shearlab
