// Neighbour search and history transfer (core/neighbor_grid.hpp):
//   * the linked-cell Verlet half list equals a brute-force O(N^2) list for
//     random packings, open and periodic in x, y; partner lists sorted; reverse
//     incidence correct; independent of the thread count;
//   * match_pairs maps every surviving pair to its old index;
//   * contact history survives rebuilds: a run with a tiny skin (hundreds of
//     rebuilds) equals a run whose skin is so large it never rebuilds.
// The list criterion is |dx| < r_i + r_j + skin with dx the minimum image; the
// brute force below evaluates the same expression, so the comparison is exact.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <map>
#include <sstream>
#include <string>
#include <random>
#include <utility>
#include <vector>

#include "contact/registry.hpp"
#include "core/neighbor_grid.hpp"
#include "core/exec/parallel.hpp"
#include "core/simulation.hpp"

namespace shearlab {
namespace {

// Sets the OpenMP thread count for a scope.
class ThreadGuard {
public:
    explicit ThreadGuard(int n) : saved_(thread_count()) { set_thread_count(n); }
    ~ThreadGuard() { set_thread_count(saved_); }
    ThreadGuard(const ThreadGuard&) = delete;
    ThreadGuard& operator=(const ThreadGuard&) = delete;

private:
    int saved_;
};

Particles random_particles(int n, const Vec3& lo, const Vec3& hi, double r_min, double r_max, unsigned seed) {
    std::mt19937_64 rng(seed);
    std::uniform_real_distribution<double> u(0.0, 1.0);
    Particles p;
    for (int i = 0; i < n; ++i) {
        const Vec3 x(lo.x() + u(rng) * (hi.x() - lo.x()), lo.y() + u(rng) * (hi.y() - lo.y()),
                     lo.z() + u(rng) * (hi.z() - lo.z()));
        p.add(i, 0, r_min + u(rng) * (r_max - r_min), 1800.0, x);
    }
    return p;
}

std::vector<std::vector<int>> brute_force(const Particles& p, const Domain& d, double skin) {
    const int n = static_cast<int>(p.size());
    std::vector<std::vector<int>> out(static_cast<std::size_t>(n));
    for (int i = 0; i < n; ++i)
        for (int j = i + 1; j < n; ++j) {
            const auto ui = static_cast<std::size_t>(i), uj = static_cast<std::size_t>(j);
            if (!p.active[ui] || !p.active[uj]) continue;
            Vec3 dx = p.x[ui] - p.x[uj];
            if (d.any_periodic()) dx = d.min_image(dx);
            const double cut = p.radius[ui] + p.radius[uj] + skin;
            if (dx.squaredNorm() < cut * cut) out[ui].push_back(j);
        }
    return out;
}

void expect_list_matches(const PairList& l, const Particles& p, const Domain& d, double skin) {
    const auto ref = brute_force(p, d, skin);
    const std::size_t n = p.size();
    ASSERT_EQ(l.particles(), n);
    ASSERT_EQ(l.first.front(), 0);
    std::size_t total = 0;
    for (std::size_t i = 0; i < n; ++i) {
        const std::vector<int> got(l.partner.begin() + l.first[i], l.partner.begin() + l.first[i + 1]);
        EXPECT_EQ(got, ref[i]) << "partners of particle " << i;  // same set and sorted ascending
        for (int k = l.first[i]; k < l.first[i + 1]; ++k) EXPECT_EQ(l.owner[static_cast<std::size_t>(k)], int(i));
        total += ref[i].size();
    }
    ASSERT_EQ(l.size(), total);
    ASSERT_EQ(l.owner.size(), total);
    // reverse incidence: the pairs where particle j is the partner, ascending
    ASSERT_EQ(l.jfirst.size(), n + 1);
    ASSERT_EQ(l.jpair.size(), total);
    for (std::size_t j = 0; j < n; ++j) {
        std::vector<int> want;
        for (std::size_t k = 0; k < l.size(); ++k)
            if (l.partner[k] == int(j)) want.push_back(int(k));
        const std::vector<int> got(l.jpair.begin() + l.jfirst[j], l.jpair.begin() + l.jfirst[j + 1]);
        EXPECT_EQ(got, want) << "reverse incidence of particle " << j;
    }
}

TEST(NeighborGrid, HalfListEqualsBruteForceOpenBox) {
    const Particles p = random_particles(500, Vec3(-0.01, 0.0, 0.0), Vec3(0.02, 0.015, 0.03), 0.5e-3, 1.5e-3, 7);
    Domain d;  // open: bounds unused
    for (double skin : {1e-5, 3e-4, 2e-3}) {
        NeighborGrid grid;
        PairList l;
        grid.build(p, d, skin, l);
        SCOPED_TRACE(skin);
        expect_list_matches(l, p, d, skin);
        EXPECT_GT(l.size(), 100u);
    }
}

TEST(NeighborGrid, HalfListEqualsBruteForcePeriodicXY) {
    Domain d;
    d.lo = Vec3(-0.01, -0.005, 0.0);
    d.hi = Vec3(0.012, 0.015, 0.02);
    d.periodic = {true, true, false};
    Particles p = random_particles(600, d.lo, d.hi, 0.5e-3, 1.2e-3, 11);
    // particles right at the periodic faces and corners, whose partners are all images
    p.add(600, 0, 1e-3, 1800.0, Vec3(d.lo.x(), d.lo.y(), 0.01));
    p.add(601, 0, 1e-3, 1800.0, Vec3(d.hi.x() - 1e-9, d.hi.y() - 1e-9, 0.01));
    p.add(602, 0, 1e-3, 1800.0, Vec3(d.hi.x() - 1e-4, 0.0, 0.005));
    for (double skin : {1e-5, 5e-4}) {
        NeighborGrid grid;
        PairList l;
        grid.build(p, d, skin, l);
        SCOPED_TRACE(skin);
        expect_list_matches(l, p, d, skin);
    }
    // the corner particles see each other through both periodic faces
    NeighborGrid grid;
    PairList l;
    grid.build(p, d, 1e-5, l);
    bool corner_pair = false;
    for (int k = l.first[600]; k < l.first[601]; ++k) corner_pair |= l.partner[static_cast<std::size_t>(k)] == 601;
    EXPECT_TRUE(corner_pair);
}

TEST(NeighborGrid, InactiveAndDegenerateLayouts) {
    // all particles on a line (one cell across two axes), some inactive
    Particles p;
    for (int i = 0; i < 60; ++i) p.add(i, 0, 1e-3, 1800.0, Vec3(1.9e-3 * i, 0.0, 0.0));
    for (int i = 0; i < 60; i += 7) p.active[static_cast<std::size_t>(i)] = 0;
    Domain d;
    NeighborGrid grid;
    PairList l;
    grid.build(p, d, 1e-4, l);
    expect_list_matches(l, p, d, 1e-4);
    for (std::size_t k = 0; k < l.size(); ++k) {
        EXPECT_TRUE(p.active[static_cast<std::size_t>(l.owner[k])]);
        EXPECT_TRUE(p.active[static_cast<std::size_t>(l.partner[k])]);
    }
}

TEST(NeighborGrid, PeriodicBoxShorterThanThreeCellsIsRefused) {
    Domain d;
    d.lo = Vec3::Zero();
    d.hi = Vec3(5e-3, 0.05, 0.05);
    d.periodic = {true, false, false};
    const Particles p = random_particles(20, d.lo, d.hi, 1e-3, 1e-3, 3);
    NeighborGrid grid;
    PairList l;
    EXPECT_THROW(grid.build(p, d, 1e-4, l), std::invalid_argument);
}

TEST(NeighborGrid, ListDoesNotDependOnThreadCount) {
    Domain d;
    d.lo = Vec3::Zero();
    d.hi = Vec3(0.02, 0.02, 0.02);
    d.periodic = {true, true, false};
    const Particles p = random_particles(2000, d.lo, d.hi, 0.4e-3, 0.8e-3, 5);
    PairList l1, l2;
    {
        const ThreadGuard t(1);
        NeighborGrid().build(p, d, 2e-4, l1);
    }
    {
        const ThreadGuard t(2);
        NeighborGrid().build(p, d, 2e-4, l2);
    }
    EXPECT_EQ(l1.first, l2.first);
    EXPECT_EQ(l1.partner, l2.partner);
    EXPECT_EQ(l1.owner, l2.owner);
    EXPECT_EQ(l1.jfirst, l2.jfirst);
    EXPECT_EQ(l1.jpair, l2.jpair);
}

// match_pairs against a map keyed by (i, j).
void expect_match(const PairList& old_list, const PairList& now) {
    std::map<std::pair<int, int>, int> old_of;
    for (std::size_t k = 0; k < old_list.size(); ++k) old_of[{old_list.owner[k], old_list.partner[k]}] = int(k);
    std::vector<int> map;
    match_pairs(old_list, now, map);
    ASSERT_EQ(map.size(), now.size());
    std::size_t kept = 0;
    for (std::size_t k = 0; k < now.size(); ++k) {
        const auto it = old_of.find({now.owner[k], now.partner[k]});
        const int want = it == old_of.end() ? -1 : it->second;
        EXPECT_EQ(map[k], want) << "pair " << now.owner[k] << "-" << now.partner[k];
        kept += want >= 0;
    }
    EXPECT_GT(kept, 0u);
    EXPECT_LT(kept, now.size());  // some pairs are new
}

TEST(MatchPairs, MapsEverySurvivingPairToItsOldIndex) {
    Domain d;
    d.lo = Vec3::Zero();
    d.hi = Vec3(0.015, 0.015, 0.015);
    d.periodic = {true, true, false};
    Particles p = random_particles(400, d.lo, d.hi, 0.5e-3, 1e-3, 17);
    PairList old_list, now;
    NeighborGrid grid;
    grid.build(p, d, 3e-4, old_list);
    std::mt19937_64 rng(3);
    std::normal_distribution<double> g(0.0, 4e-4);
    for (auto& x : p.x) x = d.wrap(x + Vec3(g(rng), g(rng), g(rng)));
    grid.build(p, d, 3e-4, now);
    expect_match(old_list, now);
    // more particles now than in the old list (particles inserted at the end)
    for (int i = 0; i < 50; ++i) p.add(400 + i, 0, 0.7e-3, 1800.0, d.wrap(Vec3(3e-4 * i, 1e-3 * i, 0.007)));
    PairList grown;
    grid.build(p, d, 3e-4, grown);
    expect_match(now, grown);
    // from an empty list (start of a run): everything is new
    std::vector<int> map;
    match_pairs(PairList{}, grown, map);
    for (int m : map) EXPECT_EQ(m, -1);
}

// ---------------------------------------------------------------- history across rebuilds
// Fixed (kinematically driven) spheres: a tilted chain of three, pressed
// together and translating with a common velocity, spinning with time-varying
// prescribed angular velocities so the Mindlin springs load, slide and unload;
// a fourth sphere grazes the middle one so a contact is born and dies between
// rebuilds. The relative kinematics do not depend on the neighbour list, so the
// contact forces must not either.
struct Trace {
    std::vector<Vec3> f, t;
    std::vector<Vec3> springs;
    std::size_t rebuilds = 0;
    std::size_t max_contacts = 0;
};

Trace run_chain(double skin, bool periodic) {
    Simulation sim;
    const int m = sim.materials.add(Material{"soil", 1.488e7, 0.25, 1800.0});
    InteractionProps ip;
    ip.restitution = 0.5;
    ip.friction = 0.3;
    ip.rolling_friction = 0.05;
    sim.materials.set_interaction(m, m, ip);
    sim.set_contact_model(make_contact_model(LawSpec{"hertz", "mindlin", "epsd"}));
    const double r = 1e-3, delta = 1e-5;
    const Vec3 axis = Vec3(0.3, 0.0, 1.0).normalized();
    const Vec3 x0(periodic ? 15.5e-3 : 6.5e-3, 0.0, 0.0);
    const Vec3 V(0.1, 0.05, 0.0);
    for (int k = 0; k < 3; ++k) sim.particles.add(k, m, r, 1800.0, x0 + k * (2.0 * r - delta) * axis, V);
    // grazing sphere: passes the middle one at closest distance 2r - 5e-6
    const Vec3 side = axis.cross(Vec3::UnitY()).normalized();
    sim.particles.add(3, m, r, 1800.0, sim.particles.x[1] + (2.0 * r - 5e-6) * side - 2.5e-4 * Vec3::UnitY(),
                      V + Vec3(0.0, 0.05, 0.0));
    for (auto& f : sim.particles.fixed) f = 1;
    if (periodic) {
        // L = 16 mm >= 3 cells of 2 r + skin for the largest skin (3 mm); the
        // chain starts across x = hi and sphere 0 crosses it during the run
        sim.domain.lo = Vec3(0.0, -0.02, -0.02);
        sim.domain.hi = Vec3(0.016, 0.02, 0.02);
        sim.domain.periodic = {true, false, false};
    }
    sim.skin = skin;
    sim.set_time_step(5e-6);
    sim.add_controller([](Simulation& s) {
        const double t = s.time(), w0 = 10.0, period = 4e-3;  // slip at |xi| ~ 2 um
        s.particles.omega[0] = Vec3(0.0, w0 * std::sin(2.0 * k_pi * t / period), 0.0);
        s.particles.omega[1] = Vec3(-0.7 * w0 * std::cos(2.0 * k_pi * t / period), 0.0, 0.5 * w0);
        s.particles.omega[2] = Vec3(0.0, -w0 * std::sin(2.0 * k_pi * t / (0.7 * period)), 0.0);
        s.particles.omega[3] = Vec3(w0, 0.0, 0.0);
    }, Simulation::ControllerReach::free_particles);  // sets the particles' motion
    sim.contact_model().record_contacts(true);
    sim.initialize();
    Trace tr;
    for (int s = 0; s < 2000; ++s) {
        sim.step();
        if (s % 10 != 9) continue;
        for (std::size_t i = 0; i < sim.particles.size(); ++i) {
            tr.f.push_back(sim.particles.f[i]);
            tr.t.push_back(sim.particles.torque[i]);
        }
        // springs of the 3 chain contacts and the grazing one, in a fixed slot order
        std::vector<Vec3> slot(4, Vec3::Zero());
        std::size_t n = 0;
        sim.contact_model().for_each_contact(sim.pair_list(), [&](const ContactRecord& c) {
            ++n;
            if (c.j < 0) return;
            const int lo = std::min(c.i, c.j), hi = std::max(c.i, c.j);
            const int k = lo == 0 ? 0 : (lo == 1 && hi == 2) ? 1 : (lo == 1 && hi == 3) ? 2 : 3;
            slot[static_cast<std::size_t>(k)] = c.tangential_spring;
        });
        tr.max_contacts = std::max(tr.max_contacts, n);
        tr.springs.insert(tr.springs.end(), slot.begin(), slot.end());
    }
    tr.rebuilds = sim.rebuilds();
    return tr;
}

// Returns the largest difference relative to the largest value, per field.
double compare_traces(const Trace& a, const Trace& b) {
    EXPECT_EQ(a.f.size(), b.f.size());
    EXPECT_EQ(a.springs.size(), b.springs.size());
    auto rel = [](const std::vector<Vec3>& x, const std::vector<Vec3>& y) {
        double scale = 0.0, diff = 0.0;
        for (std::size_t k = 0; k < x.size() && k < y.size(); ++k) {
            scale = std::max(scale, x[k].norm());
            diff = std::max(diff, (x[k] - y[k]).norm());
        }
        EXPECT_GT(scale, 0.0);
        return diff / scale;
    };
    return std::max({rel(a.f, b.f), rel(a.t, b.t), rel(a.springs, b.springs)});
}

TEST(NeighborGrid, ContactHistorySurvivesRebuilds) {
    // total travel |V| T = 1.1 mm: a 3 mm skin never triggers a rebuild, a
    // 10 um skin triggers one every ~9 steps.
    // Positions are never touched by a rebuild in an open box, so the two runs
    // must agree bit for bit.
    const ThreadGuard one(1);  // a 4-particle run gains nothing from threads
    const Trace many = run_chain(1e-5, false), none = run_chain(3e-3, false);
    EXPECT_EQ(none.rebuilds, 1u);
    EXPECT_GT(many.rebuilds, 150u);
    EXPECT_EQ(many.max_contacts, 3u);  // the chain plus the grazing contact
    EXPECT_EQ(compare_traces(many, none), 0.0);
}

TEST(NeighborGrid, ContactHistorySurvivesRebuildsAcrossPeriodicFaces) {
    // x is periodic: the chain (tilted along x) straddles the face, and sphere 0
    // crosses it only in the run that rebuilds (and wraps); the other run
    // works through the minimum image. Wrapped coordinates round differently
    // and x += v dt then accumulates rounding in coordinates of different size:
    // up to 2000 steps x ulp(16 mm)/2 = 3.5e-15 m, i.e. 3.5e-10 of the 10 um
    // overlap (measured 1e-11), hence 1e-9 rather than bit equality. A lost
    // history would differ by O(1).
    const ThreadGuard one(1);
    const Trace many = run_chain(1e-5, true), none = run_chain(3e-3, true);
    EXPECT_EQ(none.rebuilds, 1u);
    EXPECT_GT(many.rebuilds, 150u);
    const double diff = compare_traces(many, none);
    {
        std::ostringstream os;
        os << diff;
        RecordProperty("max_relative_difference", os.str());
    }
    EXPECT_LT(diff, 1e-9);
}

}  // namespace
}  // namespace shearlab
