// The force loop's contact selection (contact/pair_kernel.hpp): the listed
// pairs of a run of rows are tested in one branch-free loop that keeps the
// touching ones and lists the contacts that ended. These tests check that the
// kept pairs are exactly the touching pairs (against a brute-force search),
// that each gets the Hertz force of its own separation (so the compaction
// hands every lane its own pair), and that a contact that ends loses its
// tangential history before it can touch again.
#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <set>
#include <utility>

#include "contact/pair_input.hpp"
#include "contact/registry.hpp"
#include "core/exec/parallel.hpp"
#include "core/simulation.hpp"

namespace shearlab {
namespace {

const Material k_soil{"soil", 1.488e7, 0.25, 1800.0};

Simulation one_material_free_space(bool periodic) {
    Simulation sim;
    const int m = sim.materials.add(k_soil);
    InteractionProps ip;
    ip.restitution = 0.5;
    ip.friction = 0.5;
    sim.materials.set_interaction(m, m, ip);
    sim.set_contact_model(make_contact_model(LawSpec{}));
    sim.gravity = Vec3::Zero();
    sim.skin = 0.4e-3;
    if (periodic) {
        sim.domain.lo = Vec3(0, 0, 0);
        sim.domain.hi = Vec3(0.03, 0.03, 0.03);
        sim.domain.periodic = {true, true, false};
    }
    return sim;
}

// x_i - x_j at its minimum image on the periodic axes.
Vec3 min_image(const Simulation& sim, Vec3 d) {
    for (int a = 0; a < 3; ++a) {
        if (!sim.domain.periodic[static_cast<std::size_t>(a)]) continue;
        const double L = sim.domain.hi[a] - sim.domain.lo[a];
        d[a] -= L * std::round(d[a] / L);
    }
    return d;
}

class ContactSelection : public ::testing::TestWithParam<bool> {};

TEST_P(ContactSelection, KeepsExactlyTheTouchingPairsEachWithItsOwnHertzForce) {
    const bool periodic = GetParam();
    Simulation sim = one_material_free_space(periodic);
    // 600 spheres at random in a 30 mm cube (~30 % solid): many listed
    // pairs, about half of them touching, in runs of rows of every length.
    std::mt19937_64 rng(7);
    std::uniform_real_distribution<double> u(0.0, 1.0);
    for (int i = 0; i < 600; ++i) {
        const double r = 1.0e-3 + 0.6e-3 * u(rng);
        sim.particles.add(i, 0, r, k_soil.density, 0.03 * Vec3(u(rng), u(rng), u(rng)));
        sim.particles.fixed.back() = 1;  // at rest where they are: the test is geometric
    }
    sim.set_time_step(1e-7);
    sim.contact_model().record_contacts(true);
    sim.initialize();
    sim.step();

    std::set<std::pair<int, int>> touching;
    const Particles& p = sim.particles;
    for (int i = 0; i < static_cast<int>(p.size()); ++i)
        for (int j = i + 1; j < static_cast<int>(p.size()); ++j) {
            const Vec3 d = min_image(sim, p.x[static_cast<std::size_t>(i)] - p.x[static_cast<std::size_t>(j)]);
            if (d.norm() < p.radius[static_cast<std::size_t>(i)] + p.radius[static_cast<std::size_t>(j)])
                touching.insert({i, j});
        }
    ASSERT_GT(touching.size(), 100u);
    ASSERT_GT(sim.pair_list().size(), touching.size() + 100u) << "the list must also hold pairs that do not touch";

    const double e_star = effective_youngs(k_soil, k_soil);
    std::set<std::pair<int, int>> kept;
    sim.contact_model().for_each_contact(sim.pair_list(), [&](const ContactRecord& r) {
        if (r.j < 0) return;
        kept.insert({std::min(r.i, r.j), std::max(r.i, r.j)});
        // at rest, no history: the force on i is the Hertz force along n = d / |d|
        const auto ui = static_cast<std::size_t>(r.i), uj = static_cast<std::size_t>(r.j);
        const Vec3 d = min_image(sim, p.x[ui] - p.x[uj]);
        const double ri = p.radius[ui], rj = p.radius[uj];
        const double delta = ri + rj - d.norm(), r_eff = ri * rj / (ri + rj);
        const Vec3 want = 4.0 / 3.0 * e_star * std::sqrt(r_eff) * std::pow(delta, 1.5) * d.normalized();
        // tolerance: the lanes combine three divisions into one (a few ulp);
        // delta = r_i + r_j - |d| loses up to |d| / delta ulp more
        const double tol = 1e-12 * (1.0 + d.norm() / delta) * want.norm();
        EXPECT_LE((r.force_on_i - want).norm(), tol) << r.i << "-" << r.j;
    });
    EXPECT_EQ(kept, touching);
    EXPECT_EQ(sim.contact_model().pair_contacts(), touching.size());
}

INSTANTIATE_TEST_SUITE_P(Boxes, ContactSelection, ::testing::Values(false, true),
                         [](const ::testing::TestParamInfo<bool>& i) { return i.param ? "periodic" : "open"; });

// Two spheres whose motion is prescribed: a sticking contact loads the
// tangential spring; then one sphere is moved out of contact and back in one
// step each (within the skin: no neighbour rebuild). Moved apart slowly, the
// Coulomb cap (mu Fn -> 0) would empty the spring anyway; moved at once, only
// the end-of-contact bookkeeping of the force loop clears it.
TEST(ContactHistory, AContactThatEndsLosesItsTangentialHistory) {
    Simulation sim = one_material_free_space(false);
    const double r = 1e-3, dt = 1e-6, vt = 0.01, delta0 = 2e-6;
    sim.particles.add(0, 0, r, k_soil.density, Vec3::Zero());
    sim.particles.add(1, 0, r, k_soil.density, Vec3(0, 0, 2 * r - delta0), Vec3(vt, 0, 0));
    for (auto& fx : sim.particles.fixed) fx = 1;
    sim.set_time_step(dt);
    sim.contact_model().record_contacts(true);
    sim.initialize();
    const auto spring = [&] {
        double s = -1.0;
        sim.contact_model().for_each_contact(sim.pair_list(), [&](const ContactRecord& c) {
            if (c.j >= 0) s = c.tangential_spring.norm();
        });
        return s;  // -1: no contact
    };
    for (int s = 0; s < 20; ++s) sim.step();
    // sticking (mu Fn ~ 8e-4 N against St xi ~ 2e-4 N): 20 increments of vt dt
    const double loaded = spring();
    EXPECT_NEAR(loaded, 20 * vt * dt, 0.05 * 20 * vt * dt);
    const std::size_t builds = sim.rebuilds();
    sim.particles.v[1] = Vec3::Zero();
    sim.particles.x[1].z() += 2 * delta0;  // 2 um apart
    sim.step();
    EXPECT_EQ(sim.contacts(), 0u);
    EXPECT_EQ(spring(), -1.0);
    sim.particles.x[1].z() -= 2 * delta0;  // back to the same overlap
    sim.step();
    ASSERT_EQ(sim.contacts(), 1u);
    EXPECT_EQ(sim.rebuilds(), builds) << "the pair must stay listed: the ended contact, not a rebuild, clears it";
    // a fresh contact at rest: no spring (kept, the old one would still be 2e-7 m)
    EXPECT_LE(spring(), 1e-6 * loaded);
}

// The same on two threads (in run(), the team loop) with the two spheres in
// different blocks: the pair is a cross pair, evaluated by the owner of sphere
// 0 for sphere 0 and again by the other thread, from the history the owner
// published the step before, for sphere 1. The two forces must stay equal and
// opposite while the spring loads (evaluating the second time with no history
// fails here), and the second evaluation must see the cleared history after the
// contact ends (else sphere 1 keeps the old spring's ~2e-4 N).
TEST(ContactHistory, ACrossPairThatEndsLosesTheOtherThreadsHistoryToo) {
    const int saved = thread_count();
    set_thread_count(2);
    Simulation sim = one_material_free_space(false);
    sim.parallel_threshold = 0;
    const double r = 1e-3, dt = 1e-6, vt = 0.01, delta0 = 2e-6;
    sim.particles.add(0, 0, r, k_soil.density, Vec3::Zero());
    sim.particles.add(1, 0, r, k_soil.density, Vec3(0, 0, 2 * r - delta0), Vec3(vt, 0, 0));
    for (auto& fx : sim.particles.fixed) fx = 1;
    sim.set_time_step(dt);
    sim.contact_model().set_thread_shares({0.5, 0.5});
    sim.initialize();
    ASSERT_EQ(sim.contact_model().particle_block(sim.pair_list(), 1, 2).begin, 1) << "the spheres must be in two blocks";
    const auto opposite = [&] { return (sim.particles.f[0] + sim.particles.f[1]).norm(); };
    const auto tangential = [&](int i) {  // the part of f_i across the line of centres
        const Vec3 n = (sim.particles.x[1] - sim.particles.x[0]).normalized();
        const Vec3& f = sim.particles.f[static_cast<std::size_t>(i)];
        return (f - f.dot(n) * n).norm();
    };
    sim.run(20);
    const double loaded = tangential(0);  // the loaded spring
    EXPECT_GT(loaded, 1e-5);
    EXPECT_EQ(opposite(), 0.0);
    sim.particles.v[1] = Vec3::Zero();
    sim.particles.x[1].z() += 2 * delta0;
    sim.run(1);
    EXPECT_EQ(sim.contacts(), 0u);
    sim.particles.x[1].z() -= 2 * delta0;
    sim.run(1);
    ASSERT_EQ(sim.contacts(), 1u);
    EXPECT_LE(tangential(1), 1e-6 * loaded) << "sphere 1 still feels the old spring";
    EXPECT_EQ(opposite(), 0.0);
    set_thread_count(saved);
}

}  // namespace
}  // namespace shearlab
