#include "geometry/wall.hpp"
#include <algorithm>

#include <cmath>
#include <stdexcept>

namespace shearlab {

bool Wall::closest(const Vec3& x, double r, double& dist, Vec3& n) const {
    switch (kind) {
        case WallKind::plane: {
            dist = (x - origin).dot(normal);
            if (dist >= r) return false;
            n = normal;
            return true;
        }
        case WallKind::plate: {
            const Vec3 d = x - origin;
            const Vec3 w = normal.cross(u);
            const double h = d.dot(normal);
            if (std::abs(h) >= r) return false;
            const double cu = std::clamp(d.dot(u), -half_u, half_u);
            const double cw = std::clamp(d.dot(w), -half_w, half_w);
            const Vec3 cp = origin + cu * u + cw * w;
            const Vec3 e = x - cp;
            const double e2 = e.squaredNorm();
            if (e2 >= r * r) return false;
            dist = std::sqrt(e2);
            n = dist > 0.0 ? Vec3(e / dist) : normal;
            return true;
        }
        case WallKind::cylinder: {
            const Vec3 d = x - origin;
            const double s = d.dot(normal);
            if (s < axial_min || s > axial_max) return false;
            const Vec3 radial = d - s * normal;
            const double rho = radial.norm();
            if (inside) {
                dist = radius - rho;
                if (dist >= r || rho == 0.0) return false;
                n = -radial / rho;
            } else {
                dist = rho - radius;
                if (dist >= r || rho == 0.0) return false;
                n = radial / rho;
            }
            return true;
        }
    }
    return false;
}

namespace {
Vec3 unit(const Vec3& v, const char* what) {
    const double l = v.norm();
    if (!(l > 0.0) || !std::isfinite(l)) throw std::invalid_argument(std::string(what) + " must be a non-zero vector");
    return v / l;
}
}  // namespace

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
