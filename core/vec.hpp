// Vector types used throughout shearlab. SI units everywhere.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>

namespace shearlab {

using Vec3 = Eigen::Vector3d;
using Quat = Eigen::Quaterniond;
// The particle loops and the force sums read std::vector<Vec3> as packed
// groups of 3 doubles.
static_assert(sizeof(Vec3) == 3 * sizeof(double), "Vec3 must be 3 packed doubles");

inline constexpr double k_pi = 3.14159265358979323846;

}  // namespace shearlab
