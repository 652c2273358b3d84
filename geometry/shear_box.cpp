#include "geometry/shear_box.hpp"

#include <cmath>
#include <stdexcept>

namespace shearlab {

namespace {

int add_wall(Simulation& sim, Wall w) {
    sim.walls.push_back(std::move(w));
    return static_cast<int>(sim.walls.size() - 1);
}

// Four plates forming a square frame of inner side L between z0 and z1.
std::vector<int> square_frame(Simulation& sim, const std::string& name, int mat, double L, double z0, double z1) {
    std::vector<int> ids;
    const double h = z1 - z0, zc = 0.5 * (z0 + z1), a = 0.5 * L;
    // normals point into the box
    ids.push_back(add_wall(sim, make_plate(name + "_xmin", mat, Vec3(-a, 0, zc), Vec3::UnitX(), Vec3::UnitY(), L, h)));
    ids.push_back(add_wall(sim, make_plate(name + "_xmax", mat, Vec3(a, 0, zc), -Vec3::UnitX(), Vec3::UnitY(), L, h)));
    ids.push_back(add_wall(sim, make_plate(name + "_ymin", mat, Vec3(0, -a, zc), Vec3::UnitY(), Vec3::UnitX(), L, h)));
    ids.push_back(add_wall(sim, make_plate(name + "_ymax", mat, Vec3(0, a, zc), -Vec3::UnitY(), Vec3::UnitX(), L, h)));
    return ids;
}

// The end faces of a square frame's walls of thickness t at height z: four
// horizontal strips around the opening of side L, the x walls' strips over the
// corners (L + 2t long), the y walls' between them (L). Each strip's inner
// edge is the inner face's edge (open_low_w: counted once, by the inner face);
// w = normal x u points outward. They close the openings the offset of the two
// frames makes, as the cylinder's rims do.
void square_rims(Simulation& sim, const std::string& name, int mat, double L, double t, double z,
                 std::vector<int>& ids) {
    if (!(t > 0.0)) return;
    // the frame's inner faces become faces of solid walls: touched from the
    // box only (behind a face, the end face holds the sphere; both would
    // count the edge they share)
    for (int id : ids) sim.walls[static_cast<std::size_t>(id)].one_sided = true;
    const double a = 0.5 * L, c = a + 0.5 * t;
    const auto rim = [&](const char* side, const Vec3& centre, const Vec3& u, double length) {
        Wall w = make_plate(name + "_rim_" + side, mat, centre, Vec3::UnitZ(), u, length, t);
        w.open_low_w = true;
        ids.push_back(add_wall(sim, std::move(w)));
    };
    rim("xmin", Vec3(-c, 0, z), Vec3::UnitY(), L + 2.0 * t);   // w = z x y = -x
    rim("xmax", Vec3(c, 0, z), -Vec3::UnitY(), L + 2.0 * t);   // w = +x
    rim("ymin", Vec3(0, -c, z), -Vec3::UnitX(), L);            // w = -y
    rim("ymax", Vec3(0, c, z), Vec3::UnitX(), L);              // w = +y
}

double sum_x(const Simulation& sim, const std::vector<int>& ids) {
    double f = 0.0;
    for (int i : ids) f += sim.walls[static_cast<std::size_t>(i)].force.x();
    return f;
}

}  // namespace

void ShearBox::install(Simulation& sim, const ShearBoxSpec& spec, double lid_height) {
    if (!(spec.width > 0.0)) throw std::invalid_argument("shear box width must be > 0 m");
    if (!(spec.ring_height > 0.0)) throw std::invalid_argument("shear box ring height must be > 0 m");
    if (spec.gap < 0.0) throw std::invalid_argument("ring gap must be >= 0 m");
    spec_ = spec;
    if (spec_.upper_ring_height <= 0.0) spec_.upper_ring_height = spec_.ring_height;
    const double H = spec_.ring_height, g = spec_.gap;
    const double up0 = H + g, up1 = H + g + spec_.upper_ring_height;
    if (!(lid_height > 0.0)) throw std::invalid_argument("lid height must be > 0 m");
    bottom_ = add_wall(sim, make_plane("bottom", spec_.plate_material, Vec3::Zero(), Vec3::UnitZ()));
    if (spec_.shape == ShearBoxSpec::Shape::cylinder) {
        const double R = 0.5 * spec_.width;
        Wall lo = make_cylinder("lower_ring", spec_.ring_material, Vec3::Zero(), Vec3::UnitZ(), R, true, 0.0, H);
        lo.rim_thickness = spec_.wall_thickness;
        lower_ = {add_wall(sim, lo)};
        // the upper ring reaches high enough to hold the lid however the sample dilates
        Wall up = make_cylinder("upper_ring", spec_.ring_material, Vec3::Zero(), Vec3::UnitZ(), R, true, up0,
                                std::max(up1, lid_height + 0.5 * spec_.width));
        up.rim_thickness = spec_.wall_thickness;
        upper_ = {add_wall(sim, up)};
    } else {
        lower_ = square_frame(sim, "lower_ring", spec_.ring_material, spec_.width, 0.0, H);
        square_rims(sim, "lower_ring", spec_.ring_material, spec_.width, spec_.wall_thickness, H, lower_);
        upper_ = square_frame(sim, "upper_ring", spec_.ring_material, spec_.width, up0,
                              std::max(up1, lid_height + 0.5 * spec_.width));
        square_rims(sim, "upper_ring", spec_.ring_material, spec_.width, spec_.wall_thickness, up0, upper_);
    }
    if (!(spec_.lid_tilt >= 0.0 && spec_.lid_tilt <= 1.0)) throw std::invalid_argument("lid tilt freedom must be in [0, 1]");
    if (!(spec_.lid_max_tilt > 0.0 && spec_.lid_max_tilt < 0.5))
        throw std::invalid_argument("lid max tilt must be in (0, 0.5) rad");
    Wall lid = make_plane("lid", spec_.plate_material, Vec3(0, 0, lid_height), -Vec3::UnitZ());
    // a tilted lid moves its surface by at most this far from its centre per radian
    lid.reach = spec_.width;
    lid_ = add_wall(sim, lid);
    upper_x0_ = sim.walls[static_cast<std::size_t>(upper_.front())].origin.x();
}

double ShearBox::top() const { return spec_.ring_height + spec_.gap + spec_.upper_ring_height; }

double sample_area(const ShearBoxSpec& s) {
    return s.shape == ShearBoxSpec::Shape::cylinder ? 0.25 * k_pi * s.width * s.width : s.width * s.width;
}

double ShearBox::area() const { return sample_area(spec_); }

bool ShearBox::contains(const Vec3& x, double offset, double lid_z, double margin) const {
    if (x.z() < -margin || x.z() > lid_z + margin) return false;
    const double dx = x.z() > shear_plane() ? x.x() - offset : x.x();
    const double a = 0.5 * spec_.width + margin;
    if (spec_.shape == ShearBoxSpec::Shape::cylinder) return dx * dx + x.y() * x.y() <= a * a;
    return std::abs(dx) <= a && std::abs(x.y()) <= a;
}

void ShearBox::set_shear_velocity(Simulation& sim, double v) const {
    for (int i : upper_) sim.walls[static_cast<std::size_t>(i)].velocity.x() = v;
    sim.walls[static_cast<std::size_t>(lid_)].velocity.x() = v;
}

void ShearBox::set_lid_velocity(Simulation& sim, double vz) const {
    sim.walls[static_cast<std::size_t>(lid_)].velocity.z() = vz;
}

void ShearBox::set_lid_tilt_rate(Simulation& sim, double wy) const {
    sim.walls[static_cast<std::size_t>(lid_)].angular_velocity.y() = wy;
}

double ShearBox::lid_tilt(const Simulation& sim) const {
    // the lid's normal, (0, 0, -1) when level, turned by theta about y: (-sin theta, 0, -cos theta)
    const Vec3& n = sim.walls[static_cast<std::size_t>(lid_)].normal;
    return std::atan2(-n.x(), -n.z());
}

double ShearBox::lid_height_at(const Simulation& sim, const Vec3& x) const {
    const Wall& w = sim.walls[static_cast<std::size_t>(lid_)];
    if (w.normal.x() == 0.0 && w.normal.y() == 0.0) return w.origin.z();
    // the plane n . (p - o) = 0 at p = (x, y, z)
    return w.origin.z() - (w.normal.x() * (x.x() - w.origin.x()) + w.normal.y() * (x.y() - w.origin.y())) / w.normal.z();
}

double ShearBox::lid_tilt_moment(const Simulation& sim) const {
    return sim.walls[static_cast<std::size_t>(lid_)].torque.y();
}

double ShearBox::lid_rotational_stiffness(const Simulation& sim) const {
    const double w2 = spec_.width * spec_.width;
    return lid_stiffness(sim) * (spec_.shape == ShearBoxSpec::Shape::square ? w2 / 12.0 : w2 / 16.0);
}

// Resistance of the sample to the motion of the upper ring (+x): the particles
// push the ring along -x, so the shear force is minus their x force on it.
double ShearBox::shear_force(const Simulation& sim) const { return -sum_x(sim, upper_); }
double ShearBox::lower_shear_force(const Simulation& sim) const { return sum_x(sim, lower_); }
double ShearBox::lid_shear_force(const Simulation& sim) const {
    return -sim.walls[static_cast<std::size_t>(lid_)].force.x();
}
double ShearBox::normal_force(const Simulation& sim) const {
    return sim.walls[static_cast<std::size_t>(lid_)].force.z();
}
double ShearBox::lid_stiffness(const Simulation& sim) const {
    return sim.walls[static_cast<std::size_t>(lid_)].stiffness;
}
double ShearBox::lid_height(const Simulation& sim) const {
    return sim.walls[static_cast<std::size_t>(lid_)].origin.z();
}
double ShearBox::offset(const Simulation& sim) const {
    return sim.walls[static_cast<std::size_t>(upper_.front())].origin.x() - upper_x0_;
}

}  // namespace shearlab
