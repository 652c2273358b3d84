// Splitting n items or the rows of a CSR array among the members of a team,
// and moving the split to follow the members' measured speeds.
#pragma once

#include <vector>

namespace shearlab {

// [begin, end) of n items for member t of a team of T (static schedule).
struct IndexRange {
    long begin = 0;
    long end = 0;
};
[[nodiscard]] inline IndexRange static_range(long n, int t, int team) {
    return {n * t / team, n * (t + 1) / team};
}

// Contiguous rows [begin, end) of a CSR array `first` (size n + 1) for member
// t of a team of T, balanced by entries plus rows.
struct RowBlock {
    int begin = 0;
    int end = 0;
};
[[nodiscard]] RowBlock row_block(const std::vector<int>& first, int t, int team);
// The same with member t taking the fraction share[t] of the weight (shares
// positive, summing to ~1; the last block always ends at the last row).
[[nodiscard]] RowBlock row_block(const std::vector<int>& first, int t, const std::vector<double>& share);

// Row blocks whose shares follow the members' measured speeds. Every
// k_rebalance_passes passes on several threads, the shares move half-way
// towards share / busy time, so that the members finish together: the cores
// of a shared machine need not be equally fast, and work that is not in the
// weights (the first block has no incoming cross pairs) is not equal either.
// The partition only moves time between threads: code whose results do not
// depend on the block bounds gets the same bits from any split.
class BalancedBlocks {
public:
    // Member t's rows of `first` in a team of `team` (equal shares until a
    // team of that size has been balanced or shares were fixed).
    [[nodiscard]] RowBlock block(const std::vector<int>& first, int t, int team) const;
    // Time member t spent on its block (added up until the next rebalance).
    void add_time(int t, double seconds) {
        if (static_cast<std::size_t>(t) < busy_.size()) busy_[static_cast<std::size_t>(t)].seconds += seconds;
    }
    // Fixed shares (positive, sum 1; std::invalid_argument otherwise); empty:
    // equal shares, balanced from then on.
    void fix_shares(const std::vector<double>& shares);
    // std::invalid_argument if fixed shares were set for another team size.
    void check_team(int team) const;
    void count_pass() { ++passes_; }
    // Called between passes, serially: moves the shares if the team was
    // measured long enough and they change by more than half a percent.
    // True if the blocks of a team of `team` changed.
    [[nodiscard]] bool rebalance(int team);

private:
    static constexpr int k_rebalance_passes = 100;
    std::vector<double> share_;  // work fraction per member
    bool fixed_ = false;
    struct alignas(64) Busy {
        double seconds = 0.0;  // time on the block since the last rebalance
    };
    std::vector<Busy> busy_;
    int passes_ = 0;  // passes since the last rebalance
};

}  // namespace shearlab
