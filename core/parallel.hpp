// The one place where shearlab's parallel reduction patterns live.
//
// Floating-point sums depend on their order. To give bit-identical results for
// any thread count, reductions are split into fixed-size chunks (independent of
// the number of threads), each chunk is summed in index order in parallel, and
// the chunk partials are summed serially in chunk order.
#pragma once

#include <algorithm>
#include <cstddef>
#include <vector>

namespace shearlab {

inline constexpr std::size_t k_reduce_chunk = 2048;

template <class T, class Term>
[[nodiscard]] T deterministic_sum(std::size_t n, T zero, Term&& term) {
    const std::size_t chunks = (n + k_reduce_chunk - 1) / k_reduce_chunk;
    std::vector<T> partial(chunks, zero);
    const long nc = static_cast<long>(chunks);
#pragma omp parallel for schedule(static)
    for (long c = 0; c < nc; ++c) {
        T s = zero;
        const std::size_t b = static_cast<std::size_t>(c) * k_reduce_chunk;
        const std::size_t e = std::min(n, b + k_reduce_chunk);
        for (std::size_t i = b; i < e; ++i) s += term(i);
        partial[static_cast<std::size_t>(c)] = s;
    }
    T total = zero;
    for (const T& s : partial) total += s;
    return total;
}

// Maximum is order independent; still chunked for a single code path.
template <class Term>
[[nodiscard]] double parallel_max(std::size_t n, Term&& term) {
    double m = 0.0;
    const long nl = static_cast<long>(n);
#pragma omp parallel for schedule(static) reduction(max : m)
    for (long i = 0; i < nl; ++i) m = std::max(m, term(static_cast<std::size_t>(i)));
    return m;
}

int thread_count();          // threads the parallel loops will use
void set_thread_count(int n);  // n >= 1
int team_size();             // threads in the current parallel region (1 outside)
int team_index();            // the calling thread's index in it
double thread_clock();       // wall-clock seconds (omp_get_wtime), for load balancing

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

}  // namespace shearlab
