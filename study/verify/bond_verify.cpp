#include "study/verify/bond_verify.hpp"

#include <cmath>
#include <memory>
#include <string>

#include "bond/bond_model.hpp"
#include "contact/registry.hpp"
#include "core/simulation.hpp"

namespace shearlab {

namespace {

constexpr double k_r = 1e-3, k_rb = 0.5e-3, k_sn = 2e12, k_st = 8e11, k_dt = 1e-7, k_gap = 1e-6;

// A simulation with one material, Hertz-Mindlin contacts and bonds attached at t = 0.
struct BondScene {
    Simulation sim;
    std::shared_ptr<BondModel> bonds;
    explicit BondScene(const BondParams& p, double gap_rule) {
        const int m = sim.materials.add({"rock", 1.0e9, 0.25, 2600.0});
        sim.materials.set_interaction(m, m, InteractionProps{});
        sim.set_contact_model(make_contact_model(LawSpec{}));
        BondTable t(1);
        t.set(0, 0, p);
        bonds = std::make_shared<BondModel>(t, BondInstallRule{gap_rule, 1.0});
        attach_bonds(sim, bonds, 0.0);
    }
    void add(double r, const Vec3& x, const Vec3& v, const Vec3& w, bool fixed) {
        const auto k = sim.particles.add(static_cast<std::int64_t>(sim.particles.size()), 0, r, 2600.0, x, v, w);
        sim.particles.fixed[k] = fixed ? 1 : 0;
    }
};

BondParams params(double sigma, double tau) {
    BondParams p;
    p.radius = k_rb;
    p.normal_stiffness = k_sn;
    p.shear_stiffness = k_st;
    p.normal_strength = sigma;
    p.shear_strength = tau;
    return p;
}

struct DriveResult {
    double load = 0.0;        // |load| after `probe` steps
    double break_time = -1.0; // s
    BondBreak mode = BondBreak::none;
};

DriveResult drive(const Vec3& vi, const Vec3& wi, const Vec3& wj, int probe, int which) {
    BondScene s(params(5e6, 4e6), 2 * k_gap);
    s.add(k_r, Vec3(2 * k_r + k_gap, 0, 0), vi, wi, true);
    s.add(k_r, Vec3::Zero(), Vec3::Zero(), wj, true);
    s.sim.set_time_step(k_dt, true);
    s.sim.initialize();
    DriveResult r;
    for (int k = 1; k <= 200000; ++k) {
        s.sim.step();
        if (k == probe) {
            const BondState& st = s.bonds->bonds().state[0];
            r.load = which == 0 ? std::abs(st.fn) : which == 1 ? st.ft.norm() : which == 2 ? std::abs(st.mn) : st.mt.norm();
        }
        if (!s.bonds->break_events().empty()) {
            r.break_time = s.bonds->break_events().front().time;
            r.mode = s.bonds->break_events().front().mode;
            break;
        }
    }
    return r;
}

void add_drive_rows(std::vector<VerifyRow>& rows, const std::string& name, const DriveResult& d, double load,
                    const char* load_name, const char* unit, double load_tol, double t_pred, BondBreak mode) {
    if (load > 0.0) rows.push_back(make_row(name, load_name, d.load, load, unit, load_tol));
    // the first step whose end-of-step stress exceeds the strength: t* < t <= t* + dt
    rows.push_back(make_row(name, "break time - dt/2 (error in steps)", d.break_time - 0.5 * k_dt, t_pred, "s", 0.5,
                            k_dt));
    rows.push_back(make_row(name, std::string("mode is ") + bond_break_name(mode) + " (1 = yes)",
                            d.mode == mode ? 1.0 : 0.0, 1.0, "-", 0.0));
}

}  // namespace

std::vector<VerifyRow> case_bond_two_spheres() {
    std::vector<VerifyRow> rows;
    const BondSection sec = bond_section(k_rb);
    {
        const double u = 0.0097;
        const DriveResult d = drive(Vec3(u, 0, 0), Vec3::Zero(), Vec3::Zero(), 1000, 0);
        add_drive_rows(rows, "bond_pull", d, k_sn * sec.area * 1000 * k_dt * u, "|Fn| = Sn A delta", "N", 1e-9,
                       5e6 / (k_sn * u), BondBreak::tension);
    }
    {
        // |Ft| differs from St A delta by the axis turn, phi^2 = 2.5e-7 here
        const double u = 0.0047;
        const DriveResult d = drive(Vec3(0, u, 0), Vec3::Zero(), Vec3::Zero(), 2000, 1);
        add_drive_rows(rows, "bond_slide", d, k_st * sec.area * 2000 * k_dt * u, "|Ft| = St A delta", "N", 1e-6,
                       4e6 / (k_st * u), BondBreak::shear);
    }
    {
        const double w = 9.7;
        const DriveResult d = drive(Vec3::Zero(), Vec3(w, 0, 0), Vec3::Zero(), 500, 2);
        add_drive_rows(rows, "bond_twist", d, k_st * sec.polar * 500 * k_dt * w, "|Mn| = St J theta", "N m", 1e-9,
                       4e6 / (k_st * k_rb * w), BondBreak::shear);
    }
    {
        const double w = 9.7;
        const DriveResult d = drive(Vec3::Zero(), Vec3(0, 0, 0.5 * w), Vec3(0, 0, -0.5 * w), 500, 3);
        add_drive_rows(rows, "bond_bend", d, k_sn * 0.5 * sec.polar * 500 * k_dt * w, "|Mt| = Sn J/2 theta", "N m",
                       1e-9, 5e6 / (k_sn * k_rb * w), BondBreak::tension);
    }
    {
        const double u = 0.0097, w = 10.3;
        const DriveResult d = drive(Vec3(u, 0, 0), Vec3(0, 0, 0.5 * w), Vec3(0, 0, -0.5 * w), 1, 0);
        add_drive_rows(rows, "bond_pull_bend", d, 0.0, "", "", 0.0, 5e6 / (k_sn * (u + k_rb * w)), BondBreak::tension);
    }
    return rows;
}

std::vector<VerifyRow> case_bond_rigid_rotation() {
    BondScene s(params(1e30, 1e30), 2 * k_gap);
    const double h = 2 * k_r + k_gap;
    for (int a = 0; a < 2; ++a)
        for (int b = 0; b < 2; ++b)
            for (int c = 0; c < 2; ++c) s.add(k_r, h * Vec3(a, b, c), Vec3::Zero(), Vec3::Zero(), true);
    const std::size_t n = s.sim.particles.size();
    const Vec3 centre(1e-3, 1e-3, 1e-3);
    std::vector<Vec3> arm(n);
    for (std::size_t k = 0; k < n; ++k) arm[k] = s.sim.particles.x[k] - centre;
    const Vec3 W = Vec3(0.3, -0.8, 0.5).normalized() * 1e4, V(0.4, 0.1, -0.3);
    auto rot = [](const Vec3& th) { return Eigen::AngleAxisd(th.norm(), th.normalized()).toRotationMatrix(); };
    s.sim.add_controller([&](Simulation& sim) {
        const double t0 = static_cast<double>(sim.steps()) * k_dt;
        const Eigen::Matrix3d R0 = t0 > 0.0 ? rot(W * t0) : Eigen::Matrix3d::Identity(), R1 = rot(W * (t0 + k_dt));
        for (std::size_t k = 0; k < n; ++k) {
            sim.particles.v[k] = V + (R1 - R0) * arm[k] / k_dt;
            sim.particles.omega[k] = W;
        }
    }, Simulation::ControllerReach::free_particles);  // sets the particles' motion
    s.sim.set_time_step(k_dt, true);
    s.sim.initialize();
    s.sim.run(7000);
    const BondSection sec = bond_section(k_rb);
    const double f = 5e6 * sec.area, m = 5e6 * sec.polar / k_rb;
    double e = 0.0;
    for (const BondState& st : s.bonds->bonds().state)
        e = std::max({e, std::abs(st.fn) / f, st.ft.norm() / f, std::abs(st.mn) / m, st.mt.norm() / m});
    return {make_row("bond_rigid_rotation", "max bond load / load at 5 MPa", e, 0.0, "-", 1e-8, 1.0),
            make_row("bond_rigid_rotation", "bonds intact", static_cast<double>(s.bonds->counts().intact), 12.0, "-",
                     0.0)};
}

std::vector<VerifyRow> case_bond_cantilever() {
    std::vector<VerifyRow> rows;
    const int N = 5;  // bonds
    const double gap = 2e-6, h = 2 * k_r + gap, L = N * h;
    const BondSection sec = bond_section(k_rb);
    const double k_n = k_sn * sec.area, k_t = k_st * sec.area, k_b = k_sn * 0.5 * sec.polar, k_tw = k_st * sec.polar;
    const double EI = k_b * h, EA = k_n * h, GJ = k_tw * h;
    enum { force, moment, axial, torque };
    for (int load : {force, moment, axial, torque}) {
        BondScene s(params(1e30, 1e30), 2 * gap);
        for (int k = 0; k <= N; ++k) s.add(k_r, Vec3(k * h, 0, 0), Vec3::Zero(), Vec3::Zero(), k == 0);
        const double q = load == force ? 5e-4 : load == axial ? 0.2 : 1e-6;
        double mass = 0.0, inertia = 0.0;
        for (int k = 1; k <= N; ++k) {
            mass += s.sim.particles.mass[static_cast<std::size_t>(k)];
            inertia += s.sim.particles.inertia[static_cast<std::size_t>(k)];
        }
        // lowest mode from the static stiffness and the classical effective mass; drag 1.2 w1
        const double k_static = load == axial ? EA / L : load == torque ? GJ / L
                                : 1.0 / (L * L * L / (3 * EI) * (1.0 - 1.0 / (4.0 * N * N)) + N / k_t);
        const double w1 = std::sqrt(k_static / (load == torque ? inertia / 3.0 : load == axial ? mass / 3.0 : 0.24 * mass));
        const double drag = 1.2 * w1, dt = 2e-7;
        const auto tip = static_cast<std::size_t>(N);
        struct Load final : ForceSource {
            int kind;
            double q, drag;
            std::size_t tip;
            Load(int k, double qq, double d, std::size_t t) : kind(k), q(qq), drag(d), tip(t) {}
            void add_forces(Particles& p, const Domain&, double) override {
                for (std::size_t k = 0; k < p.size(); ++k) {
                    p.f[k] -= drag * p.mass[k] * p.v[k];
                    p.torque[k] -= drag * p.inertia[k] * p.omega[k];
                }
                if (kind == force) p.f[tip].y() += q;
                if (kind == moment) p.torque[tip].z() += q;
                if (kind == axial) p.f[tip].x() += q;
                if (kind == torque) p.torque[tip].x() += q;
            }
        };
        s.sim.add_force_source(std::make_shared<Load>(load, q, drag, tip));
        s.sim.set_time_step(dt, true);
        s.sim.initialize();
        s.sim.run(static_cast<std::uint64_t>(30.0 / w1 / dt));
        const Particles& p = s.sim.particles;
        const double rot_z = 2.0 * std::atan2(p.qz[tip], p.qw[tip]);
        // Relaxation converged to < 1e-6 and rotations <= 1.3e-4 rad: tolerance 1e-5.
        switch (load) {
            case force:
                rows.push_back(make_row("bond_cantilever", "tip deflection, tip force", p.x[tip].y(),
                                        q * L * L * L / (3 * EI) * (1.0 - 1.0 / (4.0 * N * N)) + N * q / k_t, "m", 1e-5));
                rows.push_back(make_row("bond_cantilever", "tip rotation, tip force", rot_z, q * L * L / (2 * EI), "rad", 1e-5));
                break;
            case moment:
                rows.push_back(make_row("bond_cantilever", "tip deflection, tip moment", p.x[tip].y(), q * L * L / (2 * EI), "m", 1e-5));
                rows.push_back(make_row("bond_cantilever", "tip rotation, tip moment", rot_z, q * L / EI, "rad", 1e-5));
                break;
            case axial:
                rows.push_back(make_row("bond_cantilever", "extension, axial force", p.x[tip].x() - L, q * L / EA, "m", 1e-5));
                break;
            case torque:
                rows.push_back(make_row("bond_cantilever", "twist, torque", 2.0 * std::atan2(p.qx[tip], p.qw[tip]),
                                        q * L / GJ, "rad", 1e-5));
                break;
        }
    }
    return rows;
}

}  // namespace shearlab
