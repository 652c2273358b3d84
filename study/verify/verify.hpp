// The verification suite: tiny simulations built through the C++ API whose
// outcome has an analytic (or independently computed) answer. Each case runs
// its simulation(s) and returns rows {case, quantity, computed, analytic, unit,
// relative error, tolerance}; `shearlab verify` prints them and the physics
// tests assert them, so the table and the tests can never disagree.
//
// Reference: Chung Y.C. & Ooi J.Y. (2011) "Benchmark tests for verifying
// discrete element modelling codes at particle impact level", Granular Matter
// 13:643-656 (tests 1-8), and classical contact mechanics:
//
//   Hertz impact (Johnson 1985, sec. 11.4), relative impact speed v:
//     delta_max = (15 m* v^2 / (16 sqrt(R*) E*))^(2/5)                    m
//     t_c       = 2 I_c delta_max / v,  I_c = int_0^1 dx/sqrt(1-x^(5/2))
//               = 1.47163 (so t_c = 2.868 (m*^2/(R* E*^2 v))^(1/5),
//                 the 2.87 of Chung & Ooi)                                s
//     F_max     = 4/3 E* sqrt(R*) delta_max^(3/2)                         N
//   Hertz static overlap under a weight m g:  delta = (3 m g/(4 E* sqrt(R)))^(2/3)
//   Rigid-body oblique impact with Coulomb friction (sliding throughout,
//   tan(theta) >= 7/2 mu (1+e) for a solid sphere):
//     v_t' = v_t - mu (1+e) v_n,   omega' = 5/2 mu (1+e) v_n / R
//   Spinning sphere put on a plane (no translation): rolls after
//     t = 2 omega0 R/(7 mu g) at v = 2/7 omega0 R
//   Rolling with a constant rolling torque mu_r m g R and no slip:
//     dv/dt = -mu_r g /(1 + I/(m R^2)) = -5/7 mu_r g (solid sphere)
//
// The relative error of a row is |computed - analytic| / |analytic|, or
// |computed - analytic| / scale where a row names a scale (quantities that
// are or pass through zero; the scale is named in the quantity, e.g. the
// impact speed). SI units throughout.
#pragma once

#include <functional>
#include <string>
#include <vector>

#include "core/material.hpp"

