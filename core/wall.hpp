// Wall primitives: an infinite plane (a half-space), a finite rectangular
// plate (two-sided) and a circular cylinder (particles inside or outside,
// optionally bounded along its axis). Each answers one question, the closest
// wall point to a sphere centre, from which the pair kernel builds the same
// ContactGeometry as for two spheres (with j of infinite radius and mass).
//
// Every wall may translate with a prescribed velocity (m/s) and turn about its
// origin with a prescribed angular velocity (rad/s), and reports, each step,
// the total force (N) the particles exert on it and the torque (N m) about its
// origin. A turning wall moves its surface at a point p by
// velocity + angular_velocity x (p - origin), which is the wall velocity its
// contacts see; `reach` (m) bounds the distance from the origin at which a
// particle can touch it, so that the neighbour list knows how far the surface
// has moved (Simulation::advance_walls).
#pragma once

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>
#include <vector>

#include "core/vec.hpp"

namespace shearlab {

enum class WallKind { plane, plate, cylinder };

struct Wall {
    std::string name;
    WallKind kind = WallKind::plane;
    int material = 0;
    Vec3 origin = Vec3::Zero();  // plane point, plate centre, point on the cylinder axis
    Vec3 normal = Vec3::UnitZ(); // plane/plate unit normal, cylinder unit axis
    Vec3 u = Vec3::UnitX();      // plate in-plane axis (unit, normal to `normal`)
    double half_u = 0.0;         // plate half-lengths along u and along normal x u, m
    double half_w = 0.0;
    // Plate: its edge at -half_w belongs to the face it meets there (a frame
    // wall's end face meeting the wall's inner face at their common edge): a
    // sphere whose centre lies beyond that edge does not touch the plate, so
    // the edge is not counted twice.
    bool open_low_w = false;
    // Plate: a face of a solid wall, touched from its normal's side only (a
    // sphere centre behind it is inside the wall, where the wall's end face
    // takes it).
    bool one_sided = false;
    double radius = 0.0;         // cylinder radius, m
    bool inside = true;          // cylinder: particles inside
    double axial_min = -std::numeric_limits<double>::infinity();  // cylinder extent along the axis,
    double axial_max = std::numeric_limits<double>::infinity();   // measured from origin, m
    // Cylinder of finite extent as a ring (a tube of this wall thickness, m):
    // beyond an axial end a sphere meets the ring's end face (an annulus from
    // radius to radius + rim_thickness) or its inner edge. 0: no ends, the
    // wall simply stops at axial_min/axial_max.
    double rim_thickness = 0.0;
    Vec3 velocity = Vec3::Zero();
    Vec3 angular_velocity = Vec3::Zero();  // rad/s, about the origin
    double reach = 0.0;                    // m, needed (> 0) for a wall that turns
    double turned = 0.0;                   // rad, the angle turned so far (sum of |angular_velocity| dt)

    // reaction, overwritten every step
    Vec3 force = Vec3::Zero();
    Vec3 torque = Vec3::Zero();
    int contacts = 0;
    double stiffness = 0.0;  // sum of the normal contact stiffnesses, N/m

    // Distance from x to the wall surface and the unit normal pointing from the
    // wall towards x. Returns false when a sphere of radius r at x cannot touch.
    [[nodiscard]] inline bool closest(const Vec3& x, double r, double& dist, Vec3& n) const {
        return closest_point(x, r, dist, n, true);
    }
    // Whether a sphere of radius r at x may touch the wall, an open edge's
    // side included (for the neighbour list, whose spheres move within the
    // skin before it is built again).
    [[nodiscard]] inline bool reaches(const Vec3& x, double r) const {
        double dist = 0.0;
        Vec3 n;
        return closest_point(x, r, dist, n, false);
    }
    [[nodiscard]] bool turning() const { return angular_velocity.x() != 0.0 || angular_velocity.y() != 0.0 ||
                                                angular_velocity.z() != 0.0; }
    // The fastest its surface can move within its reach (m/s).
    [[nodiscard]] double max_surface_speed() const { return velocity.norm() + angular_velocity.norm() * reach; }
    // The surface velocity at the point p (m/s).
    [[nodiscard]] Vec3 point_velocity(const Vec3& p) const {
        return turning() ? Vec3(velocity + angular_velocity.cross(p - origin)) : velocity;
    }
    // Moves the wall over dt: the origin by velocity dt, the normal and the
    // plate axis by the exact rotation of angular_velocity dt about the origin.
    // (Simulation refuses a turning wall without a reach before it steps.)
    void advance(double dt);

private:
    [[nodiscard]] inline bool closest_point(const Vec3& x, double r, double& dist, Vec3& n, bool open_edges) const;
};

// Inline: evaluated for every particle and wall each step.
inline bool Wall::closest_point(const Vec3& x, double r, double& dist, Vec3& n, bool open_edges) const {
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
            if (open_edges && one_sided && h < 0.0) return false;
            const double dw = d.dot(w);
            if (open_edges && open_low_w && dw < -half_w) return false;
            const double cu = std::clamp(d.dot(u), -half_u, half_u);
            const double cw = std::clamp(dw, -half_w, half_w);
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
            const Vec3 radial = d - s * normal;
            const double rho2 = radial.squaredNorm();
            if (s < axial_min || s > axial_max) {
                if (rim_thickness <= 0.0 || !inside) return false;
                // beyond an end of a ring: its end face or its inner edge
                const double s_end = s < axial_min ? axial_min : axial_max;
                const double ds = s - s_end;
                if (std::abs(ds) >= r) return false;
                const double rho = std::sqrt(rho2);
                const double ro = radius + rim_thickness;
                if (rho >= radius && rho <= ro) {  // over the end face
                    dist = std::abs(ds);
                    n = ds > 0.0 ? normal : Vec3(-normal);
                    return true;
                }
                const double rc = rho < radius ? radius : ro;  // inner or outer edge
                if (rho == 0.0) return false;
                const Vec3 cp = origin + s_end * normal + (rc / rho) * radial;
                const Vec3 e = x - cp;
                const double e2 = e.squaredNorm();
                if (e2 >= r * r || e2 == 0.0) return false;
                dist = std::sqrt(e2);
                n = e / dist;
                return true;
            }
            if (inside) {
                // touching needs rho > R - r: reject most particles without a sqrt
                const double lim = radius - r;
                if (lim > 0.0 && rho2 <= lim * lim) return false;
                const double rho = std::sqrt(rho2);
                dist = radius - rho;
                if (dist >= r || rho == 0.0) return false;
                n = -radial / rho;
            } else {
                const double lim = radius + r;
                if (rho2 >= lim * lim) return false;
                const double rho = std::sqrt(rho2);
                dist = rho - radius;
                if (rho == 0.0) return false;
                n = radial / rho;
            }
            return true;
        }
    }
    return false;
}

[[nodiscard]] Wall make_plane(const std::string& name, int material, const Vec3& point, const Vec3& normal);
[[nodiscard]] Wall make_plate(const std::string& name, int material, const Vec3& centre, const Vec3& normal,
                              const Vec3& u_axis, double length_u, double length_w);
[[nodiscard]] Wall make_cylinder(const std::string& name, int material, const Vec3& axis_point, const Vec3& axis,
                                 double radius, bool inside, double axial_min, double axial_max);

}  // namespace shearlab
