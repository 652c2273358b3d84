// Loops over independent items i in [0, n): each body(i) writes only what
// belongs to item i, so the result does not depend on the schedule or the
// thread count. `serial`: on the calling thread alone (for systems too small
// for a fork and join to pay).
#pragma once

#include "core/exec/team.hpp"

namespace shearlab {

// Equal contiguous ranges, one per thread.
template <class Body>
void parallel_for(long n, bool serial, Body&& body) {
    if (serial) {
        for (long i = 0; i < n; ++i) body(i);
        return;
    }
#pragma omp parallel for schedule(static)
    for (long i = 0; i < n; ++i) body(i);
}

// Chunks of `chunk` items handed to whichever thread is free: for items of
// very unequal cost.
template <class Body>
void parallel_for_dynamic(long n, long chunk, bool serial, Body&& body) {
    if (serial) {
        for (long i = 0; i < n; ++i) body(i);
        return;
    }
#pragma omp parallel for schedule(dynamic, chunk)
    for (long i = 0; i < n; ++i) body(i);
}

// The same, shared among the members of the enclosing team_region (each
// member keeps its own scratch space across the items it takes); all of them
// on the calling thread in a team of one (team_region's serial path).
template <class Body>
void team_for_dynamic(long n, long chunk, Body&& body) {
    if (team_size() == 1) {
        for (long i = 0; i < n; ++i) body(i);
        return;
    }
#pragma omp for schedule(dynamic, chunk)
    for (long i = 0; i < n; ++i) body(i);
}

}  // namespace shearlab
