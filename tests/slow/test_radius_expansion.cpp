// Sample preparation by radius expansion (study/protocol/radius_expansion.hpp)
// on the tiny Enschede sample (~340 spheres of 3-3.75 mm in the 60 x 60 mm
// box, 25 mm high), checked by measures of its own, not the preparation's:
// the solid fraction by Monte Carlo, the overlaps by all pairs and the box's
// faces; a target beyond random close packing refused; and the physics: the
// dense sample peaks higher and dilates where the gravity deposit compacts.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <random>
#include <stdexcept>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "study/io/shear_case.hpp"
#include "study/protocol/direct_shear.hpp"
#include "study/protocol/packing.hpp"
#include "tests/slow/tiny_enschede.hpp"

namespace shearlab {
namespace {

constexpr double k_height = 0.025;  // m, the case's specimen height

// The tiny sample grown to `target`, then settled with friction 0.5 (the
// case's contact friction) and rolling friction 0.1.
nlohmann::json dense_case(double target, double travel) {
    nlohmann::json d = test::tiny_enschede_case(travel);
    d["sample"].erase("solid_fraction_guess");
    d["sample"]["preparation"] = {{"method", "radius_expansion"}, {"target_solid_fraction", target}};
    d["protocol"]["settle_friction"] = 0.5;
    d["protocol"]["settle_rolling_friction"] = 0.1;
    return d;
}

std::vector<SphereRow> prepare(const nlohmann::json& d, nlohmann::json& info) {
    return settled_packing(read_shear_case(d, "tiny.json"), "", true, info);
}

// The solid fraction of [lo, hi] by Monte Carlo: the share of uniform random
// points that fall in a sphere (each point tested against every sphere).
double monte_carlo_fraction(const std::vector<SphereRow>& rows, const Vec3& lo, const Vec3& hi, int n) {
    std::mt19937_64 rng(12345);
    std::uniform_real_distribution<double> u(0.0, 1.0);
    int in = 0;
    for (int k = 0; k < n; ++k) {
        const Vec3 p(lo.x() + u(rng) * (hi.x() - lo.x()), lo.y() + u(rng) * (hi.y() - lo.y()),
                     lo.z() + u(rng) * (hi.z() - lo.z()));
        for (const SphereRow& s : rows)
            if ((p - s.x).squaredNorm() < s.radius * s.radius) {
                ++in;
                break;
            }
    }
    return static_cast<double>(in) / n;
}

TEST(RadiusExpansionSlow, ReachesTheTargetWithSmallOverlaps) {
    const double target = 0.62;
    nlohmann::json info;
    const std::vector<SphereRow> rows = prepare(dense_case(target, 0.001), info);
    ASSERT_TRUE(info.contains("preparation")) << info.dump();
    const double rmax = 3.75e-3 * info["preparation"]["radius_scale"].get<double>();
    // The control box: one largest nominal diameter (7.5 mm) in from the side
    // walls, the bottom and the lid at the specimen height.
    const double m = 7.5e-3;
    const Vec3 lo(-0.03 + m, -0.03 + m, m), hi(0.03 - m, 0.03 - m, k_height - m);
    const int n = 200000;
    const double phi = monte_carlo_fraction(rows, lo, hi, n);
    // Tolerance: the preparation's own (0.005, the case default) plus three
    // standard errors of the Monte Carlo estimate, sqrt(phi (1 - phi) / n) =
    // 0.0011 (the overlaps, < 1 % of a radius, change the volume by less).
    const double tol = 0.005 + 3.0 * std::sqrt(target * (1 - target) / n);
    EXPECT_NEAR(phi, target, tol) << "Monte Carlo " << phi << ", preparation's own "
                                  << info["preparation"]["interior_solid_fraction"];
    // The count as derived, none lost, the radii scaled by the reported
    // factor within the distribution's bounds.
    EXPECT_EQ(static_cast<std::int64_t>(rows.size()), info["key"]["count"].get<std::int64_t>());
    for (const SphereRow& s : rows) {
        EXPECT_LE(s.radius, rmax * (1 + 1e-12));
        EXPECT_GE(s.radius, 3e-3 * info["preparation"]["radius_scale"].get<double>() * (1 - 1e-12));
    }
    // Overlaps at rest under gravity: every pair and every face of the box
    // (x, y = +-30 mm, bottom z = 0, lid z = 25 mm) below 1 % of the smaller
    // radius (the relaxed growth leaves < 0.5 %, max_overlap; the weight of
    // ~5 layers of 3 mm quartz spheres on G = 1e8 Pa adds ~0.1 %, Hertz).
    double worst = 0.0;
    for (std::size_t i = 0; i < rows.size(); ++i) {
        const SphereRow& a = rows[i];
        for (std::size_t j = i + 1; j < rows.size(); ++j) {
            const SphereRow& b = rows[j];
            worst = std::max(worst, (a.radius + b.radius - (a.x - b.x).norm()) / std::min(a.radius, b.radius));
        }
        const double faces[] = {a.x.x() + 0.03, 0.03 - a.x.x(), a.x.y() + 0.03, 0.03 - a.x.y(), a.x.z(),
                                k_height - a.x.z()};
        for (const double f : faces) worst = std::max(worst, (a.radius - f) / a.radius);
    }
    EXPECT_LT(worst, 0.01);
}

// Near-monodisperse spheres (3.0-3.15 mm) cannot pack randomly to 0.70 (random
// close packing of equal spheres is ~0.64): the growth jams and says so.
TEST(RadiusExpansionSlow, UnreachableTargetIsRefused) {
    nlohmann::json d = dense_case(0.70, 0.001);
    d["sample"]["radius"] = {{"distribution", "uniform"}, {"min", 3e-3}, {"max", 3.15e-3}};
    nlohmann::json info;
    try {
        (void)prepare(d, info);
        FAIL() << "a packing was returned: " << info.dump();
    } catch (const std::runtime_error& e) {
        const std::string msg = e.what();
        EXPECT_NE(msg.find("tiny.json: /sample/preparation"), std::string::npos) << msg;
        EXPECT_NE(msg.find("0.7 not reached"), std::string::npos) << msg;
        EXPECT_NE(msg.find("jammed"), std::string::npos) << msg;
    }
}

// Frictionless settling after the growth lets the packing collapse towards
// random close packing: the target is then missed, and that is refused.
TEST(RadiusExpansionSlow, FrictionlessSettlingThatMissesTheTargetIsRefused) {
    nlohmann::json d = dense_case(0.60, 0.001);
    d["protocol"]["settle_friction"] = 0.0;
    d["protocol"]["settle_rolling_friction"] = 0.0;
    d["protocol"]["settle_speed"] = 0.01;  // the collapse, not the rest, is the point
    nlohmann::json info;
    try {
        (void)prepare(d, info);
        FAIL() << "a packing was returned: " << info.dump();
    } catch (const std::runtime_error& e) {
        EXPECT_NE(std::string(e.what()).find("not kept"), std::string::npos) << e.what();
    }
}

// The physics of density: a sample grown to 0.62 and the loose deposit of the
// same spheres settled under gravity with the case's friction (0.5; interior
// ~0.57), sheared 4 mm under 300 N. Measured with seed 1: dense 377 N peak,
// +0.67 mm (dilation); the loose deposit's vertical displacement scatters
// between packings (seeds 1-5: +0.09, -0.35, -0.38, -0.09, -0.20 mm; peaks
// 165-241 N), so the loose side is the mean of seeds 1-3 (-0.21 mm, 186 N).
// The margins asked (peak 1.3 times, 0.3 mm more dilation) are about half the
// measured differences.
TEST(RadiusExpansionSlow, DenseSampleIsStrongerAndDilates) {
    ShearRunOptions o;
    o.quiet = true;
    const ShearResult dense = run_direct_shear(read_shear_case(dense_case(0.62, 0.004), "dense.json"), o);
    double loose_peak = 0.0, loose_dz = 0.0;
    for (int seed = 1; seed <= 3; ++seed) {
        nlohmann::json l = test::tiny_enschede_case(0.004);
        l["protocol"].erase("settle_friction");
        l["protocol"].erase("settle_rolling_friction");
        l["sample"]["seed"] = seed;
        const ShearResult loose = run_direct_shear(read_shear_case(l, "loose.json"), o);
        loose_peak += loose.summary.raw_peak_force_N / 3.0;
        loose_dz += loose.summary.final_vertical_displacement_m / 3.0;
    }
    EXPECT_GT(dense.summary.raw_peak_force_N, 1.3 * loose_peak);
    EXPECT_GT(dense.summary.final_vertical_displacement_m, 0.0);
    EXPECT_LT(loose_dz, 0.0);
    EXPECT_GT(dense.summary.final_vertical_displacement_m - loose_dz, 3e-4);
}

}  // namespace
}  // namespace shearlab
