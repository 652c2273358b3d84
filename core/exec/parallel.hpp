// core/exec: the one threading module. Every parallel loop, team region,
// barrier, partition and reduction of the engine is one of these; no other
// folder opens an OpenMP region, uses an OpenMP pragma or sets the thread
// count (scripts/check_layout.py checks it).
//   team.hpp          thread count, team_region, exact_team_region, SerialScope
//   spin_barrier.hpp  a barrier for a team kept for many steps
//   partition.hpp     static ranges, balanced row blocks, BalancedBlocks
//   cross_pairs.hpp   the pairs that straddle two row blocks
//   parallel_for.hpp  loops over independent items
//   reduce.hpp        thread-count independent sums, maxima, team_reduce
//   simd.hpp          fixed-length vector loops on one thread
#pragma once

#include "core/exec/cross_pairs.hpp"
#include "core/exec/parallel_for.hpp"
#include "core/exec/partition.hpp"
#include "core/exec/reduce.hpp"
#include "core/exec/simd.hpp"
#include "core/exec/spin_barrier.hpp"
#include "core/exec/team.hpp"
