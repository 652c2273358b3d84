// The direct shear test on a small sample of large spheres (radius 4-5 mm,
// about 75 of them), fast enough for the suite: the seed-averaged friction ratio,
// the effect of the normal load and of bonds, the servo
// tolerance, lost particles and determinism.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <fstream>
#include <string>
#include <vector>

#include "study/protocol/direct_shear.hpp"
#include "study/io/json_reader.hpp"
#include "tests/temp_dir.hpp"

namespace shearlab {
namespace {

nlohmann::json small_case() {
    nlohmann::json d = load_json_file(std::string(SHEARLAB_DATA_DIR) + "/cases/calibrated.json");
    d["sample"]["radius"] = {{"distribution", "uniform"}, {"min", 4e-3}, {"max", 5e-3}};
    d["sample"]["height"] = 0.025;
    d["box"]["upper_ring_height"] = 0.025;  // room for the rough top of a bed of 9 mm spheres
    d["protocol"]["time_step"] = 2e-5;
    d["protocol"]["settle_speed"] = 1e-3;  // 1 mm/s: enough for a test packing
    d["protocol"]["reequilibrate_time"] = 0.01;
    d["protocol"]["load_hold_time"] = 0.005;
    d["protocol"]["max_displacement"] = 0.004;
    d["protocol"]["record_every"] = 1e-4;
    return d;
}

ShearResult run(nlohmann::json d) {
    ShearRunOptions o;
    o.quiet = true;
    return run_direct_shear(read_shear_case(d, "small_case.json"), o);
}

double peak(const ShearResult& r) { return r.summary.raw_peak_force_N; }

TEST(ShearSmall, CohesionlessServoAndDeterminism) {
    auto d = small_case();
    d["bond"]["enabled"] = false;
    const ShearResult a = run(d);
    // the servo holds the lid force within +-2 % (interval means) while shearing
    EXPECT_LT(a.summary.normal_force_max_deviation * 100.0, 2.0);
    // nothing leaves the box; every particle is accounted for
    EXPECT_EQ(a.summary.particles_lost, 0u);
    // same input, same thread count: the same curve, bit for bit
    const ShearResult b = run(d);
    ASSERT_EQ(a.curve.size(), b.curve.size());
    for (std::size_t i = 0; i < a.curve.size(); ++i) {
        ASSERT_EQ(a.curve[i].shear_force, b.curve[i].shear_force) << i;
        ASSERT_EQ(a.curve[i].lid_displacement, b.curve[i].lid_displacement) << i;
    }
}

// The mobilised friction ratio of the cohesionless sample: shear / normal
// force averaged over the last millimetre of the 4 mm of travel (the curve is
// still rising there, so a "peak" would only be the end of travel), then over
// 5 packing seeds. Seeds scatter the ratio by sd ~0.04 (mu = 0.5) and ~0.07
// (mu = 0.25), so one run cannot tell a halved friction coefficient; the mean
// of 5 can. Two checks, with tolerances from the seed scatter:
//   * at mu = 0.5 the mean lies within 3 standard errors of its reference
//     (measured: 0.469, sd 0.043; a halved mu gives 0.37, outside);
//   * the mean rises from mu = 0.25 to mu = 0.5 by more than 2 standard
//     errors of the difference (measured: +0.100, 2.7 of them).
double mobilised_ratio(const ShearResult& r) {
    double s = 0.0;
    int n = 0;
    for (const CurvePoint& p : r.curve)
        if (p.displacement >= 0.003) {
            s += p.shear_force / p.normal_force;
            ++n;
        }
    return n ? s / n : std::nan("");
}

struct SeedMean {
    double mean = 0.0, se = 0.0;  // standard error of the mean
};

SeedMean seed_mean_ratio(double mu) {
    std::vector<double> v;
    for (int seed = 1; seed <= 5; ++seed) {
        auto d = small_case();
        d["bond"]["enabled"] = false;
        d["contact"]["friction"] = mu;
        d["sample"]["seed"] = seed;
        v.push_back(mobilised_ratio(run(d)));
    }
    SeedMean m;
    for (double x : v) m.mean += x / static_cast<double>(v.size());
    double ss = 0.0;
    for (double x : v) ss += (x - m.mean) * (x - m.mean);
    m.se = std::sqrt(ss / static_cast<double>(v.size() - 1) / static_cast<double>(v.size()));
    return m;
}

TEST(ShearSmall, FrictionRatioSeedAveragedRisesWithFriction) {
    const SeedMean hi = seed_mean_ratio(0.5), lo = seed_mean_ratio(0.25);
    EXPECT_NEAR(hi.mean, 0.469, 3.0 * hi.se) << "se " << hi.se;
    const double se_diff = std::sqrt(hi.se * hi.se + lo.se * lo.se);
    EXPECT_GT(hi.mean - lo.mean, 2.0 * se_diff) << hi.mean << " vs " << lo.mean << ", se of the difference " << se_diff;
}

TEST(ShearSmall, LargerNormalLoadRaisesThePeak) {
    auto loose = small_case();
    loose["bond"]["enabled"] = false;
    auto heavy = loose;
    heavy["protocol"]["normal_load"] = 800.0;
    const double p_loose = peak(run(loose)), p_heavy = peak(run(heavy));
    // frictional: doubling the load must raise the peak clearly (measured
    // 237 N vs 183 N on this 75-sphere sample: part of the resistance is
    // load-independent interlocking of 9 mm spheres against the rings)
    EXPECT_GT(p_heavy, 1.15 * p_loose);
}

// Bonds raise the peak when they are stiff enough to carry load before the
// contacts do. Measured on this sample (4 mm of shear): cohesionless 183 N;
// bonded with Sn = St = 2e10 N/m^3, strength 1e7 Pa: 330 N (no bond broken).
// Softer bonds (2e9 N/m^3) gave 162 N, below the cohesionless sample: they
// hold the loose bed open against the lid (lid 25.4 vs 23.2 mm), leaving a
// weaker contact network, while each bond carries only 5 kN/m; with 1e11
// N/m^3 the bonds reach their strength during loading (186 of 210 broke) and
// the peak was 154 N. The test takes the load-carrying case.
TEST(ShearSmall, StiffBondsRaiseThePeak) {
    auto loose = small_case();
    loose["bond"]["enabled"] = false;
    auto bonded = small_case();
    bonded["bond"]["normal_stiffness"] = 2e10;
    bonded["bond"]["shear_stiffness"] = 2e10;
    bonded["bond"]["normal_strength"] = 1e7;
    bonded["bond"]["shear_strength"] = 1e7;
    EXPECT_GT(peak(run(bonded)), 1.3 * peak(run(loose)));
}

}  // namespace
}  // namespace shearlab

