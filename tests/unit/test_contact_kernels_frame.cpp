// Frame tests of the composed contact laws (STYLE.md 2.7 item 1, after
// MercuryDPM ContactLawTestHelpers objectivenessTest):
//   * objectivity: the same history-dependent trajectory, rigidly rotated by a
//     random rotation Q (and translated, and given a common velocity), gives
//     Q F and Q tau;
//   * a rigidly co-rotating pair keeps its tangential spring (no spurious slip);
//   * a wall contact is the limit of a pair contact with a sphere of huge
//     radius and mass (STYLE.md 2.3: "a wall is simply a j with R = inf, m = inf").
// Every law in the registry is covered through a typed test.
#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <vector>

#include "contact/contact_geometry.hpp"
#include "contact/contact_law.hpp"
#include "contact/pair_input.hpp"

namespace shearlab {
namespace {

const Material k_soil{"soil", 1.488e7, 0.25, 1800.0};
const Material k_rock{"rock", 3.0e7, 0.30, 2600.0};

PairInput frame_input() {
    InteractionProps p;
    p.restitution = 0.4;
    p.friction = 0.35;
    p.rolling_friction = 0.08;
    p.normal_stiffness = 3.0e3;
    p.tangential_stiffness = 2.0e3;
    return {k_soil, k_rock, p};
}

struct Body {
    Vec3 x, v, w;
    double r, m;
};

// One step of a prescribed pair trajectory: bodies move with constant v and w,
// the contact is evaluated with its history.
template <class Law>
std::vector<ContactForce> run_pair(Body a, Body b, const typename Law::Params& p, int steps, double dt) {
    typename Law::History h{};
    std::vector<ContactForce> out;
    for (int s = 0; s < steps; ++s) {
        const Vec3 dx = a.x - b.x;
        const double dist = dx.norm();
        if (dist < a.r + b.r) out.push_back(Law::evaluate(pair_geometry(dx, dist, a.r, b.r, a.m, b.m, a.v, b.v, a.w, b.w), p, h, dt));
        else out.push_back(ContactForce{});
        a.x += a.v * dt;
        b.x += b.v * dt;
    }
    return out;
}

// A sliding, rolling, twisting and slowly approaching contact that passes
// from sticking to sliding within the run.
void reference_pair(Body& a, Body& b) {
    a = {Vec3(0.0, 0.0, 0.0), Vec3(0.02, -0.01, -0.004), Vec3(6.0, -3.0, 2.0), 2.0e-3, 6.0e-5};
    b = {Vec3(0.4e-3, -0.3e-3, -3.46e-3), Vec3(-0.01, 0.0, 0.0), Vec3(-2.0, 1.0, 9.0), 1.5e-3, 2.5e-5};
}

double max_norm(const std::vector<ContactForce>& r, Vec3 ContactForce::*field) {
    double m = 0.0;
    for (const auto& c : r) m = std::max(m, (c.*field).norm());
    return m;
}

template <class Law>
class FrameTest : public ::testing::Test {};

using Laws = ::testing::Types<ContactLaw<HertzNormal, MindlinTangential, NoRolling>,
                              ContactLaw<HertzNormal, MindlinTangential, ConstantTorqueRolling>,
                              ContactLaw<HertzNormal, MindlinTangential, EpsdRolling>,
                              ContactLaw<LinearNormal, LinearTangential, NoRolling>,
                              ContactLaw<LinearNormal, LinearTangential, ConstantTorqueRolling>,
                              ContactLaw<LinearNormal, LinearTangential, EpsdRolling>>;
TYPED_TEST_SUITE(FrameTest, Laws);

// Rotating the whole pair rigidly by a random rotation rotates forces and
// torques identically at every step of a history-dependent path. Tolerance
// 1e-11 of the largest force/torque: each step rounds the rotated inputs at
// 1e-16 and the history accumulates that over 300 steps, plus the
// sqrt/division chains (measured ~1e-14).
TYPED_TEST(FrameTest, RigidRotationRotatesForcesAndTorques) {
    using Law = TypeParam;
    const auto p = Law::mix(frame_input());
    const double dt = 2e-6;
    const int steps = 300;
    Body a, b;
    reference_pair(a, b);
    const auto ref = run_pair<Law>(a, b, p, steps, dt);
    const double f_scale = max_norm(ref, &ContactForce::f);
    const double t_scale = std::max(max_norm(ref, &ContactForce::torque_i), max_norm(ref, &ContactForce::torque_j));
    ASSERT_GT(f_scale, 0.0);
    ASSERT_GT(t_scale, 0.0);
    std::mt19937_64 rng(20261213);
    std::normal_distribution<double> gauss;
    for (int trial = 0; trial < 5; ++trial) {
        const Quat q = Quat(gauss(rng), gauss(rng), gauss(rng), gauss(rng)).normalized();
        const Eigen::Matrix3d Q = q.toRotationMatrix();
        Body ar{Q * a.x, Q * a.v, Q * a.w, a.r, a.m}, br{Q * b.x, Q * b.v, Q * b.w, b.r, b.m};
        const auto rot = run_pair<Law>(ar, br, p, steps, dt);
        for (int s = 0; s < steps; ++s) {
            const auto& r0 = ref[static_cast<std::size_t>(s)];
            const auto& r1 = rot[static_cast<std::size_t>(s)];
            ASSERT_LT((r1.f - Q * r0.f).norm(), 1e-11 * f_scale) << "trial " << trial << " step " << s;
            ASSERT_LT((r1.torque_i - Q * r0.torque_i).norm(), 1e-11 * t_scale) << "trial " << trial << " step " << s;
            ASSERT_LT((r1.torque_j - Q * r0.torque_j).norm(), 1e-11 * t_scale) << "trial " << trial << " step " << s;
            ASSERT_NEAR(r1.fn, r0.fn, 1e-11 * f_scale);
        }
    }
}

// Galilean invariance: a common translation and a common velocity change
// nothing. The shift of 0.1 m rounds positions at ~1e-17 m, i.e. 1e-12 of the
// overlap, hence the 1e-9 tolerance.
TYPED_TEST(FrameTest, CommonTranslationAndVelocityChangeNothing) {
    using Law = TypeParam;
    const auto p = Law::mix(frame_input());
    Body a, b;
    reference_pair(a, b);
    const auto ref = run_pair<Law>(a, b, p, 300, 2e-6);
    const Vec3 shift(0.1, -0.05, 0.02), vel(0.3, 0.2, -0.1);
    Body as{a.x + shift, a.v + vel, a.w, a.r, a.m}, bs{b.x + shift, b.v + vel, b.w, b.r, b.m};
    const auto mov = run_pair<Law>(as, bs, p, 300, 2e-6);
    const double f_scale = max_norm(ref, &ContactForce::f);
    const double t_scale = max_norm(ref, &ContactForce::torque_i);
    for (std::size_t s = 0; s < ref.size(); ++s) {
        ASSERT_LT((mov[s].f - ref[s].f).norm(), 1e-9 * f_scale) << s;
        ASSERT_LT((mov[s].torque_i - ref[s].torque_i).norm(), 1e-9 * t_scale) << s;
    }
}

// A loaded contact that then rotates rigidly with the pair (orbit and spin at
// the same Omega) has zero relative velocity: the spring must keep its length
// and turn with the pair. Returns |Ft(T) - R(T) Ft(0)| / |Ft(0)| after a quarter
// turn about `axis`.
template <class Law>
double quarter_turn_error(const typename Law::Params& p, const Vec3& n0, const Vec3& axis, double dt) {
    const double ri = 2e-3, rj = 1.5e-3, delta = 2e-5, mi = 6e-5, mj = 2.5e-5;
    const Vec3 omega = 200.0 * axis.normalized();  // rad/s
    const double d = ri + rj - delta;
    typename Law::History h{};
    // load: slide along a tangent (sticking), no rotation
    const Vec3 t0 = (n0.unitOrthogonal() + 0.7 * n0.cross(n0.unitOrthogonal())).normalized();
    for (int s = 0; s < 40; ++s)
        (void)Law::evaluate(pair_geometry(d * n0, d, ri, rj, mi, mj, 1e-3 * t0, Vec3::Zero(), Vec3::Zero(),
                                          Vec3::Zero()), p, h, 1e-6);
    // the loaded state at rest (dt = 0 leaves the spring unchanged)
    const ContactForce c0 = Law::evaluate(pair_geometry(d * n0, d, ri, rj, mi, mj, Vec3::Zero(), Vec3::Zero(),
                                                        Vec3::Zero(), Vec3::Zero()), p, h, 0.0);
    const double len0 = h.tangential.spring.norm();
    const Vec3 ft0 = c0.f - c0.fn * n0;
    const double angle = 0.5 * k_pi;
    const int steps = static_cast<int>(std::round(angle / (omega.norm() * dt)));
    const double step_dt = angle / (omega.norm() * steps);
    ContactForce c;
    Eigen::Matrix3d R = Eigen::Matrix3d::Identity();
    for (int s = 1; s <= steps; ++s) {
        R = Eigen::AngleAxisd(omega.norm() * step_dt * s, omega.normalized()).toRotationMatrix();
        const Vec3 n = R * n0;
        // x_i - x_j = d n; centre velocities Omega x (x - c), c midway
        const Vec3 vi = omega.cross(0.5 * d * n), vj = omega.cross(-0.5 * d * n);
        c = Law::evaluate(pair_geometry(d * n, d, ri, rj, mi, mj, vi, vj, omega, omega), p, h, step_dt);
    }
    EXPECT_NEAR(h.tangential.spring.norm(), len0, 1e-9 * len0);
    EXPECT_NEAR(c.fn, c0.fn, 1e-9 * c0.fn);
    return (c.f - c.fn * (R * n0) - R * ft0).norm() / ft0.norm();
}

// Rotation about an axis in the tangent plane (the normal turns): the
// projection in rotate_rescale_into_plane follows a rigid rotation to first
// order in Omega dt per step, so the error after a quarter turn is O(Omega dt)
// (measured 1e-3 at Omega dt = 4e-3); checked small and halving with dt.
TYPED_TEST(FrameTest, CoRotatingPairKeepsItsSpring) {
    using Law = TypeParam;
    const auto p = Law::mix(frame_input());
    const Vec3 n0 = Vec3(1, 0.2, -0.3).normalized();
    const Vec3 axis = n0.unitOrthogonal() + 0.3 * n0.cross(n0.unitOrthogonal());  // normal to n0
    const double e1 = quarter_turn_error<Law>(p, n0, axis, 2e-5), e2 = quarter_turn_error<Law>(p, n0, axis, 1e-5);
    EXPECT_LT(e1, 5e-3);
    EXPECT_LT(e2, 0.6 * e1);  // first order in dt
    EXPECT_GT(e2, 0.4 * e1);
}

// A rigid rotation with a component about the contact normal (a rigid twist of
// the pair): projection alone (LAMMPS/LIGGGHTS) leaves the spring fixed in
// space, an O(1) error independent of dt (measured 1.05 for this 45-degree axis
// before the fix); the spring is now also turned by the mean spin about n
// (contact_geometry.hpp rotate_rescale_into_plane), which is first order in dt.
TYPED_TEST(FrameTest, CoRotatingAboutTheNormalKeepsItsSpring) {
    using Law = TypeParam;
    const auto p = Law::mix(frame_input());
    const Vec3 n0 = Vec3(1, 0.2, -0.3).normalized();
    const double e = quarter_turn_error<Law>(p, n0, n0 + n0.unitOrthogonal(), 1e-5);
    EXPECT_LT(e, 5e-3);
}

// Wall = limit of a sphere of radius R and mass M -> infinity. R* and m* of the
// pair differ from the wall's r, m by ~ r/R, so the relative difference of the
// forces along a sliding, spinning, approaching path must fall like r/R
// (Hertz: Fn ~ sqrt(R*), so ~ r/(2R)). R/r is kept <= 1e4 because the
// separation r + R - delta must still resolve delta in double precision
// (ulp(R) / delta ~ 2e-8 at R = 20 m).
template <class Law>
double wall_vs_sphere(const typename Law::Params& p, double ratio, bool torques) {
    const double r = 2e-3, m = 6e-5, big_r = ratio * r, big_m = ratio * ratio * ratio * m, dt = 2e-6;
    const Vec3 nw = Vec3(0.2, -0.1, 1.0).normalized();  // wall normal, towards the particle
    const Vec3 v = Vec3(0.03, -0.02, 0.0) - 0.01 * nw;
    const Vec3 w(10.0, 4.0, -6.0), v_wall(-0.01, 0.02, 0.0);
    double dist = r - 1e-5;  // centre to wall plane
    typename Law::History hw{}, hp{};
    double scale = 0.0, diff = 0.0;
    for (int s = 0; s < 300; ++s) {
        const ContactForce cw = Law::evaluate(wall_geometry(dist, nw, r, m, v, w, v_wall), p, hw, dt);
        const double d = r + big_r - (r - dist);
        const ContactForce cp =
            Law::evaluate(pair_geometry(d * nw, d, r, big_r, m, big_m, v, v_wall, w, Vec3::Zero()), p, hp, dt);
        const Vec3 a = torques ? cw.torque_i : cw.f, b = torques ? cp.torque_i : cp.f;
        scale = std::max(scale, a.norm());
        diff = std::max(diff, (a - b).norm());
        dist += (v - v_wall).dot(nw) * dt;
    }
    return diff / scale;
}

TYPED_TEST(FrameTest, WallContactIsTheLimitOfAHugeSphere) {
    using Law = TypeParam;
    const auto p = Law::mix(frame_input());
    for (bool torques : {false, true}) {
        SCOPED_TRACE(torques ? "torque on i" : "force on i");
        // bound 2 r/R (Hertz measures ~ r/(2R); the linear law only sees m*,
        // ~ (r/R)^3) plus the 1e-8 resolution floor of delta. A lever arm that
        // differs by delta/2 between wall and pair shows up as ~ delta/(2r) =
        // 2.5e-3, far above the bound at R/r = 1e4.
        for (double ratio : {1e2, 1e3, 1e4}) EXPECT_LT(wall_vs_sphere<Law>(p, ratio, torques), 2.0 / ratio + 1e-8) << ratio;
    }
}

}  // namespace
}  // namespace shearlab
