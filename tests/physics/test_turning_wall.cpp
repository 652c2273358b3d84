// Walls that turn about their origin (core/wall.hpp) and the lid's tilt servo
// (geometry/servo.hpp TiltServo): the exact rotation of the wall's frame, the
// surface velocity its contacts see (the verify case of a sphere on a turning
// plane), the neighbour list that follows a surface moving far from the
// origin, and a lid on two supports of unequal height whose tilt is known in
// closed form.
#include <gtest/gtest.h>

#include <cmath>

#include "contact/registry.hpp"
#include "core/simulation.hpp"
#include "geometry/servo.hpp"
#include "study/verify/verify.hpp"
#include "study/verify/verify_util.hpp"
#include "verify_test_util.hpp"

namespace shearlab {
namespace {

using TurningWall = testing_util::OneThread;
using testing_util::expect_rows_within;

TEST_F(TurningWall, SphereOnATurningPlane) {
    // The bounds of the spinning sphere on a plane (test_plane_motion.cpp),
    // the same Coulomb cap and the same tangential damping: the acceleration
    // mu g while sliding, less the turning of the surface velocity under the
    // sphere as it moves (1e-4 in the slope, see the case): 1e-3; the end of
    // the slip ~0.5 % late: 1e-2; the rolling speed by angular momentum: 1e-3. The plane's work, the
    // positive power -(F.v + T.omega) of the walls summed by the energy
    // bound, against mu m g v_b t: the start of the slide (the tangential
    // spring builds over a few steps of 0.8 t_s ~ 2000) and the sampling at
    // one step: 1e-3. Without the turning term the work is 0.
    expect_rows_within(case_turning_plane(),
                       {{"acceleration while sliding (mu g)", 1e-3},
                        {"end of the slip", 1e-2},
                        {"rolling speed 2/7 v_b", 1e-3},
                        {"work of the plane while sliding", 1e-3}},
                       4);
}

TEST(TurningWallFrame, NormalAndAxisFollowTheExactRotation) {
    // 1000 steps of omega dt about a tilted axis: the frame is turned by the
    // exact angle 1000 omega dt about it; each step renormalises, so the error
    // is round-off accumulating over the steps: 1e-12.
    Wall w = make_plate("p", 0, Vec3(0.01, 0, 0.02), Vec3(0, 0, -1), Vec3(1, 0, 0), 0.06, 0.06);
    w.reach = 0.05;
    const Vec3 axis = Vec3(0.3, 1.0, 0.2).normalized();
    const double omega = 2.0, dt = 1e-5;
    w.angular_velocity = omega * axis;
    for (int k = 0; k < 1000; ++k) w.advance(dt);
    const Eigen::AngleAxisd r(1000 * omega * dt, axis);
    EXPECT_LT((w.normal - r * Vec3(0, 0, -1)).norm(), 1e-12);
    EXPECT_LT((w.u - r * Vec3(1, 0, 0)).norm(), 1e-12);
    EXPECT_NEAR(w.turned, 1000 * omega * dt, 1e-14);
    EXPECT_LT((w.origin - Vec3(0.01, 0, 0.02)).norm(), 1e-18);  // it turns about its origin
    // a point of the surface moves at omega x (p - origin)
    const Vec3 pt = w.origin + 0.02 * w.u;
    EXPECT_LT((w.point_velocity(pt) - omega * axis.cross(0.02 * w.u)).norm(), 1e-15);
    // a spin whose norm underflows (a filter decaying towards 0) turns nothing
    Wall tiny = make_plane("t", 0, Vec3::Zero(), Vec3::UnitZ());
    tiny.reach = 0.05;
    tiny.angular_velocity = Vec3(0, 1e-170, 0);
    tiny.advance(dt);
    EXPECT_EQ(tiny.normal, Vec3::UnitZ());
    // a wall that turns without a reach cannot tell the neighbour list how far
    // it moves: the simulation refuses to step it (before any thread starts)
    Simulation sim;
    const int ms = verify_detail::material_index(sim, benchmark_material("soil"));
    sim.materials.set_interaction(ms, ms, verify_detail::interaction(0.3, 0.5));
    sim.set_contact_model(make_contact_model(LawSpec{}));
    sim.particles.add(1, ms, 0.002, 2650.0, Vec3(0, 0, 0.01));
    Wall bad = make_plane("q", ms, Vec3::Zero(), Vec3::UnitZ());
    bad.angular_velocity = Vec3(0, 1, 0);
    sim.walls.push_back(bad);
    sim.set_time_step(dt);
    sim.initialize();
    EXPECT_THROW(sim.step(), std::invalid_argument);
    EXPECT_THROW((void)sim.run(10), std::invalid_argument);
}

// A lid (a plane facing down, turning about its origin on the z axis) over
// two fixed soil spheres of radius R at x = -a and x = +a, the one at +a
// higher by h. A vertical servo holds the lid's force at F; the tilt servo
// turns it.
struct TwoSupports {
    static constexpr double R = 0.002, a = 0.01, h = 2e-4, F = 20.0, dt = 5e-6;
    Simulation sim;
    ServoController servo;
    TiltServo tilt;