namespace shearlab {
namespace {

// A gap wider than the particles: spheres fall out between the rings and must
// be counted, never silently lost.
TEST(ShearSmall, ParticlesThroughALeakyGapAreCounted) {
    auto d = small_case();
    d["bond"]["enabled"] = false;
    d["box"]["gap"] = 0.011;  // wider than the largest sphere (10 mm)
    d["box"]["allow_leaky_gap"] = true;
    d["sample"]["height"] = 0.036;
    d["box"]["upper_ring_height"] = 0.035;
    try {
        const ShearResult r = run(d);
        const std::size_t lost = r.summary.particles_lost;
        EXPECT_GT(lost, 0u);
        EXPECT_EQ(r.curve.back().lost, static_cast<std::size_t>(lost));
        // every particle is accounted for at every stage: counted in the box
        // (independently of the loss counter) or counted lost. Point 0 closes
        // re-equilibration and loading, the others each interval of shearing.
        const std::size_t n0 = r.summary.particles_in_packing;
        for (std::size_t i = 0; i < r.curve.size(); ++i)
            EXPECT_EQ(r.curve[i].active + r.curve[i].lost, n0) << "point " << i;
        EXPECT_EQ(r.summary.particles_active_at_end + lost, n0);
        // and settling: generated = kept in the packing + lost while settling
        const auto& pk = r.summary.packing;
        EXPECT_EQ(pk["particles_generated"].get<std::size_t>(),
                  n0 + pk["particles_lost_settling"].get<std::size_t>());
        EXPECT_EQ(pk["particles_generated"].get<std::int64_t>(), pk["key"]["count"].get<std::int64_t>());
    } catch (const std::runtime_error& e) {
        // escaping particles are removed at every stage (settle, load, shear),
        // so the run must not fail on them (it did: the neighbour grid grew
        // without bound while a lost sphere rolled away)
        ADD_FAILURE() << e.what();
    }
}

}  // namespace
}  // namespace shearlab

