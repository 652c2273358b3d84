#include "core/wall.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace shearlab {

namespace {
Vec3 unit(const Vec3& v, const char* what) {
    const double l = v.norm();
    if (!(l > 0.0) || !std::isfinite(l)) throw std::invalid_argument(std::string(what) + " must be a non-zero vector");
    return v / l;
}
}  // namespace

void Wall::advance(double dt) {
    origin += velocity * dt;
    if (!turning()) return;
    const double w = angular_velocity.norm();
    if (!(w > 0.0)) return;  // a spin so small that its norm underflows turns nothing
    const Eigen::AngleAxisd r(w * dt, angular_velocity / w);
    normal = (r * normal).normalized();
    u = (r * u).normalized();
    turned += w * dt;
}

Wall make_plane(const std::string& name, int material, const Vec3& point, const Vec3& normal) {
    Wall w;
    w.name = name;
    w.kind = WallKind::plane;
    w.material = material;
    w.origin = point;
    w.normal = unit(normal, "plane normal");
    return w;
}

Wall make_plate(const std::string& name, int material, const Vec3& centre, const Vec3& normal, const Vec3& u_axis,
                double length_u, double length_w) {
    Wall w;
    w.name = name;
    w.kind = WallKind::plate;
    w.material = material;
    w.origin = centre;
    w.normal = unit(normal, "plate normal");
    Vec3 u = u_axis - u_axis.dot(w.normal) * w.normal;
    w.u = unit(u, "plate u axis (not parallel to the normal)");
    if (!(length_u > 0.0) || !(length_w > 0.0)) throw std::invalid_argument("plate lengths must be > 0 m");
    w.half_u = 0.5 * length_u;
    w.half_w = 0.5 * length_w;
    return w;
}

Wall make_cylinder(const std::string& name, int material, const Vec3& axis_point, const Vec3& axis, double radius,
                   bool inside, double axial_min, double axial_max) {
    Wall w;
    w.name = name;
    w.kind = WallKind::cylinder;
    w.material = material;
    w.origin = axis_point;
    w.normal = unit(axis, "cylinder axis");
    if (!(radius > 0.0)) throw std::invalid_argument("cylinder radius must be > 0 m");
    if (!(axial_max > axial_min)) throw std::invalid_argument("cylinder axial extent must have max > min");
    w.radius = radius;
    w.inside = inside;
    w.axial_min = axial_min;
    w.axial_max = axial_max;
    return w;
}

}  // namespace shearlab
