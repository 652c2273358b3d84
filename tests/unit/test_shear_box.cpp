// Shear box walls: the force on the upper ring (and on the lid) is exactly what
// the particles touching it receive, summed back (force balance), for both box
// shapes; and the box geometry predicates.
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "contact/registry.hpp"
#include "geometry/shear_box.hpp"

namespace shearlab {
namespace {

Simulation box_with_particles(ShearBoxSpec::Shape shape, ShearBox& box) {
    Simulation sim;
    const int soil = sim.materials.add({"soil", 1.488e7, 0.25, 1800.0});
    const int steel = sim.materials.add({"steel", 7.9e10, 0.3, 7850.0});
    InteractionProps ip;
    sim.materials.set_interaction(soil, soil, ip);
    sim.materials.set_interaction(soil, steel, ip);
    sim.materials.set_interaction(steel, steel, ip);
    sim.set_contact_model(make_contact_model(LawSpec{}));
    sim.gravity = Vec3(0, 0, -9.81);
    ShearBoxSpec spec;
    spec.shape = shape;
    spec.ring_material = steel;
    spec.plate_material = steel;
    box.install(sim, spec, 0.02);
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

}  // namespace
}  // namespace shearlab
