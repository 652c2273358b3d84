// Reductions whose result does not depend on the thread count.
//
// Floating-point sums depend on their order. To give bit-identical results for
// any thread count, reductions are split into fixed-size chunks (independent of
// the number of threads), each chunk is summed in index order in parallel, and
// the chunk partials are summed serially in chunk order.
#pragma once

#include <algorithm>
#include <cstddef>
#include <vector>

#include "core/exec/team.hpp"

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

// Maximum is order independent.
template <class Term>
[[nodiscard]] double parallel_max(std::size_t n, Term&& term) {
    double m = 0.0;
    const long nl = static_cast<long>(n);
#pragma omp parallel for schedule(static) reduction(max : m)
    for (long i = 0; i < nl; ++i) m = std::max(m, term(static_cast<std::size_t>(i)));
    return m;
}

// team_region(serial, 0, ...) in which every member folds its own results
// into a value of its own, body(T& mine), starting from `init`; the members'
// values are then combined serially in member order, combine(T& total, const
// T& mine), starting from `init`. For order-independent combinations (max,
// integer counts) the result does not depend on the thread count.
template <class T, class Body, class Combine>
[[nodiscard]] T team_reduce(bool serial, const T& init, Body&& body, Combine&& combine) {
    struct alignas(64) Slot {
        T value;
    };
    const int team = serial ? 1 : thread_count();
    std::vector<Slot> slot(static_cast<std::size_t>(team), Slot{init});
    team_region(serial, team, [&] { body(slot[static_cast<std::size_t>(team_index())].value); });
    T total = init;
    for (const Slot& s : slot) combine(total, s.value);
    return total;
}

}  // namespace shearlab
