// The viscous part of the EPSD rolling model (Ai et al. 2011, model C;
// contact/rolling.hpp): a sphere rocking on a plane within the elastic range
// of the rolling spring is a damped oscillator of inertia I_r = 7/5 m R^2
// (about the contact point) and stiffness k_r = 2.25 Sn mu_r^2 R^2, with the
// damping ratio eta_r. Its spin decays as exp(-eta_r w_n t), w_n = sqrt(k_r / I_r);
// without the dashpot it rocks on undamped.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "contact/registry.hpp"
#include "core/simulation.hpp"

namespace shearlab {
namespace {

constexpr double k_R = 2e-3, k_rho = 2000.0, k_G = 1e7, k_nu = 0.25, k_mur = 0.1, k_g = 9.81;

struct Rocking {
    double w0 = 0.0;       // rad/s, the spin given
    double late = 0.0;     // max |w_y| over one period from t_late on
    double t_late = 0.0;   // s
    double w_n = 0.0;      // rad/s
};

Rocking rock(double eta_r) {
    Simulation sim;
    const int m = sim.materials.add(Material{"soil", k_G, k_nu, k_rho});
    InteractionProps ip;
    ip.restitution = 0.5;
    ip.friction = 0.5;
    ip.rolling_friction = k_mur;
    ip.rolling_damping = eta_r;
    sim.materials.set_interaction(m, m, ip);
    sim.set_contact_model(make_contact_model(LawSpec{"hertz", "mindlin", "epsd"}));
    sim.gravity = Vec3(0, 0, -k_g);
    Wall floor;
    floor.name = "floor";
    floor.material = m;
    sim.walls.push_back(floor);
    // at the Hertz overlap of its weight, so that it starts at rest normally
    const double mass = k_rho * 4.0 / 3.0 * M_PI * k_R * k_R * k_R;
    const double E = 2.0 * k_G * (1.0 + k_nu);
    const double e_star = 1.0 / (2.0 * (1.0 - k_nu * k_nu) / E);
    const double fn = mass * k_g;
    const double delta = std::pow(3.0 * fn / (4.0 * e_star * std::sqrt(k_R)), 2.0 / 3.0);
    const double sn = 2.0 * e_star * std::sqrt(k_R * delta);  // dFn/d delta = 2 E* a
    const double k_r = 2.25 * sn * k_mur * k_mur * k_R * k_R;  // R* = R on a wall
    Rocking r;
    r.w_n = std::sqrt(k_r / (1.4 * mass * k_R * k_R));
    // rolling without slip at w0: the elastic range of the spring is
    // |theta| < M_max / k_r, i.e. |w| < w_n mu_r R Fn / k_r; w0 is a third of it
    r.w0 = r.w_n * k_mur * k_R * fn / k_r / 3.0;
    sim.particles.add(1, m, k_R, k_rho, Vec3(0, 0, k_R - delta), Vec3(r.w0 * k_R, 0, 0), Vec3(0, r.w0, 0));
    sim.set_time_step_fraction(0.1);
    const double period = 2.0 * M_PI / r.w_n;
    r.t_late = 8.0 * period;
    while (sim.time() < r.t_late + period) {
        sim.step();
        if (sim.time() >= r.t_late) r.late = std::max(r.late, std::abs(sim.particles.omega[0].y()));
    }
    return r;
}

// eta_r = 0.3: over 8 periods the envelope falls by exp(-0.3 x 2 pi x 8) =
// 2.8e-7 (a damping ratio of 0.3 shifts the period by 5 %, inside the
// window of one period). Bound: 10 x that: the Hertz stiffness and the
// tangential spring make the oscillator only nearly linear. Without the
// dashpot the spin keeps more than half its amplitude (the normal and
// tangential dampings barely touch the rocking: the contact point does not
// slip). Measured: 2.2e-7 w0 damped (bound 2.8e-6), 0.97 w0 undamped
// (w_n = 518 rad/s, w0 = 0.23 rad/s).
TEST(EpsdDamping, RestingSphereComesToRestWithTheDashpotAndRocksWithout) {
    const Rocking d = rock(0.3);
    const double bound = 10.0 * std::exp(-0.3 * d.w_n * d.t_late);
    EXPECT_LT(d.late / d.w0, bound) << "late " << d.late << " rad/s of " << d.w0 << ", w_n " << d.w_n;
    const Rocking u = rock(0.0);
    EXPECT_GT(u.late / u.w0, 0.5) << "late " << u.late << " rad/s of " << u.w0;
    std::printf("w_n %.4g rad/s, w0 %.4g rad/s: late/w0 %.3g damped (bound %.3g), %.3g undamped\n", d.w_n, d.w0,
                d.late / d.w0, bound, u.late / u.w0);
}

}  // namespace
}  // namespace shearlab
