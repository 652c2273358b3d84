// Shear box walls: the force on the upper ring (and on the lid) is exactly what
// the particles touching it receive, summed back (force balance), for both box
// shapes; the square frames' end faces (what they hold, the edge they share
// with the inner faces counted once); and the box geometry predicates.
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "contact/registry.hpp"
#include "geometry/shear_box.hpp"

namespace shearlab {
namespace {

// A box of `shape` (steel rings and plates, the lid at `lid`) in `sim`, with a
// soil material (index 0) and the default Hertz-Mindlin law.
void install_box(Simulation& sim, ShearBox& box, ShearBoxSpec::Shape shape, double lid) {
    const int soil = sim.materials.add({"soil", 1.488e7, 0.25, 1800.0});
    const int steel = sim.materials.add({"steel", 7.9e10, 0.3, 7850.0});
    InteractionProps ip;
    sim.materials.set_interaction(soil, soil, ip);
    sim.materials.set_interaction(soil, steel, ip);
    sim.materials.set_interaction(steel, steel, ip);
    sim.set_contact_model(make_contact_model(LawSpec{}));
    ShearBoxSpec spec;
    spec.shape = shape;
    spec.ring_material = steel;
    spec.plate_material = steel;
    box.install(sim, spec, lid);
}

Simulation box_with_particles(ShearBoxSpec::Shape shape, ShearBox& box) {
    Simulation sim;
    install_box(sim, box, shape, 0.02);
    const int soil = 0;
    sim.gravity = Vec3(0, 0, -9.81);
    // spheres pressed against the walls of both rings and the lid (overlap 0.1 mm)
    const double r = 3e-3, a = 0.03 - r + 1e-4;
    int id = 0;
    for (double z : {0.006, 0.018})
        for (double ang = 0.0; ang < 6.28; ang += 0.7)
            (void)sim.particles.add(++id, soil, r, 1800.0, Vec3(a * std::cos(ang) * 0.999, a * std::sin(ang) * 0.999, z),
                                    Vec3(0.01, -0.02, 0.0), Vec3(3.0, 1.0, -2.0));
    (void)sim.particles.add(++id, soil, r, 1800.0, Vec3(0.0, 0.0, 0.02 - r + 1e-4));
    sim.set_time_step(5e-6);
    box.set_shear_velocity(sim, 0.05);
    sim.initialize();
    sim.contact_model().record_contacts(true);
    sim.run(20);
    return sim;
}

void check_balance(ShearBoxSpec::Shape shape) {
    ShearBox box;
    Simulation sim = box_with_particles(shape, box);
    Vec3 on_upper = Vec3::Zero(), on_lid = Vec3::Zero();
    sim.contact_model().for_each_contact(sim.pair_list(), [&](const ContactRecord& c) {
        if (c.j >= 0) return;
        const int w = -1 - c.j;
        for (int u : box.upper_walls())
            if (w == u) on_upper += c.force_on_i;
        if (w == box.lid()) on_lid += c.force_on_i;
    });
    ASSERT_GT(on_upper.norm(), 0.0);  // the set-up does load the ring
    ASSERT_GT(on_lid.norm(), 0.0);
    // shear force = resistance = minus the particles' x force on the ring =
    // the x force the ring gives the particles; round-off of a 20-term sum
    EXPECT_NEAR(box.shear_force(sim), on_upper.x(), 1e-12 * on_upper.norm());
    EXPECT_NEAR(box.normal_force(sim), -on_lid.z(), 1e-12 * on_lid.norm());
}

TEST(ShearBox, UpperRingForceIsWhatItsParticlesReceiveCylinder) { check_balance(ShearBoxSpec::Shape::cylinder); }
TEST(ShearBox, UpperRingForceIsWhatItsParticlesReceiveSquare) { check_balance(ShearBoxSpec::Shape::square); }

TEST(ShearBox, ContainsFollowsTheOffsetAboveTheShearPlane) {
    Simulation sim;
    ShearBox box;
    ShearBoxSpec spec;
    (void)sim.materials.add({"steel", 7.9e10, 0.3, 7850.0});
    box.install(sim, spec, 0.02);
    const double off = 0.01;
    EXPECT_TRUE(box.contains(Vec3(0.035, 0.0, 0.018), off, 0.02, 0.0));   // upper half, shifted ring
    EXPECT_FALSE(box.contains(Vec3(0.035, 0.0, 0.006), off, 0.02, 0.0));  // lower half, fixed ring
    EXPECT_FALSE(box.contains(Vec3(0.0, 0.0, 0.021), off, 0.02, 0.0));    // above the lid
    EXPECT_FALSE(box.contains(Vec3(0.0, 0.0, -0.001), off, 0.02, 0.0));   // below the floor
}

TEST(ShearBox, ATiltedLidStandsHigherOnItsRaisedSide) {
    // The lid turned by theta about its centre line: its face stands
    // tan(theta) x higher or lower at x from the centre (to round-off), the
    // tilt reads back, and a particle under the raised edge is still inside
    // the box where a level lid at the centre height would count it lost.
    Simulation sim;
    ShearBox box;
    ShearBoxSpec spec;
    spec.lid_tilt = 1.0;
    (void)sim.materials.add({"steel", 7.9e10, 0.3, 7850.0});
    box.install(sim, spec, 0.02);
    EXPECT_EQ(box.lid_height_at(sim, Vec3(0.025, 0.01, 0.0)), 0.02);  // level: the centre height, bit for bit
    const double theta = -0.04;  // the +x edge up
    box.set_lid_tilt_rate(sim, theta / 1e-3);
    sim.walls[static_cast<std::size_t>(box.lid())].advance(1e-3);
    box.set_lid_tilt_rate(sim, 0.0);
    EXPECT_NEAR(box.lid_tilt(sim), theta, 1e-15);
    const double x = 0.025;
    EXPECT_NEAR(box.lid_height_at(sim, Vec3(x, 0.01, 0.0)), 0.02 - std::tan(theta) * x, 1e-15);
    EXPECT_NEAR(box.lid_height_at(sim, Vec3(-x, 0.0, 0.0)), 0.02 + std::tan(theta) * x, 1e-15);
    const Vec3 under_edge(x, 0.0, 0.0205);
    EXPECT_FALSE(box.contains(under_edge, 0.0, 0.02, 0.0));
    EXPECT_TRUE(box.contains(under_edge, 0.0, box.lid_height_at(sim, under_edge), 0.0));
}

// A square box with one sphere of radius 3 mm at `x` (no gravity), after one
// step: the sphere's wall contacts (wall index, force on the sphere).
std::vector<std::pair<int, Vec3>> square_box_contacts(const Vec3& x, ShearBox& box, Simulation& sim,
                                                      double offset = 0.0) {
    install_box(sim, box, ShearBoxSpec::Shape::square, 0.03);
    const int soil = 0;
    // the upper frame moved along +x by `offset` (walls, rims and lid)
    for (int w : box.upper_walls()) sim.walls[static_cast<std::size_t>(w)].origin.x() += offset;
    (void)sim.particles.add(1, soil, 3e-3, 1800.0, x);
    sim.set_time_step(1e-7);
    sim.initialize();
    sim.contact_model().record_contacts(true);
    sim.run(1);
    std::vector<std::pair<int, Vec3>> out;
    sim.contact_model().for_each_contact(sim.pair_list(), [&](const ContactRecord& c) {
        if (c.j < 0) out.emplace_back(-1 - c.j, c.force_on_i);
    });
    return out;
}

// Hertz, a sphere of radius R against a flat wall, overlap d: 4/3 E* sqrt(R d) d.
double hertz_on_steel(double radius, double overlap) {
    const auto young = [](double g, double nu) { return 2.0 * g * (1.0 + nu); };
    const double e_star = 1.0 / ((1.0 - 0.25 * 0.25) / young(1.488e7, 0.25) + (1.0 - 0.3 * 0.3) / young(7.9e10, 0.3));
    return 4.0 / 3.0 * e_star * std::sqrt(radius * overlap) * overlap;
}

TEST(ShearBox, ASquareFramesEndFacesHoldWhatTheOffsetUncovers) {
    // the upper frame moved 8 mm along +x: a sphere of the upper half at
    // x = 34 mm, over the lower frame's +x wall (x = 30..50 mm), 10 um into
    // its top face at the shear plane (12.7 mm): held up by it, with the Hertz
    // force of a flat (5e-4: the sphere starts at rest, and the damping of the
    // velocity its first half-kick gives it, ~5e-5 m/s, adds ~3e-5 N)
    {
        Simulation sim;
        ShearBox box;
        const double r = 3e-3, d = 1e-5;
        const auto c = square_box_contacts(Vec3(0.034, 0.0, 0.0127 + r - d), box, sim, 0.008);
        ASSERT_EQ(c.size(), 1u);
        EXPECT_EQ(sim.walls[static_cast<std::size_t>(c[0].first)].name, "lower_ring_rim_xmax");
        EXPECT_NEAR(c[0].second.z(), hertz_on_steel(r, d), 5e-4 * hertz_on_steel(r, d));
        EXPECT_NEAR(c[0].second.x(), 0.0, 1e-12);
    }
    // under the upper frame's -x wall once it moved 8 mm: the wall's bottom
    // face (x = -50..-30 mm + 8 mm) holds down a sphere of the lower half at
    // x = -25 mm, which the offset left without an upper wall above it
    {
        Simulation sim;
        ShearBox box;
        const double r = 3e-3, d = 1e-5;
        const auto c = square_box_contacts(Vec3(-0.025, 0.0, 0.0127 - r + d), box, sim, 0.008);
        ASSERT_EQ(c.size(), 1u);
        EXPECT_EQ(sim.walls[static_cast<std::size_t>(c[0].first)].name, "upper_ring_rim_xmin");
        EXPECT_NEAR(c[0].second.z(), -hertz_on_steel(r, d), 5e-4 * hertz_on_steel(r, d));
    }
    // the inner face's top edge and the end face's inner edge are one edge:
    // a sphere of the upper half sliding over it (the upper frame 8 mm on)
    // has one contact, not two
    {
        Simulation sim;
        ShearBox box;
        const double r = 3e-3, d = 1e-5;
        // centre 1.5 mm above the shear plane, inside the lower frame's
        // opening, the edge at distance r - d
        const double h = 1.5e-3, s = std::sqrt((r - d) * (r - d) - h * h);
        const auto c = square_box_contacts(Vec3(0.03 - s, 0.0, 0.0127 + h), box, sim, 0.008);
        ASSERT_EQ(c.size(), 1u);
        EXPECT_EQ(sim.walls[static_cast<std::size_t>(c[0].first)].name, "lower_ring_xmax");
    }
    // over the end face 0.5 mm beside the inner face (behind it): the end
    // face alone, not also the inner face's edge from behind
    {
        Simulation sim;
        ShearBox box;
        const double r = 3e-3;
        const auto c = square_box_contacts(Vec3(0.0305, 0.0, 0.0127 + 2.9e-3), box, sim, 0.008);
        ASSERT_EQ(c.size(), 1u);
        EXPECT_EQ(sim.walls[static_cast<std::size_t>(c[0].first)].name, "lower_ring_rim_xmax");
        EXPECT_NEAR(c[0].second.x(), 0.0, 1e-12);
        // the same under the moved upper frame's trailing wall
        Simulation up;
        ShearBox ubox;
        const auto u = square_box_contacts(Vec3(-0.0225, 0.0, 0.0127 - 2.9e-3), ubox, up, 0.008);
        ASSERT_EQ(u.size(), 1u);
        EXPECT_EQ(up.walls[static_cast<std::size_t>(u[0].first)].name, "upper_ring_rim_xmin");
        (void)r;
    }
    // a zero thickness: no end faces (the plates alone)
    {
        Simulation sim;
        ShearBox box;
        ShearBoxSpec spec;
        spec.shape = ShearBoxSpec::Shape::square;
        spec.wall_thickness = 0.0;
        (void)sim.materials.add({"steel", 7.9e10, 0.3, 7850.0});
        box.install(sim, spec, 0.03);
        EXPECT_EQ(box.upper_walls().size(), 4u);
        EXPECT_EQ(box.lower_walls().size(), 4u);
    }
}

// The neighbour list takes a sphere that may cross the open edge within the
// skin: listed for the end face while still inside the box.
TEST(ShearBox, ASphereInsideTheBoxIsListedForTheEndFaceItMayReach) {
    Wall w = make_plate("rim", 0, Vec3(0.04, 0.0, 0.0127), Vec3::UnitZ(), -Vec3::UnitY(), 0.1, 0.02);
    w.open_low_w = true;
    const Vec3 inside(0.0295, 0.0, 0.0127 + 2.9e-3);  // 0.5 mm inside the inner edge
    double dist = 0.0;
    Vec3 n;
    EXPECT_FALSE(w.closest(inside, 3e-3, dist, n));  // the edge is the inner face's
    EXPECT_TRUE(w.reaches(inside, 3e-3 + 1e-3));     // but within the skin of the face
    EXPECT_TRUE(w.closest(Vec3(0.0305, 0.0, 0.0127 + 2.9e-3), 3e-3, dist, n));  // over the face
    EXPECT_NEAR(dist, 2.9e-3, 1e-15);
}

// A sphere of the upper half sliding from over the lower frame's opening
// onto its end face, within one neighbour list (0.5 mm, under the skin's half
// of 0.75 mm): the end face takes it once it is over it.
TEST(ShearBox, ASphereSlidingOntoTheEndFaceMeetsIt) {
    Simulation sim;
    ShearBox box;
    install_box(sim, box, ShearBoxSpec::Shape::square, 0.03);
    for (int w : box.upper_walls()) sim.walls[static_cast<std::size_t>(w)].origin.x() += 0.008;
    const double r = 3e-3, d = 2e-4;
    (void)sim.particles.add(1, 0, r, 1800.0, Vec3(0.0298, 0.0, 0.0127 + r - d), Vec3(10.0, 0.0, 0.0));
    sim.set_time_step(1e-7);
    sim.initialize();
    sim.contact_model().record_contacts(true);
    sim.run(500);  // 0.5 mm along +x: to x = 30.3 mm, over the end face (30-50 mm)
    ASSERT_GT(sim.particles.x[0].x(), 0.0302);
    bool on_rim = false;
    sim.contact_model().for_each_contact(sim.pair_list(), [&](const ContactRecord& c) {
        if (c.j < 0 && sim.walls[static_cast<std::size_t>(-1 - c.j)].name == "lower_ring_rim_xmax") on_rim = true;
    });
    EXPECT_TRUE(on_rim) << "the end face was not in the sphere's neighbour list";
}

}  // namespace
}  // namespace shearlab
