// The one place where shearlab's parallel reduction patterns live.
//
// Floating-point sums depend on their order. To give bit-identical results for
// any thread count, reductions are split into fixed-size chunks (independent of
// the number of threads), each chunk is summed in index order in parallel, and
// the chunk partials are summed serially in chunk order.
#pragma once

#include <algorithm>
#include <atomic>
#include <cstddef>
#include <thread>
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
int team_size();             // threads in the current parallel region (1 outside, or in team_region(true, ...))
int team_index();            // the calling thread's index in it
double thread_clock();       // wall-clock seconds (omp_get_wtime), for load balancing

// While alive, team_size() is 1 and team_index() 0 on this thread, as in a
// team of one (team_region's serial path, also when called from inside
// another parallel region).
class SerialScope {
public:
    SerialScope();
    ~SerialScope();
    SerialScope(const SerialScope&) = delete;
    SerialScope& operator=(const SerialScope&) = delete;

private:
    int saved_;
};

// body() run by every thread of a team of `threads` (0: the default count),
// or by the calling thread alone, as a team of one, when `serial`. An OpenMP
// region with if(false) still builds a team of one, which costs ~1.5 us a
// region on the 2-vCPU machines here (measured: 1.45-1.53 us, against 3.4 us
// for a two-thread region) -- ~5 % of a step of a 1,000-particle bed on one
// thread, which runs three or more such regions a step.
template <class Body>
void team_region(bool serial, int threads, Body&& body) {
    if (serial) {
        const SerialScope one;
        body();
        return;
    }
    if (threads > 0) {
#pragma omp parallel num_threads(threads)
        body();
    } else {
#pragma omp parallel
        body();
    }
}

// A barrier for a team that stays together for many steps: each member
// publishes its arrival count in a cache line of its own and spins (with a
// pause, then yielding) until every other member has arrived as often. On
// the 2-vCPU machines here a wait costs 0.25-0.28 us against 1.6 us for
// `#pragma omp barrier` (measured, bare loops, 2 threads); the release store
// and acquire loads make every write before a wait visible after it.
class SpinBarrier {
public:
    explicit SpinBarrier(int members) : slots_(static_cast<std::size_t>(members)) {}
    void wait(int member) {
        std::atomic<long>& mine = slots_[static_cast<std::size_t>(member)].arrived;
        const long n = mine.load(std::memory_order_relaxed) + 1;
        mine.store(n, std::memory_order_release);
        for (std::size_t o = 0; o < slots_.size(); ++o) {
            if (o == static_cast<std::size_t>(member)) continue;
            long spins = 0;
            while (slots_[o].arrived.load(std::memory_order_acquire) < n) {
                if (++spins < k_spins_before_yield)
                    cpu_relax();
                else
                    std::this_thread::yield();  // more threads than cores: let the others run
            }
        }
    }

private:
    static constexpr long k_spins_before_yield = 1L << 12;  // ~40-150 us of pauses
    static void cpu_relax() {
#if defined(__x86_64__) || defined(__i386__)
        __builtin_ia32_pause();
#endif
    }
    struct alignas(64) Slot {
        std::atomic<long> arrived{0};
    };
    std::vector<Slot> slots_;
};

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

}  // namespace shearlab
