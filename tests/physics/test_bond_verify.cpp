// Every row of the bond verification cases (study/verify/bond_verify.hpp) must pass,
// so `shearlab verify` and the test suite cannot disagree.
#include <gtest/gtest.h>

#include <cstdio>

#include "study/verify/bond_verify.hpp"
#include "bond_rig.hpp"

namespace shearlab {
namespace {

void expect_rows(const std::vector<VerifyRow>& rows) {
    ASSERT_FALSE(rows.empty());
    for (const VerifyRow& r : rows) {
        std::printf("[bond] %-20s %-40s computed %.9e analytic %.9e %s  err %.2e (tol %.1e)\n", r.case_name.c_str(),
                    r.quantity.c_str(), r.computed, r.analytic, r.unit.c_str(), r.rel_error, r.tolerance);
        EXPECT_TRUE(r.pass()) << r.case_name << ": " << r.quantity;
    }
}

TEST(BondVerify, TwoSpheres) {
    const bondtest::ThreadGuard serial(1);
    expect_rows(case_bond_two_spheres());
}
TEST(BondVerify, RigidRotation) {
    const bondtest::ThreadGuard serial(1);
    expect_rows(case_bond_rigid_rotation());
}
TEST(BondVerify, Cantilever) {
    const bondtest::ThreadGuard serial(1);
    expect_rows(case_bond_cantilever());
}

}  // namespace
}  // namespace shearlab