#include <filesystem>

namespace shearlab {
namespace {

// The settled packing is cached by what determines it: a second run with
// another shear modulus reuses it (no re-settling) and a run that hits the
// cache gives the same curve as one that settled afresh.
TEST(ShearSmall, PackingCacheIsReusedAndChangesNothing) {
    const test::TempDir tmp("shear_cache");
    const auto dir = tmp / "cache";
    auto d = small_case();
    d["bond"]["enabled"] = false;
    ShearRunOptions o;
    o.quiet = true;
    o.cache_dir = dir.string();
    const ShearResult fresh = run_direct_shear(read_shear_case(d, "small_case.json"), o);
    const ShearResult hit = run_direct_shear(read_shear_case(d, "small_case.json"), o);
    EXPECT_EQ(fresh.summary.packing["source"], "settled");
    EXPECT_EQ(hit.summary.packing["source"], "cache");
    ASSERT_EQ(fresh.curve.size(), hit.curve.size());
    for (std::size_t i = 0; i < fresh.curve.size(); ++i) ASSERT_EQ(fresh.curve[i].shear_force, hit.curve[i].shear_force);
    auto stiffer = d;
    stiffer["material"]["shear_modulus"] = 3e7;
    const ShearResult other = run_direct_shear(read_shear_case(stiffer, "small_case.json"), o);
    EXPECT_EQ(other.summary.packing["source"], "cache");
    auto rougher = d;
    rougher["contact"]["friction"] = 0.3;  // friction shapes the packing: a new one
    const ShearResult resettled = run_direct_shear(read_shear_case(rougher, "small_case.json"), o);
    EXPECT_EQ(resettled.summary.packing["source"], "settled");
}

// The cache key names the build that settled (FNV-1a of the running
// executable), so a packing settled by another build is never reused: a
// settled packing is chaotic in the last bits of the arithmetic.
TEST(ShearSmall, PackingCacheKeyNamesTheBuild) {
    std::ifstream in("/proc/self/exe", std::ios::binary);
    ASSERT_TRUE(in.good());
    std::uint64_t h = 1469598103934665603ULL;
    for (char ch; in.get(ch);) {
        h ^= static_cast<unsigned char>(ch);
        h *= 1099511628211ULL;
    }
    char hex[17];
    std::snprintf(hex, sizeof hex, "%016llx", static_cast<unsigned long long>(h));
    auto d = small_case();
    d["bond"]["enabled"] = false;
    d["protocol"]["max_displacement"] = 0.0005;
    const ShearResult r = run(d);
    EXPECT_EQ(r.summary.packing["key"]["engine_build"].get<std::string>(), std::string(hex));
}

}  // namespace
}  // namespace shearlab

namespace shearlab {
namespace {

// Particles so soft (G = 3e5 Pa) that 400 N would squash the bed of 9 mm
// spheres from 25 mm to about 8 mm, below the shear plane (12.7 mm): the
// grains would overlap by more than a radius, where the contact law means
// nothing, so the engine's overlap check (core/health.hpp) stops the run and
// names the check (before the checks, the run went on and the summary warned
// that the upper ring was empty).
TEST(ShearSmall, SampleSquashedBelowTheShearPlaneIsFlagged) {
    auto d = small_case();
    d["material"]["shear_modulus"] = 3e5;
    d["protocol"]["load_max_time"] = 3.0;
    d["protocol"]["max_displacement"] = 0.001;
    d["box"]["wall_thickness"] = 0.0005;  // a case warning, which the error repeats
    try {
        (void)run(d);
        ADD_FAILURE() << "the squashed sample was not stopped";
    } catch (const DivergenceError& e) {
        EXPECT_EQ(e.check(), "overlap") << e.what();
        const std::string w = e.what();
        EXPECT_NE(w.find("[the case's warnings:"), std::string::npos) << w;
        EXPECT_NE(w.find("/box/wall_thickness (0.5 mm) is less than /protocol/max_displacement"), std::string::npos) << w;
    }
    // the calibrated-stiffness sample stays above it and carries no warning
    // but the one of its coarse spheres (6 of them across the 60 mm box)
    const ShearResult ok = run(small_case());
    EXPECT_GT(ok.summary.lowest_lid_height_m * 1e3, 12.7);
    ASSERT_EQ(ok.summary.warnings.size(), 1u) << ::testing::PrintToString(ok.summary.warnings);
    EXPECT_NE(ok.summary.warnings[0].find("6 of the largest spheres wide"), std::string::npos) << ok.summary.warnings[0];
}

}  // namespace
}  // namespace shearlab

