// Spheres on a plane under gravity, energy conservation, rolling resistance.
//
// All cases use the project's soil particle (METHOD.md calibrated model:
// G = 1.488e7 Pa, nu = 0.25, rho = 1800 kg/m^3), R = 2 mm, on a steel plane
// z = 0, g = 9.81 m/s^2, and the study's fixed step dt = 5e-6 s (0.067 of
// the Rayleigh step), so these checks hold at the step the shear study uses.
//
//  static overlap   delta = (3 m g / (4 E* sqrt(R)))^(2/3)        (Hertz)
//  spinning sphere  omega0 about y, no translation, friction mu: sliding
//                   gives dv/dt = mu g, domega/dt = -5/2 mu g / R until the
//                   contact point stops slipping at t = 2 omega0 R / (7 mu g),
//                   v = 2/7 omega0 R (Chung & Ooi tests 7/8 study the same
//                   coupling of spin and friction in impacts)
//  rolling, constant torque  M = -mu_r Fn R w/|w| with Fn = m g; no slip
//                   (v = R w, friction F): m dv/dt = F, I dw/dt = -R F - mu_r m g R
//                   => dv/dt (m + I/R^2) = -mu_r m g  => dv/dt = -5/7 mu_r g,
//                   stopping after t = v0/(5/7 mu_r g) at s = v0^2/(2 5/7 mu_r g)
//  rolling, epsd    the spring torque saturates at mu_r R* Fn, after which the
//                   same deceleration holds
//  energy           e = 1, mu = 0: kinetic + gravity potential + Hertz elastic
//                   energy (8/15 E* sqrt(R*) delta^(5/2) per contact) is constant
// (The engine's lever arm is R - delta or R - delta/2; delta/R ~ 2e-4 here,
// far below every tolerance.)
#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

#include "contact/contact_geometry.hpp"
#include "study/verify/verify.hpp"
#include "study/verify/verify_util.hpp"

