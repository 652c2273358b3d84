// The whole impact of the bonded block of tests/physics/bond_block.hpp
// (1500 steps, most bonds breaking): 1 and 2 threads must agree bit for bit.
#include <gtest/gtest.h>

#include "../physics/bond_block.hpp"

namespace shearlab {
namespace {

TEST(BondSlow, ThreadInvarianceFullImpact) { bondtest::expect_thread_invariance(1500); }

}  // namespace
}  // namespace shearlab
