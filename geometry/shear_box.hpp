// The direct shear box as a composite of walls (STYLE.md 2.5):
//
//   cylindrical (ELE 26-2112 type): two rings of inner diameter D and height H
//     (defaults 60 mm, 12.7 mm) stacked on the z axis with an optional gap g
//     between them; a bottom plate at z = 0 and a lid (a plane facing down).
//   square (BS 1377 / ASTM D3080 type): the same with two square frames of side
//     L, each made of four finite plates.
//
// z = 0 is the bottom plate; the shear plane is at z = H + g/2. The lower ring
// and the bottom plate are fixed; the upper ring moves along +x at the shear
// speed; the lid rides with the upper ring horizontally and is driven
// vertically by a servo (geometry/servo.hpp). Rings have a wall thickness, so
// a sphere at a ring's rim meets its end face or edge (matters once the rings
// are offset, and with a gap).
//
// Forces (N): the shear force is the resistance to the upper ring's motion,
// minus the x force the particles exert on its walls; the lid's share (friction
// on the lid, same sign) is reported separately; the lower ring's force is the
// +x force the particles exert on it (it balances the shear force through the
// sample); the normal force is the upward force on the lid.
#pragma once

#include <string>
#include <vector>

#include "core/simulation.hpp"

namespace shearlab {

struct ShearBoxSpec {
    enum class Shape { cylinder, square };
    Shape shape = Shape::cylinder;
    double width = 0.060;           // inner diameter or side, m
    double ring_height = 0.0127;    // each ring, m
    double upper_ring_height = 0.0; // m; 0: same as ring_height
    double gap = 0.0;               // vertical gap between the rings, m
    double wall_thickness = 0.020;  // ring wall thickness, m (covers the crescents opened by the offset)
    // the lid's tilt about its centre line along y (geometry/servo.hpp
    // TiltServo): 0 fixed, 1 free on its ball seat; within +-lid_max_tilt
    double lid_tilt = 0.0;          // freedom lambda, [0, 1]
    double lid_max_tilt = 0.05;     // rad
    int ring_material = 0;          // material index of the rings
    int plate_material = 0;         // bottom plate and lid
};

// Horizontal cross-section area of the sample in a box of this shape, m^2.
[[nodiscard]] double sample_area(const ShearBoxSpec& s);

class ShearBox {
public:
    // Adds the walls to the simulation (the lid at lid_height, m).
    void install(Simulation& sim, const ShearBoxSpec& spec, double lid_height);

    [[nodiscard]] const ShearBoxSpec& spec() const { return spec_; }
    [[nodiscard]] double shear_plane() const { return spec_.ring_height + 0.5 * spec_.gap; }
    [[nodiscard]] double top() const;  // top of the upper ring, m
    // Horizontal cross-section area of the sample, m^2.
    [[nodiscard]] double area() const;
    // True if x lies inside the box: above the bottom plate and below the lid
    // at lid_z, and laterally within the walls (the upper ring offset by
    // `offset` along x above the shear plane), allowing `margin` m everywhere.
    [[nodiscard]] bool contains(const Vec3& x, double offset, double lid_z, double margin) const;

    void set_shear_velocity(Simulation& sim, double v) const;  // upper ring and lid, m/s along x
    void set_lid_velocity(Simulation& sim, double vz) const;   // m/s along z (negative: down)
    void set_lid_tilt_rate(Simulation& sim, double wy) const;  // rad/s about the lid's centre line along y
    [[nodiscard]] double lid_tilt(const Simulation& sim) const;         // rad about y (0: level)
    // The height of the lid's face above the point (x, y) of x (m): its centre
    // height when it is level, the tilted plane's height there when it is not.
    [[nodiscard]] double lid_height_at(const Simulation& sim, const Vec3& x) const;
    [[nodiscard]] double lid_tilt_moment(const Simulation& sim) const;  // N m, the particles' moment on the lid about y
    // The rotational stiffness of the sample under the lid about its centre
    // line, N m/rad: the lid's normal stiffness times the second moment of
    // the box's cross-section per unit area (W^2/12 square, W^2/16 round).
    [[nodiscard]] double lid_rotational_stiffness(const Simulation& sim) const;
    [[nodiscard]] double shear_force(const Simulation& sim) const;      // N, x force on the upper ring
    [[nodiscard]] double lid_shear_force(const Simulation& sim) const;  // N, x force on the lid
    [[nodiscard]] double lower_shear_force(const Simulation& sim) const;  // N, x force on the lower ring
    [[nodiscard]] double normal_force(const Simulation& sim) const;     // N, upward force on the lid
    [[nodiscard]] double lid_stiffness(const Simulation& sim) const;    // N/m
    [[nodiscard]] double lid_height(const Simulation& sim) const;       // m
    [[nodiscard]] double offset(const Simulation& sim) const;           // upper ring displacement, m
    [[nodiscard]] const std::vector<int>& upper_walls() const { return upper_; }
    [[nodiscard]] const std::vector<int>& lower_walls() const { return lower_; }
    [[nodiscard]] int lid() const { return lid_; }
    [[nodiscard]] int bottom() const { return bottom_; }

private:
    ShearBoxSpec spec_;
    std::vector<int> lower_, upper_;
    int lid_ = -1;
    int bottom_ = -1;
    double upper_x0_ = 0.0;
};

}  // namespace shearlab