namespace shearlab {

using namespace verify_detail;

namespace {

constexpr double k_r = 0.002;    // m
constexpr double k_dt = 5e-6;    // s, the study's step

// A soil sphere resting on a steel plane, settled from first touch with e =
// 0.3 for `settle` seconds (the normal oscillation, period ~1 ms, decays by
// ~e per half period).
Simulation sphere_on_plane(const InteractionProps& ip, const std::string& rolling, double settle) {
    Simulation sim;
    const int ms = material_index(sim, benchmark_material("soil"));
    const int mw = material_index(sim, benchmark_material("steel"));
    sim.materials.set_interaction(ms, ms, ip);
    sim.materials.set_interaction(ms, mw, ip);
    LawSpec law;
    law.rolling = rolling;
    sim.set_contact_model(make_contact_model(law));
    sim.contact_model().record_contacts(true);  // the rolling torque is read from the wall contact
    sim.walls.push_back(make_plane("plane", mw, Vec3::Zero(), Vec3::UnitZ()));
    sim.particles.add(1, ms, k_r, benchmark_material("soil").density, Vec3(0, 0, k_r));
    sim.gravity = Vec3(0, 0, -k_g);
    sim.set_time_step(k_dt);
    sim.initialize();
    sim.run(static_cast<std::uint64_t>(settle / k_dt));
    return sim;
}

double soil_steel_e_star() { return e_star(benchmark_material("soil"), benchmark_material("steel")); }
double soil_mass() { return sphere_mass(benchmark_material("soil"), k_r); }

// First time after t0 at which f(t) crosses zero upwards, linearly interpolated.
struct Crossing {
    double prev_t = 0.0, prev_f = 0.0;
    double at = -1.0;
    void sample(double t, double f) {
        if (at < 0.0 && prev_t > 0.0 && prev_f < 0.0 && f >= 0.0) at = prev_t + (t - prev_t) * (-prev_f) / (f - prev_f);
        prev_t = t;
        prev_f = f;
    }
};

// Least-squares slope of y(t).
double slope(const std::vector<double>& t, const std::vector<double>& y) {
    const double n = static_cast<double>(t.size());
    double st = 0, sy = 0, stt = 0, sty = 0;
    for (std::size_t k = 0; k < t.size(); ++k) {
        st += t[k];
        sy += y[k];
        stt += t[k] * t[k];
        sty += t[k] * y[k];
    }
    return (n * sty - st * sy) / (n * stt - st * st);
}

}  // namespace

std::vector<VerifyRow> case_static_overlap() {
    // Settled for 40 ms (~40 damped periods): the residual oscillation is
    // < 1e-8 of delta. The fixed point of velocity Verlet is the exact
    // equilibrium F(delta) = m g, so 0.1 % only allows for round-off and the
    // lever/contact-point geometry, and would catch a wrong E* (mixing) or a
    // wrong exponent immediately.
    Simulation sim = sphere_on_plane(interaction(0.3, 0.5), "none", 0.04);
    const double delta = k_r - sim.particles.x[0].z();
    const double ref = hertz_static_overlap(soil_mass() * k_g, soil_steel_e_star(), k_r);
    return {make_row("static sphere on plane soil/steel", "Hertz static overlap", delta, ref, "m", 1e-3),
            make_row("static sphere on plane soil/steel", "normal force on the plane (weight m g)",
                     -sim.walls[0].force.z(), soil_mass() * k_g, "N", 1e-3)};
}

std::vector<VerifyRow> case_spinning_sphere() {
    const double mu = 0.3, omega0 = 50.0;  // omega0 R = 0.1 m/s
    Simulation sim = sphere_on_plane(interaction(0.3, mu), "none", 0.02);
    Particles& p = sim.particles;
    p.v[0] = Vec3::Zero();
    p.omega[0] = Vec3(0, omega0, 0);
    const double t0 = sim.time();
    const double t_roll = 2.0 * omega0 * k_r / (7.0 * mu * k_g);
    const double v_roll = 2.0 / 7.0 * omega0 * k_r;
    Crossing cross;
    std::vector<double> ts, vs;
    while (sim.time() - t0 < 2.0 * t_roll) {
        sim.step();
        const double t = sim.time() - t0;
        const double lever = p.x[0].z();
        cross.sample(t, p.v[0].x() - lever * p.omega[0].y());  // slip velocity, < 0 while sliding
        if (t > 0.1 * t_roll && t < 0.8 * t_roll) {
            ts.push_back(t);
            vs.push_back(p.v[0].x());
        }
    }
    const std::string name = "spinning sphere on plane soil/steel mu=0.3";
    // Tolerances 1 %: during sliding the friction is exactly mu Fn (Coulomb
    // cap) so the acceleration is exact to round-off. The final velocity
    // follows from angular momentum about the contact point whatever the
    // friction law (observed error < 0.05 %). The time to rolling is ~0.5 %
    // late: with e = 0.3 the tangential damping c_t v_t exceeds mu Fn during
    // sliding, so the Coulomb truncation xi = -(Ft + c_t v_t)/k_t (LAMMPS
    // style) stores a spring of the opposite sign and the force leaves the cap
    // while the contact still slips at ~1 % of the initial slip speed.
    return {make_row(name, "acceleration while sliding (mu g)", slope(ts, vs), mu * k_g, "m/s^2", 0.01),
            make_row(name, "time to rolling 2 w0 R/(7 mu g)", cross.at, t_roll, "s", 0.01),
            make_row(name, "rolling velocity 2/7 w0 R", p.v[0].x(), v_roll, "m/s", 0.01),
            make_row(name, "rolling spin (v = R w)", p.omega[0].y() * k_r, v_roll, "m/s", 0.01)};
}

std::vector<VerifyRow> case_turning_plane() {
    // The settled sphere sits 20 mm from the axis of a plane that starts to
    // turn about its own normal at omega: the plane's surface under the
    // sphere moves at v_b = omega x0 along +y, the sphere slides, friction
    // mu m g accelerates it (mu g) and spins it (5 mu g / (2 R)) until the
    // slip ends at t_s = 2 v_b / (7 mu g) with v = 2/7 v_b (angular momentum
    // about the contact point). The plane does the work mu m g v_b t while
    // the sphere slides, which the energy bound counts as input.
    const double mu = 0.3, omega = 10.0, x0 = 0.02;
    Simulation sim = sphere_on_plane(interaction(0.3, mu), "none", 0.02);
    Wall& plane = sim.walls[0];
    plane.origin = Vec3(-x0, 0, 0);  // in its own plane: the same surface
    plane.reach = 0.1;
    plane.angular_velocity = Vec3(0, 0, omega);
    Particles& p = sim.particles;
    const double vb = omega * x0;
    const double t_s = 2.0 * vb / (7.0 * mu * k_g);
    const double t0 = sim.time(), w0 = sim.input_work();
    Crossing cross;
    std::vector<double> ts, vs;
    double work = -1.0;  // the plane's work on the sphere over the first 0.8 t_s
    while (sim.time() - t0 < 2.0 * t_s) {
        sim.step();
        const double t = sim.time() - t0;
        const double lever = p.x[0].z();
        // the slip of the contact point against the plane's surface, < 0 while sliding
        cross.sample(t, p.v[0].y() + lever * p.omega[0].x() - vb);
        if (t > 0.1 * t_s && t < 0.8 * t_s) {
            ts.push_back(t);
            vs.push_back(p.v[0].y());
        }
        if (work < 0.0 && t >= 0.8 * t_s) work = (sim.input_work() - w0) * (0.8 * t_s / t);
    }
    const double m = soil_mass();
    const std::string name = "sphere on a turning plane soil/steel mu=0.3";
    // Tolerances 1 %, as for the spinning sphere: the friction is the Coulomb
    // cap while sliding, the final velocity is exact by angular momentum, the
    // end of the slip is late by ~0.5 % (the tangential damping, see there).
    // The surface velocity under the sphere turns by y / x0 as the sphere
    // moves along y (0.027 rad by the end of the slip), so the force along
    // y falls short by up to 4e-4 of mu m g (1e-4 in the fitted slope). After
    // the slip the sphere rolls on the turning plane in a circle at 2/7 of
    // its rate, at the speed it had: the speed is compared.
    return {make_row(name, "acceleration while sliding (mu g)", slope(ts, vs), mu * k_g, "m/s^2", 0.01),
            make_row(name, "end of the slip 2 v_b/(7 mu g)", cross.at, t_s, "s", 0.01),
            make_row(name, "rolling speed 2/7 v_b", Vec3(p.v[0].x(), p.v[0].y(), 0.0).norm(), 2.0 / 7.0 * vb, "m/s",
                     0.01),
            make_row(name, "work of the plane while sliding mu m g v_b t", work, mu * m * k_g * vb * 0.8 * t_s, "J",
                     0.01)};
}

namespace {

struct RollingRun {
    double decel = 0.0, t_stop = -1.0, distance = 0.0, max_torque_ratio = 0.0;
};

RollingRun roll_to_stop(const std::string& model, double mu_r, double v0) {
    Simulation sim = sphere_on_plane(interaction(0.3, 0.5, mu_r), model, 0.02);
    Particles& p = sim.particles;
    const double lever = p.x[0].z();
    p.v[0] = Vec3(v0, 0, 0);
    p.omega[0] = Vec3(0, v0 / lever, 0);
    const double a_ref = 5.0 / 7.0 * mu_r * k_g;
    const double t_pred = v0 / a_ref;
    const double t0 = sim.time(), x0 = p.x[0].x();
    RollingRun r;
    std::vector<double> ts, vs;
    while (sim.time() - t0 < 1.3 * t_pred) {
        sim.step();
        const double t = sim.time() - t0;
        const double v = p.v[0].x();
        if (t > 0.1 * t_pred && t < 0.7 * t_pred) {
            ts.push_back(t);
            vs.push_back(v);
        }
        if (r.t_stop < 0.0 && v <= 0.0) {
            r.t_stop = t;
            r.distance = p.x[0].x() - x0;
        }
        // Rolling torque = total torque minus the friction torque -L n x Ft,
        // with the engine's own lever arm L (contact/contact_geometry.hpp).
        sim.contact_model().for_each_contact(sim.pair_list(), [&](const ContactRecord& c) {
            if (c.j >= 0) return;
            const Vec3 n = Vec3::UnitZ();
            const double fn = c.force_on_i.dot(n);
            const Vec3 ft = c.force_on_i - fn * n;
            const double lever_i =
                wall_geometry(p.x[0].z(), n, k_r, p.mass[0], p.v[0], p.omega[0], Vec3::Zero()).lever_i;
            const Vec3 m_roll = p.torque[0] + lever_i * n.cross(ft);
            if (fn > 0.0) r.max_torque_ratio = std::max(r.max_torque_ratio, m_roll.norm() / (mu_r * k_r * fn));
        });
    }
    r.decel = -slope(ts, vs);
    return r;
}

}  // namespace

std::vector<VerifyRow> case_rolling_constant_torque() {
    const double mu_r = 0.1, v0 = 0.05;
    const RollingRun r = roll_to_stop("constant_torque", mu_r, v0);
    const double a = 5.0 / 7.0 * mu_r * k_g;
    const std::string name = "rolling resistance constant_torque mu_r=0.1";
    // Tolerances 1 %: the torque is constant (Fn = m g, settled) so the
    // deceleration is exact up to the lever R - delta (2e-4) and the ringing
    // of the tangential spring after the start; stop time and distance are
    // resolved to one step (5e-6 s of 7e-2 s).
    return {make_row(name, "deceleration 5/7 mu_r g", r.decel, a, "m/s^2", 0.01),
            make_row(name, "stopping time v0/(5/7 mu_r g)", r.t_stop, v0 / a, "s", 0.01),
            make_row(name, "stopping distance v0^2/(2 5/7 mu_r g)", r.distance, v0 * v0 / (2.0 * a), "m", 0.01)};
}

std::vector<VerifyRow> case_rolling_epsd() {
    const double mu_r = 0.1, v0 = 0.05;
    const RollingRun r = roll_to_stop("epsd", mu_r, v0);
    const double a = 5.0 / 7.0 * mu_r * k_g;
    const std::string name = "rolling resistance epsd mu_r=0.1";
    // The spring saturates within a few steps (k_r = 2.25 Sn mu_r^2 R^2), so
    // the deceleration and stop follow the constant-torque result (1 %, as
    // there, plus the elastic rotation M_max/k_r ~ 6e-4 rad, 1e-6 m of travel).
    // The cap is an exact rescaling, so the largest torque equals
    // mu_r R* Fn to round-off (1e-6 allows for the subtraction of the
    // friction torque).
    return {make_row(name, "deceleration 5/7 mu_r g", r.decel, a, "m/s^2", 0.01),
            make_row(name, "stopping distance v0^2/(2 5/7 mu_r g)", r.distance, v0 * v0 / (2.0 * a), "m", 0.01),
            make_row(name, "max |M_r| / (mu_r R* Fn) (bound, reached)", r.max_torque_ratio, 1.0, "-", 1e-6)};
}

std::vector<VerifyRow> case_energy_conservation() {
    // Five soil spheres in a closed 20 mm steel box, e = 1, mu = 0, gravity.
    Simulation sim;
    const Material soil = benchmark_material("soil"), steel = benchmark_material("steel");
    const int ms = material_index(sim, soil), mw = material_index(sim, steel);
    sim.materials.set_interaction(ms, ms, interaction(1.0, 0.0));
    sim.materials.set_interaction(ms, mw, interaction(1.0, 0.0));
    sim.set_contact_model(make_contact_model(LawSpec{}));
    const double L = 0.02;
    sim.walls.push_back(make_plane("floor", mw, Vec3(0, 0, 0), Vec3(0, 0, 1)));
    sim.walls.push_back(make_plane("lid", mw, Vec3(0, 0, L), Vec3(0, 0, -1)));
    sim.walls.push_back(make_plane("x-", mw, Vec3(-0.5 * L, 0, 0), Vec3(1, 0, 0)));
    sim.walls.push_back(make_plane("x+", mw, Vec3(0.5 * L, 0, 0), Vec3(-1, 0, 0)));
    sim.walls.push_back(make_plane("y-", mw, Vec3(0, -0.5 * L, 0), Vec3(0, 1, 0)));
    sim.walls.push_back(make_plane("y+", mw, Vec3(0, 0.5 * L, 0), Vec3(0, -1, 0)));
    const Vec3 x0[] = {{-0.005, -0.004, 0.004}, {0.004, 0.003, 0.006}, {0.0, 0.0, 0.012},
                       {-0.004, 0.005, 0.016}, {0.005, -0.005, 0.010}};
    const Vec3 v0[] = {{0.3, 0.1, 0.0}, {-0.2, 0.25, -0.1}, {0.05, -0.3, 0.2}, {0.2, -0.1, -0.3}, {-0.25, 0.2, 0.1}};
    const double radii[] = {0.002, 0.0025, 0.0015, 0.002, 0.0018};  // mixed sizes: R* differs per pair
    for (int i = 0; i < 5; ++i) sim.particles.add(i + 1, ms, radii[i], soil.density, x0[i], v0[i]);
    sim.gravity = Vec3(0, 0, -k_g);
    sim.set_time_step(k_dt);
    sim.initialize();

    const double es_pp = e_star(soil, soil), es_pw = e_star(soil, steel);
    const Particles& p = sim.particles;
    auto energy = [&] {
        double e = p.kinetic_energy();
        for (std::size_t i = 0; i < p.size(); ++i) {
            e += p.mass[i] * k_g * p.x[i].z();  // potential, zero at the floor
            for (std::size_t j = i + 1; j < p.size(); ++j) {
                const double d = p.radius[i] + p.radius[j] - (p.x[i] - p.x[j]).norm();
                const double rs = p.radius[i] * p.radius[j] / (p.radius[i] + p.radius[j]);
                if (d > 0.0) e += 8.0 / 15.0 * es_pp * std::sqrt(rs) * std::pow(d, 2.5);
            }
            for (const Wall& w : sim.walls) {
                double dist = 0.0;
                Vec3 n;
                if (w.closest(p.x[i], p.radius[i], dist, n))
                    e += 8.0 / 15.0 * es_pw * std::sqrt(p.radius[i]) * std::pow(p.radius[i] - dist, 2.5);
            }
        }
        return e;
    };
    const double e0 = energy();
    double worst = e0;
    std::size_t pair_steps = 0, wall_steps = 0;
    const auto n_steps = static_cast<std::uint64_t>(0.2 / k_dt);
    for (std::uint64_t k = 0; k < n_steps; ++k) {
        sim.step();
        const double e = energy();
        if (std::abs(e - e0) > std::abs(worst - e0)) worst = e;
        if (sim.contact_model().pair_contacts() > 0) ++pair_steps;
        if (sim.contact_model().wall_contacts() > 0) ++wall_steps;
    }
    const std::string name = "energy conservation 5 spheres in a box e=1 mu=0";
    // Velocity Verlet is symplectic: the energy error oscillates during
    // contacts (O((dt/t_c)^2), t_c ~ 0.2 ms here, ~40 steps) and does not
    // drift. Tolerances: 0.5 % at any instant, 0.1 % at the end (a damping
    // or integration leak of that size per bounce would exceed it after the
    // ~50 wall and pair impacts of the run).
    // The last two rows make sure the run exercised both kinds of contact.
    return {make_row(name, "total energy, worst instant over 0.2 s", worst, e0, "J", 5e-3),
            make_row(name, "total energy at the end (0.2 s)", energy(), e0, "J", 1e-3),
            make_row(name, "sphere-sphere contacts occurred (1 = yes)", pair_steps > 0 ? 1.0 : 0.0, 1.0, "-", 0.0),
            make_row(name, "sphere-wall contacts occurred (1 = yes)", wall_steps > 0 ? 1.0 : 0.0, 1.0, "-", 0.0)};
}

}  // namespace shearlab