namespace shearlab {
namespace {

// The first point of the curve is the loaded state before any shear: the
// interval means over the servo's hold window, so its lid force lies within
// the load tolerance of the target. (It was all zeros: the interval sums were
// reset and then recorded.)
TEST(ShearSmall, FirstPointIsTheLoadedState) {
    auto d = small_case();
    d["bond"]["enabled"] = false;
    d["protocol"]["max_displacement"] = 0.0005;
    const ShearResult r = run(d);
    ASSERT_GE(r.curve.size(), 2u);
    const CurvePoint& p0 = r.curve.front();
    EXPECT_EQ(p0.displacement, 0.0);
    EXPECT_EQ(p0.time, 0.0);
    EXPECT_EQ(p0.lid_displacement, 0.0);
    // every step of the hold window is within load_tolerance (1 %) of 400 N
    EXPECT_LT(std::abs(p0.normal_force - 400.0), 0.01 * 400.0) << p0.normal_force;
    // the sample presses on the walls: the rings carry real (non-zero) reactions
    EXPECT_NE(p0.lower_ring_force, 0.0);
    EXPECT_NE(p0.shear_force, 0.0);
}

}  // namespace
}  // namespace shearlab

namespace shearlab {
namespace {

// The sample's horizontal force balance at every recorded point: the walls are
// the only horizontal forces on it (gravity is vertical, bonds and contacts
// between particles cancel in pairs), so over an interval of length T
//   mean(ring + lid - lower - bottom) = (P_x(end) - P_x(start)) / T,
// P_x the sample's x momentum. No particle moves much faster than the ring
// (v), so |P_x| <= M v and the momentum changes by at most 2 M v: the
// tolerance is 2 M v / T (M the sample mass; ~2.5 N here, against forces of
// 100-200 N). Point 0 is the loaded sample at rest, over the hold window.
// A dropped term or a flipped sign of ring, lid, lower ring or bottom breaks
// it, for both box shapes (each term is checked to be larger than the tolerance
// somewhere, so that dropping it cannot pass).
void expect_horizontal_balance(const ShearResult& r, const nlohmann::json& d) {
    const double m = r.summary.sample_mass_kg;
    const double v = d["protocol"]["shear_speed"].get<double>();
    const double hold = d["protocol"]["load_hold_time"].get<double>();
    ASSERT_GT(m, 0.0);
    ASSERT_GE(r.curve.size(), 3u);
    double lid_max = 0.0, lower_max = 0.0, bottom_max = 0.0, tol_max = 0.0;
    for (std::size_t i = 0; i < r.curve.size(); ++i) {
        const CurvePoint& p = r.curve[i];
        const double t = i == 0 ? hold : p.time - r.curve[i - 1].time;
        ASSERT_GT(t, 0.0) << i;
        const double tol = 2.0 * m * v / t;
        tol_max = std::max(tol_max, tol);
        EXPECT_EQ(p.shear_force, p.ring_shear_force + p.lid_shear_force) << i;  // the load cell
        EXPECT_NEAR(p.ring_shear_force + p.lid_shear_force - p.lower_ring_force - p.bottom_shear_force, 0.0, tol)
            << "point " << i << ": ring " << p.ring_shear_force << ", lid " << p.lid_shear_force << ", lower "
            << p.lower_ring_force << ", bottom " << p.bottom_shear_force << " N";
        lid_max = std::max(lid_max, std::abs(p.lid_shear_force));
        lower_max = std::max(lower_max, std::abs(p.lower_ring_force));
        bottom_max = std::max(bottom_max, std::abs(p.bottom_shear_force));
    }
    EXPECT_GT(lid_max, 2.0 * tol_max);
    EXPECT_GT(lower_max, 2.0 * tol_max);
    EXPECT_GT(bottom_max, 2.0 * tol_max);
}

TEST(ShearSmall, HorizontalForceBalanceRingBox) {
    auto d = small_case();
    d["bond"]["enabled"] = false;
    d["protocol"]["max_displacement"] = 0.002;
    expect_horizontal_balance(run(d), d);
}

TEST(ShearSmall, HorizontalForceBalanceSquareBox) {
    auto d = small_case();
    d["bond"]["enabled"] = false;
    d["box"]["shape"] = "square";
    const ShearResult r = run(d);
    expect_horizontal_balance(r, d);
    const double ratio = peak(r) / 400.0;  // same bounds and reason as the ring box
    EXPECT_GT(ratio, 0.2);
    EXPECT_LT(ratio, 1.0);
    EXPECT_EQ(r.summary.particles_lost, 0u);
}

}  // namespace
}  // namespace shearlab

