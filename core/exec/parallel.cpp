#include "core/exec/parallel.hpp"

#include <omp.h>

#include <stdexcept>

namespace shearlab {

int thread_count() { return omp_get_max_threads(); }

void set_thread_count(int n) {
    if (n < 1) throw std::invalid_argument("thread count must be >= 1");
    omp_set_num_threads(n);
}

namespace {
thread_local int t_serial_scopes = 0;
}
SerialScope::SerialScope() : saved_(t_serial_scopes) { ++t_serial_scopes; }
SerialScope::~SerialScope() { t_serial_scopes = saved_; }

int team_size() { return t_serial_scopes > 0 ? 1 : omp_get_num_threads(); }
int team_index() { return t_serial_scopes > 0 ? 0 : omp_get_thread_num(); }
double thread_clock() { return omp_get_wtime(); }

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

}  // namespace shearlab
