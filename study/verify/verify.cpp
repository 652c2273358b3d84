// Shared pieces of the verification suite: rows, Hertz theory, the benchmark
// materials and the table of cases. The cases live in verify_impacts.cpp
// (normal impacts, restitution, step convergence), verify_oblique.cpp (test 4)
// and verify_plane.cpp (spheres on a plane, energy, rolling resistance).
#include "study/verify/verify.hpp"

#include "study/verify/bond_verify.hpp"

#include <cmath>
#include <limits>
#include <stdexcept>

#include "core/vec.hpp"

namespace shearlab {

VerifyRow make_row(const std::string& case_name, const std::string& quantity, double computed, double analytic,
                   const std::string& unit, double tolerance, double scale) {
    VerifyRow r;
    r.case_name = case_name;
    r.quantity = quantity;
    r.computed = computed;
    r.analytic = analytic;
    r.unit = unit;
    r.tolerance = tolerance;
    const double ref = scale > 0.0 ? scale : std::abs(analytic);
    // A NaN or an undefined reference must fail, never pass silently.
    r.rel_error = (ref > 0.0 && std::isfinite(computed)) ? std::abs(computed - analytic) / ref
                                                          : std::numeric_limits<double>::infinity();
    return r;
}

HertzImpact hertz_impact_theory(double e_star, double r_star, double m_star, double v_rel) {
    // I_c = int_0^1 (1 - x^(5/2))^(-1/2) dx = Gamma(2/5) Gamma(1/2) / (5/2 Gamma(9/10))
    const double i_c = std::tgamma(0.4) * std::sqrt(k_pi) / (2.5 * std::tgamma(0.9));
    HertzImpact h;
    h.max_overlap = std::pow(15.0 * m_star * v_rel * v_rel / (16.0 * std::sqrt(r_star) * e_star), 0.4);
    h.contact_time = 2.0 * i_c * h.max_overlap / v_rel;
    h.max_force = 4.0 / 3.0 * e_star * std::sqrt(r_star) * std::pow(h.max_overlap, 1.5);
    return h;
}

double hertz_static_overlap(double weight, double e_star, double radius) {
    return std::pow(3.0 * weight / (4.0 * e_star * std::sqrt(radius)), 2.0 / 3.0);
}

namespace {
Material from_youngs(const std::string& name, double youngs, double nu, double rho) {
    return Material{name, youngs / (2.0 * (1.0 + nu)), nu, rho};
}
}  // namespace

Material benchmark_material(const std::string& name) {
    // Chung & Ooi (2011) table of material properties (E Pa, nu, rho kg/m^3).
    if (name == "glass") return from_youngs(name, 4.8e10, 0.20, 2800.0);
    if (name == "limestone") return from_youngs(name, 2.0e10, 0.25, 2500.0);
    if (name == "aluminium_alloy") return from_youngs(name, 7.0e10, 0.33, 2700.0);
    if (name == "magnesium_alloy") return from_youngs(name, 4.0e10, 0.35, 1800.0);
    if (name == "alumina") return from_youngs(name, 3.8e11, 0.23, 4000.0);
    if (name == "cast_iron") return from_youngs(name, 1.0e11, 0.25, 7000.0);
    if (name == "nylon") return from_youngs(name, 2.5e9, 0.40, 1000.0);
    // METHOD.md calibrated soil particle; a structural steel for walls.
    if (name == "soil") return Material{name, 1.488e7, 0.25, 1800.0};
    if (name == "steel") return from_youngs(name, 2.1e11, 0.30, 7850.0);
    throw std::invalid_argument("unknown benchmark material '" + name +
                                "' (expected glass, limestone, aluminium_alloy, magnesium_alloy, alumina, "
                                "cast_iron, nylon, soil or steel)");
}

Material stiffer(const Material& m, double factor, const std::string& name) {
    Material s = m;
    s.name = name;
    s.shear_modulus *= factor;
    return s;
}

const std::vector<VerifyCase>& verification_cases() {
    static const std::vector<VerifyCase> cases = {
        {"test1_glass", [] { return case_two_sphere_impact("glass"); }},
        {"test1_limestone", [] { return case_two_sphere_impact("limestone"); }},
        {"test2_aluminium_alloy", [] { return case_sphere_wall_impact("aluminium_alloy"); }},
        {"test2_magnesium_alloy", [] { return case_sphere_wall_impact("magnesium_alloy"); }},
        {"mixed_impacts", [] { return case_mixed_impacts(); }},
        {"step_convergence", [] { return case_step_convergence(); }},
        {"test3_restitution_sphere_sphere", [] { return case_restitution(false); }},
        {"test3_restitution_sphere_wall", [] { return case_restitution(true); }},
        {"restitution_speed", [] { return case_restitution_speed(); }},
        {"test4_oblique_alumina", [] { return case_oblique_impact("alumina"); }},
        {"test4_oblique_aluminium_alloy", [] { return case_oblique_impact("aluminium_alloy"); }},
        {"static_overlap", [] { return case_static_overlap(); }},
        {"spinning_sphere", [] { return case_spinning_sphere(); }},
        {"energy_conservation", [] { return case_energy_conservation(); }},
        {"rolling_constant_torque", [] { return case_rolling_constant_torque(); }},
        {"rolling_epsd", [] { return case_rolling_epsd(); }},
        {"turning_plane", [] { return case_turning_plane(); }},
        {"bond_two_spheres", [] { return case_bond_two_spheres(); }},
        {"bond_rigid_rotation", [] { return case_bond_rigid_rotation(); }},
        {"bond_cantilever", [] { return case_bond_cantilever(); }},
    };
    return cases;
}

}  // namespace shearlab
