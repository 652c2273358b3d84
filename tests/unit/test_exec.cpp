// core/exec, the threading module: its loops cover every item once, its team
// reduction and partitions do not depend on the thread count, and the cross
// pairs of a partition are those whose j lies in a later block.
#include <gtest/gtest.h>

#include <algorithm>
#include <numeric>
#include <stdexcept>
#include <vector>

#include "core/exec/parallel.hpp"

namespace shearlab {
namespace {

class Threads {
public:
    explicit Threads(int n) : saved_(thread_count()) { set_thread_count(n); }
    ~Threads() { set_thread_count(saved_); }
    Threads(const Threads&) = delete;
    Threads& operator=(const Threads&) = delete;

private:
    int saved_;
};

TEST(Exec, LoopsVisitEveryItemOnce) {
    const Threads two(2);
    for (bool serial : {true, false}) {
        std::vector<int> a(1001, 0), b(1001, 0), c(1001, 0);
        parallel_for(1001, serial, [&](long i) { ++a[static_cast<std::size_t>(i)]; });
        parallel_for_dynamic(1001, 16, serial, [&](long i) { ++b[static_cast<std::size_t>(i)]; });
        team_region(serial, 0, [&] { team_for_dynamic(1001, 16, [&](long i) { ++c[static_cast<std::size_t>(i)]; }); });
        for (const auto* v : {&a, &b, &c})
            EXPECT_TRUE(std::all_of(v->begin(), v->end(), [](int k) { return k == 1; })) << serial;
    }
}

TEST(Exec, TeamReduceIsTheSameForAnyTeam) {
    std::vector<double> x(777);
    for (std::size_t i = 0; i < x.size(); ++i) x[i] = static_cast<double>((i * 7919) % 1000) * 0.001;
    const auto run = [&](bool serial) {
        struct Acc {
            double max = -1.0;
            long n = 0;
        };
        return team_reduce(
            serial, Acc{},
            [&](Acc& mine) {
                const IndexRange r = static_range(static_cast<long>(x.size()), team_index(), team_size());
                for (long i = r.begin; i < r.end; ++i) {
                    mine.max = std::max(mine.max, x[static_cast<std::size_t>(i)]);
                    ++mine.n;
                }
            },
            [](Acc& t, const Acc& m) {
                t.max = std::max(t.max, m.max);
                t.n += m.n;
            });
    };
    const Threads two(2);
    const auto one = run(true), team = run(false);
    EXPECT_EQ(one.max, team.max);
    EXPECT_EQ(one.n, 777);
    EXPECT_EQ(team.n, 777);
}

TEST(Exec, ExactTeamRegionRunsEveryMember) {
    const Threads two(2);
    std::vector<int> ran(2, 0);
    ASSERT_TRUE(exact_team_region(2, [&] { ran[static_cast<std::size_t>(team_index())] = team_size(); }));
    EXPECT_EQ(ran, (std::vector<int>{2, 2}));
}

TEST(Exec, BalancedBlocksCoverTheRowsAndRefuseBadShares) {
    std::vector<int> first(101);
    for (std::size_t i = 0; i < first.size(); ++i) first[i] = static_cast<int>(i * i / 10);
    BalancedBlocks blocks;
    for (int team : {1, 2, 3}) {
        (void)blocks.rebalance(team);
        int end = 0;
        for (int t = 0; t < team; ++t) {
            const RowBlock b = blocks.block(first, t, team);
            EXPECT_EQ(b.begin, end);
            end = b.end;
        }
        EXPECT_EQ(end, 100);
    }
    EXPECT_THROW(blocks.fix_shares({0.5, 0.6}), std::invalid_argument);
    EXPECT_THROW(blocks.fix_shares({1.5, -0.5}), std::invalid_argument);
    blocks.fix_shares({0.25, 0.75});
    EXPECT_NO_THROW(blocks.check_team(2));
    EXPECT_THROW(blocks.check_team(3), std::invalid_argument);
    EXPECT_FALSE(blocks.rebalance(2));  // fixed shares never move
}

TEST(Exec, CrossPairsAreThoseReachingALaterBlock) {
    // 6 particles, pairs (i < j) listed by i
    const std::vector<std::vector<int>> rows = {{1, 4}, {2}, {3, 5}, {4}, {5}, {}};
    std::vector<int> first{0}, partner, owner;
    for (int i = 0; i < 6; ++i) {
        for (int j : rows[static_cast<std::size_t>(i)]) {
            partner.push_back(j);
            owner.push_back(i);
        }
        first.push_back(static_cast<int>(partner.size()));
    }
    std::vector<int> jfirst(7, 0), jpair(partner.size());
    for (int j : partner) ++jfirst[static_cast<std::size_t>(j) + 1];
    std::partial_sum(jfirst.begin(), jfirst.end(), jfirst.begin());
    std::vector<int> fill(jfirst.begin(), jfirst.end() - 1);
    for (std::size_t k = 0; k < partner.size(); ++k)
        jpair[static_cast<std::size_t>(fill[static_cast<std::size_t>(partner[k])]++)] = static_cast<int>(k);
    CrossPairPlan plan;
    plan.build(first, partner, owner, jfirst, jpair, {{0, 3}, {3, 6}});
    // pairs: 0:(0,1) 1:(0,4) 2:(1,2) 3:(2,3) 4:(2,5) 5:(3,4) 6:(4,5)
    EXPECT_EQ(plan.count, 3);
    EXPECT_EQ(plan.slot, (std::vector<int>{-1, 0, -1, 1, 2, -1, -1}));
    ASSERT_EQ(plan.incoming.size(), 2u);
    EXPECT_TRUE(plan.incoming[0].empty());
    EXPECT_EQ(plan.incoming[1], (std::vector<int>{3, 1, 4}));  // by j (3, 4, 5), then pair order
}

}  // namespace
}  // namespace shearlab
