// The bond verification cases of `shearlab verify` (study/verify/bond_verify.hpp)
// against this test's own bounds (testing_util::RowBound), each with its
// reason: two bonded spheres driven at constant rates, a rigidly rotated
// bonded cube, a relaxed cantilever of bonded spheres.
#include <gtest/gtest.h>

#include "study/verify/bond_verify.hpp"
#include "bond_rig.hpp"
#include "verify_test_util.hpp"

namespace shearlab {
namespace {

using testing_util::expect_rows_within;

// The step of the bond cases (study/verify/bond_verify.cpp): the break-time
// rows are measured in it.
constexpr double k_bond_dt = 1e-7;  // s

TEST(BondVerify, TwoSpheres) {
    const bondtest::ThreadGuard serial(1);
    // Loads: the bond's force and moments are linear in the accumulated
    // relative displacement and rotation, so |Fn| = Sn A delta, |Mn| = St J
    // theta and |Mt| = Sn J/2 theta hold to the round-off of the increments
    // (1e-13 after 1000 steps): 1e-9. |Ft| = St A delta differs by the turn of
    // the bond axis, phi^2 = 2.5e-7 here: 1e-6.
    // Break time: a bond breaks on the first step whose end-of-step stress
    // exceeds its strength, t* < t <= t* + dt, so t - dt/2 lies within dt/2 of
    // the predicted t*: |t - dt/2 - t*| <= 0.5 dt. The mode is exact.
    expect_rows_within(case_bond_two_spheres(),
                       {{"|Fn| = Sn A delta", 1e-9},
                        {"|Ft| = St A delta", 1e-6},
                        {"|Mn| = St J theta", 1e-9},
                        {"|Mt| = Sn J/2 theta", 1e-9},
                        {"break time - dt/2", 0.5, k_bond_dt},
                        {"mode is ", 0.0}},
                       4 * 3 + 2);
}

TEST(BondVerify, RigidRotation) {
    const bondtest::ThreadGuard serial(1);
    // A rigid motion (1.1 turns at 1e4 rad/s plus a translation) loads no
    // bond: what is left is the round-off of 7000 incremental rotations
    // (observed 6e-10 of the load at 5 MPa); bound 1e-8 of that load (the
    // quantity is the ratio: scale 1). A bond that took a rigid rotation for
    // deformation would reach loads of the order of its strength within the
    // first turn. All 12 bonds stay intact.
    expect_rows_within(case_bond_rigid_rotation(),
                       {{"max bond load / load at 5 MPa", 1e-8, 1.0}, {"bonds intact", 0.0}}, 2);
}

TEST(BondVerify, Cantilever) {
    const bondtest::ThreadGuard serial(1);
    // Relaxed for 30 / w1 with a drag of 1.2 w1: the transient has decayed to
    // < 1e-6; the rotations are <= 1.3e-4 rad, so the geometric nonlinearity
    // is ~1e-8. Bound 1e-5 on the beam-theory deflections, rotations,
    // extension and twist (a bending stiffness Sn J/2 taken as Sn J, or the
    // shear term N F/(St A) dropped, is off by far more).
    expect_rows_within(case_bond_cantilever(),
                       {{"tip deflection, tip force", 1e-5},
                        {"tip rotation, tip force", 1e-5},
                        {"tip deflection, tip moment", 1e-5},
                        {"tip rotation, tip moment", 1e-5},
                        {"extension, axial force", 1e-5},
                        {"twist, torque", 1e-5}},
                       6);
}

}  // namespace
}  // namespace shearlab