namespace shearlab {
namespace {

// The engine promises the same bits for any thread count; the shear stage
// (servo, interval sums, bonds, removals, the boundary split) must keep that
// promise. Its threshold is lowered so that 75 spheres take the threaded path
// while shearing (by default a system this small runs serially and the
// comparison would be empty; loading stays serial, it is ~25,000 steps).
TEST(ShearSmall, TwoThreadsGiveTheBitsOfOne) {
    auto d = small_case();  // bonded
    d["protocol"]["max_displacement"] = 0.0005;
    const ShearCase c = read_shear_case(d, "small_case.json");
    ShearRunOptions o;
    o.quiet = true;
    o.shear_parallel_threshold = 0;
    o.threads = 1;
    const ShearResult one = run_direct_shear(c, o);
    o.threads = 2;
    const ShearResult two = run_direct_shear(c, o);
    ASSERT_EQ(one.curve.size(), two.curve.size());
    for (std::size_t i = 0; i < one.curve.size(); ++i) {
        const CurvePoint &a = one.curve[i], &b = two.curve[i];
        EXPECT_EQ(a.shear_force, b.shear_force) << i;
        EXPECT_EQ(a.ring_shear_force, b.ring_shear_force) << i;
        EXPECT_EQ(a.lid_shear_force, b.lid_shear_force) << i;
        EXPECT_EQ(a.lower_ring_force, b.lower_ring_force) << i;
        EXPECT_EQ(a.bottom_shear_force, b.bottom_shear_force) << i;
        EXPECT_EQ(a.normal_force, b.normal_force) << i;
        EXPECT_EQ(a.lid_tilt_moment, b.lid_tilt_moment) << i;
        EXPECT_EQ(a.lid_displacement, b.lid_displacement) << i;
        EXPECT_EQ(a.bonds_broken, b.bonds_broken) << i;
    }
    EXPECT_EQ(one.summary.steps, two.summary.steps);
    EXPECT_EQ(two.summary.threads, 2);
}

}  // namespace
}  // namespace shearlab

