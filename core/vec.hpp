// Vector types used throughout shearlab. SI units everywhere.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>

namespace shearlab {

using Vec3 = Eigen::Vector3d;
using Quat = Eigen::Quaterniond;

inline constexpr double k_pi = 3.14159265358979323846;

}  // namespace shearlab
