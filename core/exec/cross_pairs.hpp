// The cross pairs of a row partition (partition.hpp) of a pair list in CSR
// form: pairs (i, j), i < j, whose j lies in a later block than i. An
// owner-computes sweep evaluates each pair on the thread owning i; a cross
// pair is evaluated a second time by the thread owning j, for j's share,
// from history the owner published (contact/pair_kernel.hpp).
#pragma once

#include <vector>

#include "core/exec/partition.hpp"

namespace shearlab {

struct CrossPairPlan {
    // per pair: its slot in a buffer of `count` published values, -1 for a
    // pair within one block; slots in block order, then pair order
    std::vector<int> slot;
    int count = 0;
    // per member: the cross pairs reaching into its block, j ascending, then
    // pair order (the order in which that member sums them)
    std::vector<std::vector<int>> incoming;

    // `first`, `partner`: row starts (n + 1) and j of each pair (rows by i);
    // `jfirst`, `jpair`: the reverse incidence (pairs by j, ascending pair
    // index); `owner`: i of each pair; `blocks`: the row block of each member.
    void build(const std::vector<int>& first, const std::vector<int>& partner, const std::vector<int>& owner,
               const std::vector<int>& jfirst, const std::vector<int>& jpair, const std::vector<RowBlock>& blocks) {
        slot.assign(partner.size(), -1);
        count = 0;
        const int team = static_cast<int>(blocks.size());
        for (const RowBlock& b : blocks)
            for (int i = b.begin; i < b.end; ++i)
                for (int k = first[static_cast<std::size_t>(i)]; k < first[static_cast<std::size_t>(i) + 1]; ++k)
                    if (partner[static_cast<std::size_t>(k)] >= b.end) slot[static_cast<std::size_t>(k)] = count++;
        incoming.assign(static_cast<std::size_t>(team), {});
        for (int t = 1; t < team; ++t) {
            const RowBlock& b = blocks[static_cast<std::size_t>(t)];
            auto& inc = incoming[static_cast<std::size_t>(t)];
            for (int j = b.begin; j < b.end; ++j)
                for (int s = jfirst[static_cast<std::size_t>(j)];
                     s < jfirst[static_cast<std::size_t>(j) + 1] &&
                     owner[static_cast<std::size_t>(jpair[static_cast<std::size_t>(s)])] < b.begin;
                     ++s)
                    inc.push_back(jpair[static_cast<std::size_t>(s)]);
        }
    }
};

}  // namespace shearlab
