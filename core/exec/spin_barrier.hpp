// A barrier for a team that stays together for many steps (team.hpp).
#pragma once

#include <atomic>
#include <cstddef>
#include <thread>
#include <vector>

namespace shearlab {

// Each member publishes its arrival count in a cache line of its own and
// spins (with a pause, then yielding) until every other member has arrived as
// often. On the 2-vCPU machines here a wait costs 0.25-0.28 us against 1.6 us
// for `#pragma omp barrier` (measured, bare loops, 2 threads); the release
// store and acquire loads make every write before a wait visible after it.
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

}  // namespace shearlab