namespace shearlab {

struct VerifyRow {
    std::string case_name;
    std::string quantity;
    double computed = 0.0;
    double analytic = 0.0;
    std::string unit;
    double rel_error = 0.0;  // fraction, not percent
    double tolerance = 0.0;  // fraction, not percent
    [[nodiscard]] bool pass() const { return rel_error <= tolerance; }
};

// Builds a row; a `scale` > 0 replaces |analytic| as the error's reference.
[[nodiscard]] VerifyRow make_row(const std::string& case_name, const std::string& quantity, double computed,
                                 double analytic, const std::string& unit, double tolerance, double scale = 0.0);

// ---- theory -----------------------------------------------------------------
struct HertzImpact {
    double contact_time = 0.0;  // s
    double max_overlap = 0.0;   // m
    double max_force = 0.0;     // N
};
[[nodiscard]] HertzImpact hertz_impact_theory(double e_star, double r_star, double m_star, double v_rel);
[[nodiscard]] double hertz_static_overlap(double weight, double e_star, double radius);

// The materials of Chung & Ooi (2011) (their Young's moduli converted with
// G = E / (2 (1 + nu))): glass, limestone (test 1), aluminium_alloy,
// magnesium_alloy (test 2), alumina, cast_iron (tests 3-4), nylon (tests 7-8);
// plus the project's soil (METHOD.md calibrated model) and steel (walls).
// Throws std::invalid_argument for an unknown name.
[[nodiscard]] Material benchmark_material(const std::string& name);
// A copy `factor` times stiffer (same nu, rho), standing for a rigid wall as in
// the YADE scripts of the benchmarks; the theory mixes its compliance exactly.
[[nodiscard]] Material stiffer(const Material& m, double factor, const std::string& name);

// ---- measured normal impact ---------------------------------------------------
struct ImpactMeasurement {
    double contact_time = 0.0;   // s, crossing times interpolated linearly
    double max_overlap = 0.0;    // m, parabola through the 3 samples at the peak
    double max_force = 0.0;      // N, idem
    double rebound_ratio = 0.0;  // -(v_rel,n after)/(v_rel,n before)
    double v_after_i = 0.0;      // normal velocity of sphere i after the impact, m/s
    double v_after_j = 0.0;      // normal velocity of sphere j (0 for a wall), m/s
    double dt = 0.0;             // s
    double rayleigh_fraction = 0.0;
};
// Head-on impact of sphere a (moving +x at v_a) on sphere b (moving at v_b),
// or on a wall of material b when r_b <= 0. The step is t_c(Hertz)/steps_per_contact.
struct ImpactSpec {
    Material a;
    double r_a = 0.0;
    double v_a = 0.0;
    Material b;
    double r_b = 0.0;  // <= 0: a plane wall made of b
    double v_b = 0.0;
    double restitution = 1.0;
    double steps_per_contact = 100.0;
};
[[nodiscard]] ImpactMeasurement measure_normal_impact(const ImpactSpec& s);
[[nodiscard]] HertzImpact theory_for(const ImpactSpec& s);

// ---- step convergence ---------------------------------------------------------
struct ConvergencePoint {
    double steps_per_contact = 0.0;
    double dt = 0.0;                // s
    double rayleigh_fraction = 0.0;
    double err_contact_time = 0.0;  // relative errors vs Hertz
    double err_max_overlap = 0.0;
    double err_max_force = 0.0;
    ImpactMeasurement measured;
};
[[nodiscard]] std::vector<ConvergencePoint> hertz_convergence(const ImpactSpec& s,
                                                              const std::vector<double>& steps_per_contact);

// ---- oblique impact reference ------------------------------------------------
// Rebound of a sphere (radius R, mass m) hitting a wall at speed V and angle
// theta from the normal, obtained by integrating the same Hertz-Mindlin law in
// reduced coordinates (normal overlap, tangential velocity, spin, tangential
// spring) with RK4 at t_c/20000: an independent reference for the sticking and
// partial-slip regimes, where no closed form exists (Maw, Barber & Fawcett 1976).
struct ObliqueRebound {
    double v_t = 0.0;    // tangential velocity of the centre after impact, m/s
    double omega = 0.0;  // spin after impact (about the axis n x t), rad/s
    double v_n = 0.0;    // normal velocity after impact (away from the wall), m/s
};
[[nodiscard]] ObliqueRebound oblique_reference(const Material& sphere, const Material& wall, double radius,
                                               double speed, double angle_deg, double mu);

// ---- the cases --------------------------------------------------------------
[[nodiscard]] std::vector<VerifyRow> case_two_sphere_impact(const std::string& material);  // test 1
[[nodiscard]] std::vector<VerifyRow> case_sphere_wall_impact(const std::string& material);  // test 2
[[nodiscard]] std::vector<VerifyRow> case_mixed_impacts();                  // different sizes and materials
[[nodiscard]] std::vector<VerifyRow> case_restitution(bool wall);          // test 3
[[nodiscard]] std::vector<VerifyRow> case_restitution_speed();             // e independent of v
[[nodiscard]] std::vector<VerifyRow> case_step_convergence();
[[nodiscard]] std::vector<VerifyRow> case_oblique_impact(const std::string& material);  // test 4
// The engine's rebound of test 4 (R = 2.5 mm, V = 3.9 m/s, mu = 0.092, a plane
// 1000 x stiffer) at `angle_deg` with the restitution e (the test itself uses 1).
[[nodiscard]] ObliqueRebound oblique_engine_rebound(const std::string& material, double angle_deg, double e);
[[nodiscard]] std::vector<VerifyRow> case_spinning_sphere();               // tests 7-8 analogue
[[nodiscard]] std::vector<VerifyRow> case_static_overlap();
[[nodiscard]] std::vector<VerifyRow> case_energy_conservation();
[[nodiscard]] std::vector<VerifyRow> case_rolling_constant_torque();
[[nodiscard]] std::vector<VerifyRow> case_rolling_epsd();
[[nodiscard]] std::vector<VerifyRow> case_turning_plane();                // a wall that turns

struct VerifyCase {
    std::string name;
    std::function<std::vector<VerifyRow>()> run;
};
// The checked-in list of all cases, in the order `shearlab verify` prints them.
[[nodiscard]] const std::vector<VerifyCase>& verification_cases();

}  // namespace shearlab
