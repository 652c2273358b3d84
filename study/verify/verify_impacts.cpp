// Normal impacts (Chung & Ooi 2011 tests 1-3 and different sizes/materials)
// and the step-convergence study of the Hertz quantities.
//
// Set-up: sphere a moves along +x towards sphere b (or a plane wall with normal
// -x), starting 3 steps before touching, no gravity, no friction. The step is
// dt = t_c / N with t_c the Hertz contact time and N the steps per contact.
// Measurement: the overlap and the force on a are sampled after every step;
// the contact start and end are the linearly interpolated zero crossings of
// the overlap, and the peaks are the vertex of the parabola through the three
// samples around the largest one, so the sampling error (O(dt^2) and O(dt^3))
// stays below the integration error we want to see.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <stdexcept>
#include <string>
#include <vector>

#include "study/verify/verify.hpp"
#include "study/verify/verify_util.hpp"

namespace shearlab {

using namespace verify_detail;

namespace {

// Steps per contact for the verification table: velocity Verlet's error in
// the Hertz quantities falls as dt^2 (case_step_convergence shows it); with
// 100 steps per contact it is below 0.05 %, twenty times under the 1 % limit.
constexpr double k_steps_per_contact = 100.0;

// Hertz quantities: the issue asks for <= 1 %; the observed error at 100
// steps per contact is < 0.05 %, so 1 % is a real, not a loose, bound.
constexpr double k_tol_hertz = 0.01;

// Peak of the parabola through (k-1, k, k+1), equally spaced samples.
double parabola_peak(double ym, double y0, double yp) {
    const double den = ym - 2.0 * y0 + yp;
    if (den >= 0.0) return y0;  // not a strict maximum: keep the sample
    const double p = 0.5 * (ym - yp) / den;
    return y0 - 0.25 * (ym - yp) * p;
}

}  // namespace

HertzImpact theory_for(const ImpactSpec& s) {
    const bool wall = s.r_b <= 0.0;
    const double ma = sphere_mass(s.a, s.r_a);
    const double r_star = wall ? s.r_a : s.r_a * s.r_b / (s.r_a + s.r_b);
    const double m_star = wall ? ma : ma * sphere_mass(s.b, s.r_b) / (ma + sphere_mass(s.b, s.r_b));
    return hertz_impact_theory(e_star(s.a, s.b), r_star, m_star, s.v_a - s.v_b);
}

ImpactMeasurement measure_normal_impact(const ImpactSpec& s) {
    const double v_rel = s.v_a - s.v_b;
    if (!(v_rel > 0.0)) throw std::invalid_argument("measure_normal_impact: spheres must approach (v_a > v_b)");
    const bool wall = s.r_b <= 0.0;
    const HertzImpact th = theory_for(s);
    const double dt = th.contact_time / s.steps_per_contact;
    const double gap = 3.0 * dt * v_rel;

    Simulation sim;
    const int ma = material_index(sim, s.a);
    const int mb = material_index(sim, s.b);
    const InteractionProps ip = interaction(s.restitution, 0.0);
    sim.materials.set_interaction(ma, ma, ip);
    sim.materials.set_interaction(ma, mb, ip);
    sim.materials.set_interaction(mb, mb, ip);
    sim.set_contact_model(make_contact_model(LawSpec{}));
    sim.particles.add(1, ma, s.r_a, s.a.density, Vec3(-s.r_a - 0.5 * gap, 0, 0), Vec3(s.v_a, 0, 0));
    if (wall)
        sim.walls.push_back(make_plane("wall", mb, Vec3(0.5 * gap, 0, 0), Vec3(-1, 0, 0)));
    else
        sim.particles.add(2, mb, s.r_b, s.b.density, Vec3(s.r_b + 0.5 * gap, 0, 0), Vec3(s.v_b, 0, 0));
    sim.set_time_step(dt);
    sim.initialize();

    const Particles& p = sim.particles;
    auto overlap = [&] {
        return wall ? s.r_a - (0.5 * gap - p.x[0].x()) : s.r_a + s.r_b - (p.x[1] - p.x[0]).norm();
    };
    std::vector<double> delta{overlap()}, force{p.f[0].norm()};
    const auto max_steps = static_cast<std::size_t>(10.0 * s.steps_per_contact) + 100;
    bool touched = false;
    for (std::size_t k = 0; k < max_steps; ++k) {
        sim.step();
        delta.push_back(overlap());
        force.push_back(delta.back() > 0.0 ? p.f[0].norm() : 0.0);
        if (delta.back() > 0.0) touched = true;
        if (touched && delta.back() <= 0.0) break;
    }
    const std::size_t n = delta.size();
    if (!touched || delta[n - 1] > 0.0) throw std::runtime_error("measure_normal_impact: the contact did not end");

    ImpactMeasurement m;
    m.dt = dt;
    m.rayleigh_fraction = sim.time_step_report().fraction;
    std::size_t k0 = 0;
    while (delta[k0] <= 0.0) ++k0;  // first sample in contact
    const std::size_t k1 = n - 2;   // last sample in contact
    const double t_start = (static_cast<double>(k0) - delta[k0] / (delta[k0] - delta[k0 - 1])) * dt;
    const double t_end = (static_cast<double>(k1) + delta[k1] / (delta[k1] - delta[k1 + 1])) * dt;
    m.contact_time = t_end - t_start;
    const auto kd = static_cast<std::size_t>(std::max_element(delta.begin(), delta.end()) - delta.begin());
    const auto kf = static_cast<std::size_t>(std::max_element(force.begin(), force.end()) - force.begin());
    m.max_overlap = parabola_peak(delta[kd - 1], delta[kd], delta[kd + 1]);
    m.max_force = parabola_peak(force[kf - 1], force[kf], force[kf + 1]);
    m.v_after_i = p.v[0].x();
    m.v_after_j = wall ? 0.0 : p.v[1].x();
    m.rebound_ratio = -(m.v_after_i - m.v_after_j) / v_rel;
    return m;
}

std::vector<ConvergencePoint> hertz_convergence(const ImpactSpec& s, const std::vector<double>& steps_per_contact) {
    const HertzImpact th = theory_for(s);
    std::vector<ConvergencePoint> out;
    for (double n : steps_per_contact) {
        ImpactSpec si = s;
        si.steps_per_contact = n;
        const ImpactMeasurement m = measure_normal_impact(si);
        ConvergencePoint c;
        c.steps_per_contact = n;
        c.dt = m.dt;
        c.rayleigh_fraction = m.rayleigh_fraction;
        c.err_contact_time = std::abs(m.contact_time - th.contact_time) / th.contact_time;
        c.err_max_overlap = std::abs(m.max_overlap - th.max_overlap) / th.max_overlap;
        c.err_max_force = std::abs(m.max_force - th.max_force) / th.max_force;
        c.measured = m;
        out.push_back(c);
    }
    return out;
}

namespace {

void hertz_rows(std::vector<VerifyRow>& rows, const std::string& name, const ImpactSpec& s) {
    const HertzImpact th = theory_for(s);
    const ImpactMeasurement m = measure_normal_impact(s);
    rows.push_back(make_row(name, "contact duration", m.contact_time, th.contact_time, "s", k_tol_hertz));
    rows.push_back(make_row(name, "maximum overlap", m.max_overlap, th.max_overlap, "m", k_tol_hertz));
    rows.push_back(make_row(name, "maximum normal force", m.max_force, th.max_force, "N", k_tol_hertz));
    // e = 1 and no friction: the rebound is exactly elastic. Velocity Verlet is
    // symplectic, so the energy error after the contact is O(dt^2) and the
    // ratio at 100 steps/contact is 1 within ~1e-5; 0.1 % is generous yet
    // would catch any damping leak (e.g. e = 0.999 gives 0.1 %).
    rows.push_back(make_row(name, "rebound velocity ratio (e = 1)", m.rebound_ratio, 1.0, "-", 1e-3));
}

ImpactSpec two_spheres(const Material& a, double ra, const Material& b, double rb, double v_rel) {
    ImpactSpec s;
    s.a = a;
    s.r_a = ra;
    s.v_a = 0.5 * v_rel;
    s.b = b;
    s.r_b = rb;
    s.v_b = -0.5 * v_rel;
    s.steps_per_contact = k_steps_per_contact;
    return s;
}

ImpactSpec sphere_wall(const Material& a, double ra, const Material& wall, double v) {
    ImpactSpec s;
    s.a = a;
    s.r_a = ra;
    s.v_a = v;
    s.b = wall;
    s.r_b = 0.0;
    s.v_b = 0.0;
    s.steps_per_contact = k_steps_per_contact;
    return s;
}

}  // namespace

std::vector<VerifyRow> case_two_sphere_impact(const std::string& material) {
    // Chung & Ooi test 1: R = 0.01 m, each sphere at 10 m/s (20 m/s relative).
    const Material m = benchmark_material(material);
    std::vector<VerifyRow> rows;
    hertz_rows(rows, "test1 sphere-sphere " + material, two_spheres(m, 0.01, m, 0.01, 20.0));
    return rows;
}

std::vector<VerifyRow> case_sphere_wall_impact(const std::string& material) {
    // Chung & Ooi test 2: R = 0.1 m at 0.2 m/s on a rigid plane; the plane is a
    // 1000x stiffer copy of the sphere's material (as in the YADE scripts), and
    // the theory mixes its compliance exactly.
    const Material m = benchmark_material(material);
    std::vector<VerifyRow> rows;
    hertz_rows(rows, "test2 sphere-wall " + material, sphere_wall(m, 0.1, stiffer(m, 1000.0, "rigid_" + material), 0.2));
    return rows;
}

std::vector<VerifyRow> case_mixed_impacts() {
    std::vector<VerifyRow> rows;
    // Different sizes and materials: R* = Ra Rb/(Ra+Rb), m* = ma mb/(ma+mb),
    // E* mixed from both materials. Sphere a's rebound speed is the elastic
    // two-body result va' = ((ma - mb) va + 2 mb vb)/(ma + mb).
    struct Pair {
        const char* a;
        double ra;
        const char* b;
        double rb;
        double v;
    };
    const Pair pairs[] = {{"glass", 0.010, "limestone", 0.005, 10.0},
                          {"aluminium_alloy", 0.10, "nylon", 0.05, 0.2},  // test 7/8 materials
                          {"alumina", 0.0025, "cast_iron", 0.010, 3.9}};
    for (const Pair& pr : pairs) {
        const Material a = benchmark_material(pr.a), b = benchmark_material(pr.b);
        const ImpactSpec s = two_spheres(a, pr.ra, b, pr.rb, pr.v);
        char label[128];
        std::snprintf(label, sizeof label, "mixed %s R=%gmm / %s R=%gmm", pr.a, pr.ra * 1e3, pr.b, pr.rb * 1e3);
        const std::string name = label;
        const HertzImpact th = theory_for(s);
        const ImpactMeasurement m = measure_normal_impact(s);
        rows.push_back(make_row(name, "contact duration", m.contact_time, th.contact_time, "s", k_tol_hertz));
        rows.push_back(make_row(name, "maximum overlap", m.max_overlap, th.max_overlap, "m", k_tol_hertz));
        rows.push_back(make_row(name, "maximum normal force", m.max_force, th.max_force, "N", k_tol_hertz));
        const double ma = sphere_mass(a, pr.ra), mb = sphere_mass(b, pr.rb);
        const double va = ((ma - mb) * s.v_a + 2.0 * mb * s.v_b) / (ma + mb);
        // Tolerance relative to the impact speed (va' may be near zero); the
        // elastic rebound is exact to O(dt^2) ~ 1e-5, 0.1 % catches a damping leak.
        rows.push_back(make_row(name, "rebound velocity of a (scale: impact speed)", m.v_after_i, va, "m/s", 1e-3,
                                pr.v));
    }
    return rows;
}

std::vector<VerifyRow> case_restitution(bool wall) {
    // Chung & Ooi test 3: alumina, R = 2.5 mm, 3.9 m/s. The damping
    // 2 sqrt(5/6) beta sqrt(Sn m*) with beta = ln e / sqrt(ln^2 e + pi^2) gives a
    // rebound ratio of exactly e when the contact may pull while separating (as
    // it does here); an RK4 solution of the contact ODE agrees to 1e-6 for
    // e in [0.1, 0.99]. The engine's error is first order in dt for damped
    // contacts (case_step_convergence), largest for strong damping: at 100
    // steps/contact it is < 0.1 % for e >= 0.3 (tolerance 0.5 %) and 1.7 %
    // for e = 0.1 (tolerance 2.5 %; 0.9 % at 200 steps, 0.4 % at 400).
    const Material m = benchmark_material("alumina");
    const Material w = stiffer(m, 1000.0, "rigid_alumina");
    const std::string name = wall ? "test3 restitution sphere-wall alumina" : "test3 restitution sphere-sphere alumina";
    std::vector<VerifyRow> rows;
    for (double e : {0.1, 0.3, 0.5, 0.7, 0.9, 0.99}) {
        ImpactSpec s = wall ? sphere_wall(m, 0.0025, w, 3.9) : two_spheres(m, 0.0025, m, 0.0025, 3.9);
        s.restitution = e;
        const ImpactMeasurement r = measure_normal_impact(s);
        char q[64];
        std::snprintf(q, sizeof q, "rebound velocity ratio, e = %.2f", e);
        rows.push_back(make_row(name, q, r.rebound_ratio, e, "-", e < 0.2 ? 2.5e-2 : 5e-3));
    }
    return rows;
}

std::vector<VerifyRow> case_restitution_speed() {
    // The damping coefficient grows as delta^(1/4) like sqrt(Sn), so the
    // contact ODE is scale free and e does not depend on the impact speed.
    // Three speeds over two decades, e = 0.5, alumina on the rigid wall.
    const Material m = benchmark_material("alumina");
    const Material w = stiffer(m, 1000.0, "rigid_alumina");
    const std::string name = "restitution vs impact speed alumina-wall e=0.5";
    std::vector<VerifyRow> rows;
    double lo = 1e300, hi = -1e300;
    for (double v : {0.39, 3.9, 39.0}) {
        ImpactSpec s = sphere_wall(m, 0.0025, w, v);
        s.restitution = 0.5;
        const double r = measure_normal_impact(s).rebound_ratio;
        lo = std::min(lo, r);
        hi = std::max(hi, r);
        char q[64];
        std::snprintf(q, sizeof q, "rebound velocity ratio at %.2f m/s", v);
        rows.push_back(make_row(name, q, r, 0.5, "-", 5e-3));  // as case_restitution
    }
    // Spread over the speeds, relative to e: the same step per contact time
    // gives the same discrete ODE, so the spread is at round-off level.
    rows.push_back(make_row(name, "spread max-min of the ratio (scale: e)", hi - lo, 0.0, "-", 1e-3, 0.5));
    return rows;
}

std::vector<VerifyRow> case_step_convergence() {
    std::vector<VerifyRow> rows;
    auto order = [](double e1, double e2) { return std::log2(e1 / e2); };
    // (1) Elastic Hertz impact, glass test 1, at 12.5, 25, 50 and 100 steps per
    // contact (0.25, 0.12, 0.06, 0.03 of the Rayleigh step). Each error must
    // be <= 1 % (the bound; reached already at 12.5 steps), and
    // halving the step must cut it ~4x: velocity Verlet is second order, so
    // we require the observed order p = log2(err(dt)/err(dt/2)) within 25 %
    // of 2 (a first-order leak in the contact handling, e.g. a force lagging
    // one step, gives p ~ 1 and fails).
    const Material g = benchmark_material("glass");
    const ImpactSpec s = two_spheres(g, 0.01, g, 0.01, 20.0);
    const HertzImpact th = theory_for(s);
    const std::vector<ConvergencePoint> c = hertz_convergence(s, {12.5, 25.0, 50.0, 100.0});
    const std::string name = "step convergence test1 glass";
    for (const ConvergencePoint& pt : c) {
        char tag[96];
        std::snprintf(tag, sizeof tag, ", %g steps/contact (dt = %.3g t_R)", pt.steps_per_contact,
                      pt.rayleigh_fraction);
        rows.push_back(make_row(name, std::string("contact duration") + tag, pt.measured.contact_time,
                                th.contact_time, "s", k_tol_hertz));
        rows.push_back(make_row(name, std::string("maximum overlap") + tag, pt.measured.max_overlap, th.max_overlap,
                                "m", k_tol_hertz));
        rows.push_back(make_row(name, std::string("maximum force") + tag, pt.measured.max_force, th.max_force, "N",
                                k_tol_hertz));
    }
    for (std::size_t k = 1; k + 1 < c.size(); ++k) {
        char tag[64];
        std::snprintf(tag, sizeof tag, " (%g -> %g steps/contact)", c[k].steps_per_contact, c[k + 1].steps_per_contact);
        rows.push_back(make_row(name, std::string("observed order, contact duration") + tag,
                                order(c[k].err_contact_time, c[k + 1].err_contact_time), 2.0, "-", 0.25));
        rows.push_back(make_row(name, std::string("observed order, maximum overlap") + tag,
                                order(c[k].err_max_overlap, c[k + 1].err_max_overlap), 2.0, "-", 0.25));
        rows.push_back(make_row(name, std::string("observed order, maximum force") + tag,
                                order(c[k].err_max_force, c[k + 1].err_max_force), 2.0, "-", 0.25));
    }
    // (2) Damped impact, e = 0.1 (alumina on the rigid wall). The damping
    // force uses the half-step velocity and the contact ends inside a step
    // while pulling, so the damped rebound converges at first order only: we
    // require p within 25 % of 1 (the error then vanishes with the step, as
    // case_restitution's tolerances assume).
    const Material a = benchmark_material("alumina");
    ImpactSpec d = sphere_wall(a, 0.0025, stiffer(a, 1000.0, "rigid_alumina"), 3.9);
    d.restitution = 0.1;
    double prev = 0.0;
    for (double n : {100.0, 200.0, 400.0}) {
        d.steps_per_contact = n;
        const double err = std::abs(measure_normal_impact(d).rebound_ratio - 0.1) / 0.1;
        if (prev > 0.0) {
            char q[96];
            std::snprintf(q, sizeof q, "observed order, rebound ratio e=0.1 (%g -> %g steps/contact)", 0.5 * n, n);
            rows.push_back(make_row("step convergence damped alumina-wall", q, order(prev, err), 1.0, "-", 0.25));
        }
        prev = err;
    }
    return rows;
}

}  // namespace shearlab
