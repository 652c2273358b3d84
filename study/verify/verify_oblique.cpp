// Oblique impact of a sphere on a rigid plane at a constant speed and incident
// angles 0-85 degrees (Chung & Ooi 2011 test 4: alumina and aluminium alloy,
// R = 2.5 mm, V = 3.9 m/s, mu = 0.092), here with e = 1 so that the sliding
// regime has an exact closed form.
//
// Regimes (Maw, Barber & Fawcett 1976; Thornton, Cummins & Cleary 2013):
//  * gross sliding, tan(theta) >= 7/2 mu (1 + e): the friction is mu Fn for the
//    whole contact, so the tangential impulse is mu (1+e) m v_n and
//        v_t' = v_t - mu (1 + e) v_n,    omega' = 5/2 mu (1 + e) v_n / R;
//  * sticking / micro-slip, smaller angles: the contact point sticks on the
//    Mindlin no-slip spring St = 8 G* sqrt(R* delta) and oscillates
//    tangentially (frequency ratio to the normal one sqrt(7/2 St/Sn)), so
//    v_t' departs from the rigid-body 5/7 v_t and can even reverse. There is no
//    closed form; the reference is the same contact law integrated in reduced
//    coordinates (oblique_reference below: normal overlap delta, centre
//    tangential velocity v_t, spin omega, tangential spring xi) with RK4 at
//    t_c/20000 (lever arm R - delta/2, the engine's mid-lens contact point),
//    which the 3-D engine (positions, quaternions, neighbour list,
//    contact history, velocity Verlet) must reproduce.
// Sign convention: the sphere moves along +x and falls on the plane z = 0; the
// spin is about +y (rolling without slip means v_t = R omega).
#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include "study/verify/verify.hpp"
#include "study/verify/verify_util.hpp"

