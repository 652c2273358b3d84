// Spheres on a plane (static Hertz overlap, spinning sphere reaching rolling,
// rolling resistance) and energy conservation, at the study's step
// (study/verify/verify_plane.cpp).
#include <gtest/gtest.h>

#include "study/verify/verify.hpp"
#include "verify_test_util.hpp"

namespace shearlab {
namespace {

using PlaneMotion = testing_util::OneThread;

TEST_F(PlaneMotion, StaticHertzOverlap) { testing_util::expect_rows_pass(case_static_overlap()); }
TEST_F(PlaneMotion, SpinningSphereReachesRolling) { testing_util::expect_rows_pass(case_spinning_sphere()); }
TEST_F(PlaneMotion, EnergyConservedElasticFrictionless) { testing_util::expect_rows_pass(case_energy_conservation()); }
TEST_F(PlaneMotion, RollingResistanceConstantTorque) { testing_util::expect_rows_pass(case_rolling_constant_torque()); }
TEST_F(PlaneMotion, RollingResistanceEpsd) { testing_util::expect_rows_pass(case_rolling_epsd()); }

}  // namespace
}  // namespace shearlab