namespace shearlab {
namespace {

bool has_warning(const ShearResult& r, const std::string& part) {
    for (const std::string& w : r.summary.warnings)
        if (w.find(part) != std::string::npos) return true;
    return false;
}

// A finished run whose curve is not the test the case asked for says so in
// its warnings (summary.json): every bond broken before the shearing, a time
// step above half the Rayleigh step, the servo off the normal load by more
// than 5 %, an overlap above 0.65 of the smaller radius. The small case as it
// is carries none of them.
TEST(ShearSmall, WarnsWhereTheCurveIsNotTheTestAskedFor) {
    auto weak = small_case();
    weak["bond"]["normal_strength"] = 1e2;  // Pa: every bond breaks under the 400 N load
    weak["bond"]["shear_strength"] = 1e2;
    weak["protocol"]["max_displacement"] = 0.0005;
    const ShearResult w = run(weak);
    EXPECT_EQ(w.curve.front().bonds_intact, 0.0);
    EXPECT_TRUE(has_warning(w, "bonds broke before the shearing")) << w.summary.warnings.size();

    auto stiff = small_case();
    stiff["material"]["shear_modulus"] = 3e8;  // the 2e-5 s step is then ~0.59 of the Rayleigh step
    stiff["bond"]["enabled"] = false;
    stiff["protocol"]["max_displacement"] = 0.0005;
    const ShearResult s = run(stiff);
    EXPECT_GT(s.summary.time_step.fraction, 0.5);
    EXPECT_TRUE(has_warning(s, "of the Rayleigh step of the smallest sphere"));
    EXPECT_FALSE(has_warning(s, "bonds broke"));

    auto fast = small_case();
    fast["bond"]["enabled"] = false;
    fast["protocol"]["shear_speed"] = 1.0;  // m/s: the servo cannot follow the dilating bed
    fast["protocol"]["max_displacement"] = 0.002;
    const ShearResult f = run(fast);
    EXPECT_GT(f.summary.normal_force_max_deviation, 0.05);
    EXPECT_TRUE(has_warning(f, "departed from the normal load"));
    EXPECT_FALSE(has_warning(f, "velocity cap"));  // the cap follows the shear speed: the lid is too slow, not capped

    auto capped = small_case();
    capped["bond"]["enabled"] = false;
    capped["protocol"]["max_displacement"] = 0.002;
    capped["protocol"]["servo"] = {{"max_velocity", 2e-4}};  // m/s: the lid cannot follow the dilating bed
    const ShearResult cp = run(capped);
    EXPECT_TRUE(has_warning(cp, "the lid moved at its velocity cap of 0.0002 m/s")) << cp.summary.warnings.size();

    auto soft = small_case();
    soft["material"]["shear_modulus"] = 1e6;  // Pa: two spheres overlap by ~0.8 of a radius under 400 N
    soft["bond"]["enabled"] = false;
    soft["protocol"]["max_displacement"] = 0.0005;
    const ShearResult o = run(soft);
    EXPECT_GT(o.summary.checks.largest_overlap_ratio, 0.65);
    EXPECT_TRUE(has_warning(o, "too soft for this load"));
}

// What the summary says when the curve is not the test the case means: one
// run of the small sample for each warning (0.2-0.5 s each), each warning
// found by its words, and absent from the default small case (the test above).
bool warns(const ShearResult& r, const std::string& words) {
    for (const std::string& w : r.summary.warnings)
        if (w.find(words) != std::string::npos) return true;
    return false;
}

TEST(ShearSmall, WarningsNameWhatTheCurveIsNot) {
    const ShearResult plain = run(small_case());
    for (const char* words : {"wider than the smaller sphere", "bonds carried at most", "broke before the shearing",
                              "left the box"})
        EXPECT_FALSE(warns(plain, words)) << words;
    {  // bonds of 6 mm on spheres of 4-5 mm
        auto d = small_case();
        d["bond"]["radius"] = 6e-3;
        const ShearResult r = run(d);
        EXPECT_TRUE(warns(r, std::to_string(r.summary.bonds.total) + " of the " + std::to_string(r.summary.bonds.total) +
                                 " bonds are wider than the smaller sphere"))
            << ::testing::PrintToString(r.summary.warnings);
    }
    {  // bonds of 1 Pa/m: installed, intact, and carrying nothing
        auto d = small_case();
        d["bond"]["normal_stiffness"] = 1.0;
        d["bond"]["shear_stiffness"] = 1.0;
        const ShearResult r = run(d);
        EXPECT_EQ(r.summary.bonds.broken, 0u);
        EXPECT_TRUE(warns(r, "bonds carried at most")) << ::testing::PrintToString(r.summary.warnings);
    }
    {  // strengths of 3 kPa: all but one or two bonds break under the load alone
        auto d = small_case();
        d["bond"]["normal_strength"] = 3e3;
        d["bond"]["shear_strength"] = 3e3;
        const ShearResult r = run(d);
        ASSERT_GT(r.curve.front().bonds_intact, 0);  // not every one: the partial warning
        EXPECT_TRUE(warns(r, "bonds broke before the shearing (under the normal load): the curve is nearly"))
            << ::testing::PrintToString(r.summary.warnings);
    }
    {  // a 9.5 mm gap between the rings lets 8-10 mm spheres out
        auto d = small_case();
        d["bond"]["enabled"] = false;
        d["box"]["gap"] = 0.0095;
        d["box"]["allow_leaky_gap"] = true;
        d["sample"]["height"] = 0.045;
        d["box"]["upper_ring_height"] = 0.045;
        const ShearResult r = run(d);
        ASSERT_GT(r.summary.particles_lost, 0u);
        EXPECT_TRUE(warns(r, std::to_string(r.summary.particles_lost) + " of the " +
                                 std::to_string(r.summary.particles_in_packing) + " particles left the box"))
            << ::testing::PrintToString(r.summary.warnings);
    }
}

}  // namespace
}  // namespace shearlab
