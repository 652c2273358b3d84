#include "core/exec/partition.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

namespace shearlab {

namespace {
// first row whose weight prefix (entries + rows before it) reaches `target`
int weight_bound(const std::vector<int>& first, long target) {
    const int n = static_cast<int>(first.size()) - 1;
    int lo = 0, hi = n;
    while (lo < hi) {
        const int mid = lo + (hi - lo) / 2;
        if (static_cast<long>(first[static_cast<std::size_t>(mid)]) + mid < target) lo = mid + 1;
        else hi = mid;
    }
    return lo;
}
}  // namespace

RowBlock row_block(const std::vector<int>& first, int t, const std::vector<double>& share) {
    const int n = first.empty() ? 0 : static_cast<int>(first.size()) - 1;
    const int team = static_cast<int>(share.size());
    if (n == 0 || team == 0) return {};
    const long total = static_cast<long>(first.back()) + n;
    double before = 0.0;
    for (int s = 0; s < t; ++s) before += share[static_cast<std::size_t>(s)];
    const double upto = before + share[static_cast<std::size_t>(t)];
    const auto at = [&](double f) { return weight_bound(first, static_cast<long>(f * static_cast<double>(total))); };
    return {t == 0 ? 0 : at(before), t + 1 >= team ? n : at(upto)};
}

RowBlock row_block(const std::vector<int>& first, int t, int team) {
    const int n = first.empty() ? 0 : static_cast<int>(first.size()) - 1;
    if (n == 0) return {};
    const long total = static_cast<long>(first.back()) + n;
    // first row whose weight prefix reaches m/team of the total
    const auto bound = [&](int m) { return m >= team ? n : weight_bound(first, total * m / team); };
    return {bound(t), bound(t + 1)};
}

RowBlock BalancedBlocks::block(const std::vector<int>& first, int t, int team) const {
    if (team == 1) return {0, first.empty() ? 0 : static_cast<int>(first.size()) - 1};
    if (static_cast<int>(share_.size()) != team) return row_block(first, t, team);
    return row_block(first, t, share_);
}

void BalancedBlocks::fix_shares(const std::vector<double>& shares) {
    double sum = 0.0;
    for (double x : shares) {
        if (!(x > 0.0) || !std::isfinite(x))
            throw std::invalid_argument("thread shares must be positive fractions (got " + std::to_string(x) + ")");
        sum += x;
    }
    if (!shares.empty() && std::abs(sum - 1.0) > 1e-9)
        throw std::invalid_argument("thread shares must sum to 1 (got " + std::to_string(sum) + ")");
    fixed_ = !shares.empty();
    share_ = shares;
}

void BalancedBlocks::check_team(int team) const {
    if (fixed_ && static_cast<int>(share_.size()) != team)
        throw std::invalid_argument("contact kernel: " + std::to_string(share_.size()) +
                                    " thread shares were set for a team of " + std::to_string(team) + " threads");
}

bool BalancedBlocks::rebalance(int team) {
    if (busy_.size() != static_cast<std::size_t>(team)) busy_.assign(static_cast<std::size_t>(team), Busy{});
    if (team == 1 || fixed_) return false;
    if (static_cast<int>(share_.size()) != team) {
        share_.assign(static_cast<std::size_t>(team), 1.0 / team);
        passes_ = 0;
        for (auto& b : busy_) b.seconds = 0.0;
        return true;
    }
    if (passes_ < k_rebalance_passes) return false;
    passes_ = 0;
    std::vector<double> speed(static_cast<std::size_t>(team));
    double sum = 0.0;
    for (std::size_t t = 0; t < speed.size(); ++t) {
        speed[t] = busy_[t].seconds > 0.0 ? share_[t] / busy_[t].seconds : 0.0;
        sum += speed[t];
        busy_[t].seconds = 0.0;
    }
    if (!(sum > 0.0)) return false;
    double change = 0.0;
    std::vector<double> next(share_.size());
    for (std::size_t t = 0; t < next.size(); ++t) {
        next[t] = 0.5 * share_[t] + 0.5 * speed[t] / sum;
        change = std::max(change, std::abs(next[t] - share_[t]));
    }
    if (change < 0.005) return false;  // within half a percent: keep the blocks (and what was planned on them)
    share_ = next;
    return true;
}

}  // namespace shearlab