namespace shearlab {

using namespace verify_detail;

namespace {

constexpr double k_mu = 0.092;       // Chung & Ooi test 4
constexpr double k_speed = 3.9;      // m/s
constexpr double k_radius = 0.0025;  // m
constexpr double k_steps = 100.0;    // engine steps per contact

struct Reduced {
    double d = 0.0;   // overlap, m
    double dv = 0.0;  // d(overlap)/dt, m/s
    double vt = 0.0;  // centre tangential velocity, m/s
    double w = 0.0;   // spin about y, rad/s
    double xi = 0.0;  // tangential spring, m
};

}  // namespace

ObliqueRebound oblique_reference(const Material& sphere, const Material& wall, double radius, double speed,
                                 double angle_deg, double mu) {
    const double th = angle_deg * k_pi / 180.0;
    const double vn = speed * std::cos(th);
    const double m = sphere_mass(sphere, radius);
    const double inertia = 0.4 * m * radius * radius;
    const double es = e_star(sphere, wall), gs = g_star(sphere, wall);
    const double kn = 4.0 / 3.0 * es * std::sqrt(radius);
    const double h = hertz_impact_theory(es, radius, m, vn).contact_time / 20000.0;

    auto forces = [&](const Reduced& s, double& fn, double& st) {
        const double d = std::max(s.d, 0.0);
        fn = kn * d * std::sqrt(d);
        st = 8.0 * gs * std::sqrt(radius * d);
    };
    auto deriv = [&](const Reduced& s) {
        double fn = 0.0, st = 0.0;
        forces(s, fn, st);
        const double ft = std::clamp(-st * s.xi, -mu * fn, mu * fn);  // Coulomb cap on the spring force
        const double lever = radius - 0.5 * std::max(s.d, 0.0);       // mid-lens, as the engine
        Reduced r;
        r.d = s.dv;
        r.dv = -fn / m;
        r.vt = ft / m;
        r.w = -lever * ft / inertia;
        r.xi = s.vt - lever * s.w;  // slip velocity of the contact point
        return r;
    };
    auto axpy = [](const Reduced& a, double c, const Reduced& b) {
        return Reduced{a.d + c * b.d, a.dv + c * b.dv, a.vt + c * b.vt, a.w + c * b.w, a.xi + c * b.xi};
    };
    Reduced s;
    s.dv = vn;
    s.vt = speed * std::sin(th);
    for (long k = 0; k < 10'000'000; ++k) {
        const Reduced k1 = deriv(s);
        const Reduced k2 = deriv(axpy(s, 0.5 * h, k1));
        const Reduced k3 = deriv(axpy(s, 0.5 * h, k2));
        const Reduced k4 = deriv(axpy(s, h, k3));
        s = axpy(s, h / 6.0, Reduced{k1.d + 2 * k2.d + 2 * k3.d + k4.d, k1.dv + 2 * k2.dv + 2 * k3.dv + k4.dv,
                                     k1.vt + 2 * k2.vt + 2 * k3.vt + k4.vt, k1.w + 2 * k2.w + 2 * k3.w + k4.w,
                                     k1.xi + 2 * k2.xi + 2 * k3.xi + k4.xi});
        if (s.d <= 0.0) break;
        // Truncate the spring onto the Coulomb limit when it slides, as the
        // engine's law does (the spring stores no more than mu Fn / St).
        double fn = 0.0, st = 0.0;
        forces(s, fn, st);
        if (st * std::abs(s.xi) > mu * fn) s.xi = std::copysign(mu * fn / st, s.xi);
    }
    return {s.vt, s.w, -s.dv};
}

namespace {

ObliqueRebound engine_oblique(const Material& sphere, const Material& wall, double angle_deg, double e = 1.0) {
    const double th = angle_deg * k_pi / 180.0;
    const double vn = k_speed * std::cos(th), vt = k_speed * std::sin(th);
    const double m = sphere_mass(sphere, k_radius);
    const double dt = hertz_impact_theory(e_star(sphere, wall), k_radius, m, vn).contact_time / k_steps;
    Simulation sim;
    const int ms = material_index(sim, sphere), mw = material_index(sim, wall);
    const InteractionProps ip = interaction(e, k_mu);
    sim.materials.set_interaction(ms, ms, ip);
    sim.materials.set_interaction(ms, mw, ip);
    sim.set_contact_model(make_contact_model(LawSpec{}));
    sim.walls.push_back(make_plane("plane", mw, Vec3::Zero(), Vec3::UnitZ()));
    const double gap = 3.0 * vn * dt;
    sim.particles.add(1, ms, k_radius, sphere.density, Vec3(0, 0, k_radius + gap), Vec3(vt, 0, -vn));
    sim.set_time_step(dt);
    sim.initialize();
    const Particles& p = sim.particles;
    bool touched = false;
    for (long k = 0; k < static_cast<long>(20 * k_steps); ++k) {
        sim.step();
        const bool in = p.x[0].z() < k_radius;
        if (in) touched = true;
        if (touched && !in) break;
    }
    return {p.v[0].x(), p.omega[0].y(), p.v[0].z()};
}

}  // namespace

ObliqueRebound oblique_engine_rebound(const std::string& material, double angle_deg, double e) {
    const Material s = benchmark_material(material);
    return engine_oblique(s, stiffer(s, 1000.0, "rigid_" + material), angle_deg, e);
}

std::vector<VerifyRow> case_oblique_impact(const std::string& material) {
    const Material s = benchmark_material(material);
    const Material w = stiffer(s, 1000.0, "rigid_" + material);
    const std::string name = "test4 oblique sphere-wall " + material;
    const double e = 1.0;
    const double tan_slide = 3.5 * k_mu * (1.0 + e);  // rigid-body onset of gross sliding
    std::vector<VerifyRow> rows;
    for (double a : {0.0, 2.0, 5.0, 10.0, 20.0, 30.0, 40.0, 50.0, 60.0, 70.0, 80.0, 85.0}) {
        const double th = a * k_pi / 180.0;
        const double vn = k_speed * std::cos(th), vt = k_speed * std::sin(th);
        const ObliqueRebound got = engine_oblique(s, w, a);
        char tv[80], tw[80];
        // Well inside the sliding regime (tan theta >= 1.25 x the rigid-body
        // onset) the closed form applies. Tolerance 1 %: the engine's lever arm
        // is R - delta/2 (mid-lens, as LAMMPS) where the closed form assumes R
        // (delta_max/R <= 0.7 % here, so omega' is up to ~0.35 % low), plus the
        // O(dt^2) error (< 0.1 % at 100 steps per contact).
        if (std::tan(th) >= 1.25 * tan_slide) {
            const double vt_ref = vt - k_mu * (1.0 + e) * vn;
            const double w_ref = 2.5 * k_mu * (1.0 + e) * vn / k_radius;
            std::snprintf(tv, sizeof tv, "v_t' at %g deg, sliding (Coulomb impulse)", a);
            std::snprintf(tw, sizeof tw, "omega' at %g deg, sliding (Coulomb impulse)", a);
            rows.push_back(make_row(name, tv, got.v_t, vt_ref, "m/s", 0.01));
            rows.push_back(make_row(name, tw, got.omega, w_ref, "rad/s", 0.01));
        } else {
            // Sticking / micro-slip: the RK4 reduced-coordinate reference. The
            // errors are taken relative to the incident tangential speed v_t
            // (and v_t/R for the spin), because v_t' passes through zero in this
            // regime. Tolerance 2 %: the stick-slip switches are resolved to one
            // step (1 % of t_c) by the engine, the reference to 0.005 %; both
            // put the contact point mid-lens (lever R - delta/2; putting it on
            // the plane, R - delta, moves the spin by up to 0.8 % of v_t/R).
            // Observed agreement < 0.05 %. The rows are sensitive to the
            // stiffness: a 20 % error in St = 8 G* sqrt(R* delta) moves v_t' by
            // 1.3-3.8 % of v_t and omega' by 3-9 % of v_t/R (5-20 deg), so 2 %
            // still catches a wrong Mindlin stiffness or G* mixing.
            const ObliqueRebound ref = oblique_reference(s, w, k_radius, k_speed, a, k_mu);
            const double scale_v = a > 0.0 ? vt : k_speed;
            std::snprintf(tv, sizeof tv, "v_t' at %g deg, stick (scale: v_t)", a);
            std::snprintf(tw, sizeof tw, "omega' at %g deg, stick (scale: v_t/R)", a);
            rows.push_back(make_row(name, tv, got.v_t, ref.v_t, "m/s", 0.02, scale_v));
            rows.push_back(make_row(name, tw, got.omega, ref.omega, "rad/s", 0.02, scale_v / k_radius));
        }
    }
    return rows;
}

}  // namespace shearlab