    explicit TwoSupports(double freedom) {
        const int ms = verify_detail::material_index(sim, benchmark_material("soil"));
        const int mw = verify_detail::material_index(sim, benchmark_material("steel"));
        // frictionless: a lid that slides over its supports as it turns
        // would otherwise store tangential forces whose moment the balance
        // includes, and the closed form below is for normal forces alone
        sim.materials.set_interaction(ms, ms, verify_detail::interaction(0.3, 0.0));
        sim.materials.set_interaction(ms, mw, verify_detail::interaction(0.3, 0.0));
        sim.set_contact_model(make_contact_model(LawSpec{}));
        sim.particles.add(1, ms, R, 2650.0, Vec3(-a, 0, 0));
        sim.particles.add(2, ms, R, 2650.0, Vec3(a, 0, h));
        sim.particles.fixed[0] = sim.particles.fixed[1] = 1;
        Wall lid = make_plane("lid", mw, Vec3(0, 0, R + h + 1e-5), -Vec3::UnitZ());
        lid.reach = 0.05;
        sim.walls.push_back(lid);
        tilt.freedom = freedom;
        tilt.max_rate = servo.max_velocity / a;
        sim.add_controller([this](Simulation& s) {
            Wall& w = s.walls[0];
            w.velocity.z() = -servo.step(w.force.z(), F, w.stiffness, s.dt());
            w.angular_velocity.y() = tilt.step(w.torque.y(), theta(), k_rot(), s.dt());
        });
        sim.set_time_step(dt);
        sim.initialize();
    }
    // the lid's normal (-sin theta, 0, -cos theta)
    [[nodiscard]] double theta() const { return std::atan2(-sim.walls[0].normal.x(), -sim.walls[0].normal.z()); }
    // the supports' rotational stiffness about the lid's centre line
    [[nodiscard]] double k_rot() const { return sim.walls[0].stiffness * a * a; }
    void settle() { sim.run(60000); }  // 0.3 s; the servos converge within ~0.05 s
};

// The free lid's rest in closed form: the lid's plane through o = (0, 0, z)
// with the normal n = (-sin t, 0, -cos t); support i at x_i has the overlap
// d_i = R - (x_i - o).n and the Hertz force f_i = 4/3 E* sqrt(R) d_i^(3/2)
// along -n at the in-plane distance s_i = (x_i - o).(cos t, 0, -sin t) from
// the lid's centre line. At rest: sum f_i cos t = F and sum f_i s_i = 0.
// Solved by Newton's method (finite-difference Jacobian) from equal overlaps.
struct FreeRest {
    double theta = 0.0, z = 0.0, f1 = 0.0, f2 = 0.0;
};
FreeRest free_rest(double e_star) {
    using T = TwoSupports;
    const double k = 4.0 / 3.0 * e_star * std::sqrt(T::R);
    const Vec3 x[2] = {Vec3(-T::a, 0, 0), Vec3(T::a, 0, T::h)};
    const auto forces = [&](double t, double z, double* f, double* s) {
        const Vec3 o(0, 0, z), n(-std::sin(t), 0, -std::cos(t)), e(std::cos(t), 0, -std::sin(t));
        for (int i = 0; i < 2; ++i) {
            const double d = T::R - (x[i] - o).dot(n);
            f[i] = d > 0.0 ? k * std::pow(d, 1.5) : 0.0;
            s[i] = (x[i] - o).dot(e);
        }
    };
    const auto residual = [&](double t, double z) {
        double f[2], s[2];
        forces(t, z, f, s);
        return Eigen::Vector2d((f[0] + f[1]) * std::cos(t) - T::F, f[0] * s[0] + f[1] * s[1]);
    };
    // start from equal overlaps carrying F/2 each
    const double d0 = std::pow(0.5 * T::F / k, 2.0 / 3.0);
    Eigen::Vector2d u(-std::atan(T::h / (2 * T::a)), T::R + 0.5 * T::h - d0);
    for (int it = 0; it < 50; ++it) {
        const Eigen::Vector2d r = residual(u[0], u[1]);
        Eigen::Matrix2d j;
        const double ht = 1e-9, hz = 1e-11;
        j.col(0) = (residual(u[0] + ht, u[1]) - r) / ht;
        j.col(1) = (residual(u[0], u[1] + hz) - r) / hz;
        u -= j.lu().solve(r);
    }
    FreeRest out;
    out.theta = u[0];
    out.z = u[1];
    double f[2], s[2];
    forces(u[0], u[1], f, s);
    out.f1 = f[0];
    out.f2 = f[1];
    return out;
}

TEST(LidTilt, AFreeLidComesToTheRestOfItsMomentBalance) {
    // Free (lambda = 1): the servo drives the moment to zero and the force to
    // F, so the lid must rest where the closed form above puts it. The tilt
    // is near -atan(h / (2a)) (equal overlaps), but not at it: the two
    // contacts sit at different heights, so their in-plane distances from the
    // centre line differ by ~R sin(theta) and so do the forces (0.3 %). Both
    // servos converge geometrically at rest: 1e-6 of theta and of F.
    TwoSupports r(1.0);
    r.settle();
    const FreeRest ref = free_rest(verify_detail::e_star(benchmark_material("soil"), benchmark_material("steel")));
    const double f1 = -r.sim.particles.f[0].z(), f2 = -r.sim.particles.f[1].z();
    EXPECT_NEAR(r.theta(), ref.theta, 1e-6 * std::abs(ref.theta));
    EXPECT_NEAR(r.sim.walls[0].origin.z(), ref.z, 1e-9);  // m, of the 2 mm support
    EXPECT_NEAR(f1, ref.f1 * std::cos(ref.theta), 1e-6 * TwoSupports::F);
    EXPECT_NEAR(f2, ref.f2 * std::cos(ref.theta), 1e-6 * TwoSupports::F);
    EXPECT_NEAR(ref.theta, -std::atan(TwoSupports::h / (2 * TwoSupports::a)), 0.01 * std::abs(ref.theta));
    EXPECT_LT(std::abs(r.sim.walls[0].torque.y()), 1e-6 * TwoSupports::F * TwoSupports::a);
}

TEST(LidTilt, AFixedLidNeverTurnsAndAHeldOneBalancesItsRestraint) {
    // Fixed (lambda = 0): the lid stays level to the bit, the higher support
    // carries more, and the two forces are Hertz's on their overlaps,
    // F1/F2 = (d1/d2)^(3/2), d2 - d1 = h (1e-6: the contacts at rest, no
    // damping force left).
    TwoSupports fixed(0.0);
    fixed.settle();
    EXPECT_EQ(fixed.sim.walls[0].normal, Vec3(0, 0, -1));
    EXPECT_EQ(fixed.sim.walls[0].turned, 0.0);
    const double lid_z = fixed.sim.walls[0].origin.z();
    const double d1 = TwoSupports::R - lid_z, d2 = TwoSupports::R + TwoSupports::h - lid_z;
    const double f1 = -fixed.sim.particles.f[0].z(), f2 = -fixed.sim.particles.f[1].z();
    EXPECT_NEAR(f1 + f2, TwoSupports::F, 1e-4 * TwoSupports::F);
    if (d1 > 0.0)
        EXPECT_NEAR(f1 / f2, std::pow(d1 / d2, 1.5), 1e-6);
    else
        EXPECT_EQ(f1, 0.0);
    EXPECT_GT(f2, f1);
    // Held (lambda = 0.5): the restraint k_theta = k_rot (1 - lambda) / lambda
    // = k_rot, so the lid rests where M = k_rot theta (1e-3: the servo's
    // resolution over a product of two small numbers), between level and
    // free, and both supports carry load.
    TwoSupports held(0.5);
    held.settle();
    const double m = held.sim.walls[0].torque.y();
    EXPECT_NEAR(m, held.k_rot() * held.theta(), 1e-3 * std::abs(m));
    const double free_theta = -std::atan(TwoSupports::h / (2 * TwoSupports::a));
    EXPECT_LT(held.theta(), 0.0);
    EXPECT_GT(held.theta(), free_theta);
    EXPECT_GT(-held.sim.particles.f[0].z(), 0.05 * TwoSupports::F);
}

TEST(LidTilt, TheNeighbourListFollowsASurfaceThatTurnsFarFromItsOrigin) {
    // A fixed sphere 25 mm from the lid's centre, 0.3 mm below it: the lid
    // turns down onto it (its origin never moves, so a list that watched
    // only the origin would never see the sphere). The contact must be found
    // at the step the surface arrives: the first force appears when the
    // lid's plane reaches the sphere, within one step's turn.
    Simulation sim;
    const int ms = verify_detail::material_index(sim, benchmark_material("soil"));
    const int mw = verify_detail::material_index(sim, benchmark_material("steel"));
    sim.materials.set_interaction(ms, mw, verify_detail::interaction(0.3, 0.5));
    sim.materials.set_interaction(ms, ms, verify_detail::interaction(0.3, 0.5));
    sim.set_contact_model(make_contact_model(LawSpec{}));
    const double R = 0.002, x = 0.025, gap = 3e-4, omega = 0.5, dt = 5e-6;
    sim.particles.add(1, ms, R, 2650.0, Vec3(x, 0, 0));
    sim.particles.fixed[0] = 1;
    Wall lid = make_plane("lid", mw, Vec3(0, 0, R + gap), -Vec3::UnitZ());
    lid.reach = 0.05;
    lid.angular_velocity = Vec3(0, omega, 0);  // omega > 0: the +x side comes down
    sim.walls.push_back(lid);
    sim.set_time_step(dt);
    sim.initialize();
    double touched_at = -1.0;
    for (int k = 0; k < 20000 && touched_at < 0.0; ++k) {
        sim.step();
        if (sim.walls[0].force.z() > 0.0) touched_at = sim.time();
    }
    ASSERT_GT(touched_at, 0.0) << "the turning lid never touched the sphere";
    // the distance from the centre to the plane through the origin with the
    // normal (-sin t, 0, -cos t), (x_c - o) . n = -x sin t + (R + gap) cos t,
    // has just fallen below R
    const double t = omega * touched_at;
    const double dist = -x * std::sin(t) + (R + gap) * std::cos(t);
    EXPECT_LT(dist, R);
    EXPECT_GT(dist, R - x * std::abs(omega) * dt * 1.01);
}

}  // namespace
}  // namespace shearlab
