// Thread invariance (STYLE.md 2.7 item 4, after LAMMPS TEST(PairStyle, omp)):
// the same run with 1 and 2 threads must give BIT-IDENTICAL positions,
// velocities, angular velocities, orientations, forces, torques and wall
// reactions. The runs are small but exercise everything the force loop does:
// a few hundred Hertz-Mindlin spheres with friction and rolling resistance
// colliding and settling in a cylinder under a moving lid, with neighbour
// rebuilds, and the same in a box periodic in x and y.
#include <gtest/gtest.h>

#include <stdexcept>

#include <algorithm>
#include <cstdint>
#include <cstring>
#include <random>
#include <string>
#include <vector>

#include "contact/registry.hpp"
#include "core/exec/parallel.hpp"
#include "core/simulation.hpp"

namespace shearlab {
namespace {

struct Case {
    std::string name;
    LawSpec law;
    bool periodic = false;
    // local damping and one fixed particle: the integration runs particle by
    // particle instead of in vectorised chunks (Simulation::step)
    bool particle_loops = false;
};

struct Snapshot {
    std::vector<Vec3> x, v, w, f, t;
    std::vector<Quat> q;
    std::vector<Vec3> wall_f, wall_t;
    std::vector<int> wall_n;
    std::size_t contacts = 0, rebuilds = 0;
    std::size_t last_contacts = 0;  // at the last step
    std::uint64_t team_steps = 0;
    int threads = 0;
};

// Particles on a jittered lattice (gaps 0.05-0.45 mm) with random velocities
// of up to 0.6 m/s per axis, so that collisions start at once; the lid moves down at 0.5 m/s.
Simulation make_case(const Case& c) {
    Simulation sim;
    const int m = sim.materials.add(Material{"soil", 1.488e7, 0.25, 1800.0});
    const int steel = sim.materials.add(Material{"steel", 7.9e10, 0.3, 7850.0});
    InteractionProps pp;
    pp.restitution = 0.5;
    pp.friction = 0.5;
    pp.rolling_friction = 0.1;
    pp.normal_stiffness = 1e4;  // linear law only, N/m
    pp.tangential_stiffness = 0.8e4;
    InteractionProps pw = pp;
    pw.friction = 0.3;
    sim.materials.set_interaction(m, m, pp);
    sim.materials.set_interaction(m, steel, pw);
    sim.materials.set_interaction(steel, steel, pw);
    sim.set_contact_model(make_contact_model(c.law));
    sim.gravity = Vec3(0, 0, -9.81);
    sim.skin = 0.1e-3;
    std::mt19937_64 rng(42);
    std::uniform_real_distribution<double> u(-1.0, 1.0);
    const double spacing = 2.45e-3, r_lo = 1.0e-3, r_hi = 1.2e-3;
    double top = 0.0;
    int id = 0;
    if (!c.periodic) {
        const double R = 12e-3;
        sim.walls.push_back(make_plane("bottom", steel, Vec3::Zero(), Vec3::UnitZ()));
        sim.walls.push_back(make_cylinder("cylinder", steel, Vec3::Zero(), Vec3::UnitZ(), R, true, -1.0, 1.0));
        for (int k = 0; id < 300; ++k)
            for (int j = -5; j <= 5 && id < 300; ++j)
                for (int i = -5; i <= 5 && id < 300; ++i) {
                    const Vec3 x(i * spacing, j * spacing, 1.3e-3 + k * spacing);
                    if (x.head<2>().norm() > R - 1.3e-3) continue;
                    const double r = 0.5 * (r_lo + r_hi) + 0.5 * (r_hi - r_lo) * u(rng);
                    const Vec3 jitter = 0.15 * (spacing - 2.0 * r) * Vec3(u(rng), u(rng), u(rng));
                    sim.particles.add(id++, m, r, 1800.0, x + jitter, 0.6 * Vec3(u(rng), u(rng), u(rng)),
                                      50.0 * Vec3(u(rng), u(rng), u(rng)));
                    top = std::max(top, x.z() + jitter.z());
                }
    } else {
        const int n_side = 8;
        sim.domain.lo = Vec3(0.0, 0.0, -1e-3);
        sim.domain.hi = Vec3(n_side * spacing, n_side * spacing, 0.1);
        sim.domain.periodic = {true, true, false};
        sim.walls.push_back(make_plane("bottom", steel, Vec3::Zero(), Vec3::UnitZ()));
        for (int k = 0; id < 320; ++k)
            for (int j = 0; j < n_side && id < 320; ++j)
                for (int i = 0; i < n_side && id < 320; ++i) {
                    const Vec3 x((i + 0.5) * spacing, (j + 0.5) * spacing, 1.3e-3 + k * spacing);
                    const double r = 0.5 * (r_lo + r_hi) + 0.5 * (r_hi - r_lo) * u(rng);
                    const Vec3 jitter = 0.15 * (spacing - 2.0 * r) * Vec3(u(rng), u(rng), u(rng));
                    sim.particles.add(id++, m, r, 1800.0, x + jitter, 0.6 * Vec3(u(rng), u(rng), u(rng)),
                                      50.0 * Vec3(u(rng), u(rng), u(rng)));
                    top = std::max(top, x.z() + jitter.z());
                }
    }
    if (c.particle_loops) {
        sim.local_damping = 0.1;
        sim.particles.fixed[7] = 1;  // moves on with its initial velocity
    }
    Wall lid = make_plane("lid", steel, Vec3(0, 0, top + 1.3e-3), -Vec3::UnitZ());
    lid.velocity = Vec3(0.0, 0.0, -0.5);
    sim.walls.push_back(lid);
    sim.set_time_step(5e-6);
    return sim;
}

// `force_parallel` sets Simulation::parallel_threshold to 0 so that a system
// this small really runs the parallel force loop instead of the serial one.
// `shares`: fixed work fractions per thread (empty: the kernel balances them
// from measured times every 100 sweeps, which this run is long enough to see).
// `runs`: if not empty, the steps are taken by Simulation::run in calls of
// these lengths instead of one step() at a time (then `contacts` is the last
// step's count).
Snapshot run_case(const Case& c, int threads, int steps, bool force_parallel = true,
                  const std::vector<double>& shares = {}, const std::vector<int>& runs = {}) {
    const int saved = thread_count();
    set_thread_count(threads);
    Simulation sim = make_case(c);
    if (force_parallel) sim.parallel_threshold = 0;
    if (!shares.empty()) sim.contact_model().set_thread_shares(shares);
    sim.initialize();
    std::size_t max_contacts = 0;
    if (runs.empty()) {
        for (int s = 0; s < steps; ++s) {
            sim.step();
            max_contacts = std::max(max_contacts, sim.contacts());
        }
    } else {
        for (int n : runs) sim.run(static_cast<std::uint64_t>(n));
        max_contacts = sim.contacts();
    }
    Snapshot out;
    out.last_contacts = sim.contacts();
    out.team_steps = sim.team_steps();
    out.threads = thread_count();
    set_thread_count(saved);
    const Particles& p = sim.particles;
    out.x = p.x;
    out.v = p.v;
    out.w = p.omega;
    out.f = p.f;
    out.t = p.torque;
    for (std::size_t i = 0; i < p.size(); ++i) out.q.push_back(p.orientation(i));
    for (const Wall& w : sim.walls) {
        out.wall_f.push_back(w.force);
        out.wall_t.push_back(w.torque);
        out.wall_n.push_back(w.contacts);
    }
    out.contacts = max_contacts;
    out.rebuilds = sim.rebuilds();
    return out;
}

// Bitwise equality, so that -0.0 vs 0.0 or a NaN cannot hide a difference.
template <class T>
bool same_bits(const std::vector<T>& a, const std::vector<T>& b) {
    return a.size() == b.size() && (a.empty() || std::memcmp(a.data(), b.data(), a.size() * sizeof(T)) == 0);
}

template <class T>
std::string first_difference(const std::vector<T>& a, const std::vector<T>& b) {
    for (std::size_t i = 0; i < a.size() && i < b.size(); ++i)
        if (std::memcmp(&a[i], &b[i], sizeof(T)) != 0) return "first difference at index " + std::to_string(i);
    return "sizes " + std::to_string(a.size()) + " vs " + std::to_string(b.size());
}

void expect_bit_identical(const Snapshot& a, const Snapshot& b, bool max_contacts = true) {
    EXPECT_TRUE(same_bits(a.x, b.x)) << "positions: " << first_difference(a.x, b.x);
    EXPECT_TRUE(same_bits(a.v, b.v)) << "velocities: " << first_difference(a.v, b.v);
    EXPECT_TRUE(same_bits(a.w, b.w)) << "angular velocities: " << first_difference(a.w, b.w);
    EXPECT_TRUE(same_bits(a.q, b.q)) << "orientations: " << first_difference(a.q, b.q);
    EXPECT_TRUE(same_bits(a.f, b.f)) << "forces: " << first_difference(a.f, b.f);
    EXPECT_TRUE(same_bits(a.t, b.t)) << "torques: " << first_difference(a.t, b.t);
    EXPECT_TRUE(same_bits(a.wall_f, b.wall_f)) << "wall forces: " << first_difference(a.wall_f, b.wall_f);
    EXPECT_TRUE(same_bits(a.wall_t, b.wall_t)) << "wall torques: " << first_difference(a.wall_t, b.wall_t);
    EXPECT_EQ(a.wall_n, b.wall_n);
    if (max_contacts) {
        EXPECT_EQ(a.contacts, b.contacts);
    }
    EXPECT_EQ(a.last_contacts, b.last_contacts);
    EXPECT_EQ(a.rebuilds, b.rebuilds);
}

class ThreadInvariance : public ::testing::TestWithParam<Case> {};

TEST_P(ThreadInvariance, OneAndTwoThreadsAreBitIdentical) {
    const Case& c = GetParam();
    const int steps = 250;  // 1.25 ms: each step is ~6 barriers, costly on a loaded machine
    const Snapshot one = run_case(c, 1, steps);
    // the run must be non-trivial for the comparison to mean anything
    EXPECT_EQ(one.threads, 1);
    EXPECT_GT(one.contacts, one.x.size() / 6) << "too few contacts to exercise the force loop";
    EXPECT_GE(one.rebuilds, 3u);
    RecordProperty("max_contacts", static_cast<int>(one.contacts));
    RecordProperty("rebuilds", static_cast<int>(one.rebuilds));
    EXPECT_GT(one.wall_f.back().norm(), 0.0) << "the moving lid never touched a particle";
    for (int threads : {2, 3}) {  // 3: a middle block has cross pairs on both sides
        SCOPED_TRACE(std::to_string(threads) + " threads");
        const Snapshot many = run_case(c, threads, steps);
        EXPECT_EQ(many.threads, threads);
        expect_bit_identical(one, many);
    }
    // any partition of the particles gives the same bits (the balancer may move it)
    for (const std::vector<double>& shares : {std::vector<double>{0.2, 0.8}, std::vector<double>{0.85, 0.15}}) {
        SCOPED_TRACE("2 threads, shares " + std::to_string(shares[0]));
        expect_bit_identical(one, run_case(c, 2, steps, true, shares));
    }
    // the serial fast path (below parallel_threshold) on 2 threads must agree too
    SCOPED_TRACE("2 threads, serial path");
    expect_bit_identical(one, run_case(c, 2, steps, false));
}

// Simulation::run on several threads keeps one team for up to 100 steps
// (spin barriers, the closing half kick moved into the next drift pass) and
// leaves it for every neighbour build: the same bits as one step() at a time
// on one thread, whatever the lengths of the run() calls (a call may end in
// the middle of a team region's 100 steps or right after a rebuild).
TEST_P(ThreadInvariance, RunOnATeamGivesTheSameBitsAsSteps) {
    const Case& c = GetParam();
    const int steps = 250;
    const Snapshot one = run_case(c, 1, steps);
    EXPECT_EQ(one.team_steps, 0u);
    ASSERT_GE(one.rebuilds, 3u);  // the team must leave and re-enter for neighbour builds
    for (const std::vector<int>& runs : {std::vector<int>{250}, std::vector<int>{1, 96, 3, 150}}) {
        for (int threads : {2, 3}) {
            SCOPED_TRACE(std::to_string(threads) + " threads, " + std::to_string(runs.size()) + " run() calls");
            const Snapshot many = run_case(c, threads, steps, true, {}, runs);
            EXPECT_EQ(many.team_steps, 250u) << "run() did not take the team path";
            expect_bit_identical(one, many, false);
        }
    }
    SCOPED_TRACE("2 threads, shares 0.3/0.7, run()");
    expect_bit_identical(one, run_case(c, 2, steps, true, {0.3, 0.7}, {250}), false);
    // one thread: run() is step() repeated
    SCOPED_TRACE("1 thread, run()");
    const Snapshot serial_run = run_case(c, 1, steps, true, {}, {250});
    EXPECT_EQ(serial_run.team_steps, 0u);
    expect_bit_identical(one, serial_run, false);
}

// run() with a controller and an observer keeps the team too (the staged
// loop of Simulation::run_team_staged): a servo-like controller that sets the
// lid's speed from its force every step, and an observer that stops the run
// at a step it chooses, on 2 and 3 threads, give the bits of step() called
// as often on one thread; run() returns the steps it ran.
TEST_P(ThreadInvariance, RunWithAControllerAndAnObserverGivesTheSameBits) {
    const Case& c = GetParam();
    const auto go = [&c](int threads, bool use_run, std::uint64_t& ran, std::uint64_t& team) {
        const int saved = thread_count();
        set_thread_count(threads);
        Simulation sim = make_case(c);
        sim.parallel_threshold = 0;
        const std::size_t lid = sim.walls.size() - 1;
        sim.add_controller([lid](Simulation& s) {
            Wall& w = s.walls[lid];
            w.velocity = Vec3(0.0, 0.0, -0.5 + 1e-3 * w.force.z());
        });
        sim.initialize();
        std::uint64_t seen = 0;
        const auto stop_at_211 = [&seen](Simulation& s) {
            ++seen;
            return s.steps() == 211;
        };
        if (use_run) {
            ran = sim.run(96, stop_at_211);
            ran += sim.run(1000, stop_at_211);
        } else {
            for (int k = 0; k < 211; ++k) sim.step();
            ran = 211;
            seen = 211;
        }
        EXPECT_EQ(seen, 211u);
        team = sim.team_steps();
        set_thread_count(saved);
        Snapshot out;
        out.x = sim.particles.x;
        out.v = sim.particles.v;
        out.w = sim.particles.omega;
        out.f = sim.particles.f;
        out.t = sim.particles.torque;
        for (std::size_t i = 0; i < sim.particles.size(); ++i) out.q.push_back(sim.particles.orientation(i));
        for (const Wall& w : sim.walls) {
            out.wall_f.push_back(w.force);
            out.wall_t.push_back(w.torque);
            out.wall_n.push_back(w.contacts);
        }
        out.last_contacts = sim.contacts();
        out.rebuilds = sim.rebuilds();
        return out;
    };
    std::uint64_t ran = 0, team = 0;
    const Snapshot one = go(1, false, ran, team);
    ASSERT_GE(one.rebuilds, 2u);
    for (int threads : {2, 3}) {
        SCOPED_TRACE(std::to_string(threads) + " threads, run() with a controller and an observer");
        const Snapshot many = go(threads, true, ran, team);
        EXPECT_EQ(ran, 211u);
        EXPECT_EQ(team, 211u) << "run() did not keep the team";
        expect_bit_identical(one, many, false);
    }
}

// An exception thrown by a controller or an observer inside run()'s team of
// threads reaches the caller as it does from step() (an exception leaving an
// OpenMP region would end the program): the run stops after that step.
TEST(TeamLoop, AnExceptionFromAControllerOrAnObserverReachesTheCaller) {
    for (int threads : {1, 2}) {
        for (bool in_controller : {true, false}) {
            SCOPED_TRACE(std::to_string(threads) + " thread(s), " + (in_controller ? "controller" : "observer"));
            const int saved = thread_count();
            set_thread_count(threads);
            Simulation sim = make_case(Case{"cylinder", LawSpec{}, false, false});
            sim.parallel_threshold = 0;
            if (in_controller)
                sim.add_controller([](Simulation& s) {
                    if (s.steps() == 57) throw std::runtime_error("controller failed at step 57");
                });
            sim.initialize();
            const auto after = [in_controller](Simulation& s) {
                if (!in_controller && s.steps() == 57) throw std::runtime_error("observer failed at step 57");
                return false;
            };
            try {
                (void)sim.run(200, after);
                ADD_FAILURE() << "run() did not throw";
            } catch (const std::runtime_error& e) {
                EXPECT_NE(std::string(e.what()).find("failed at step 57"), std::string::npos) << e.what();
            }
            EXPECT_LE(sim.steps(), 58u);
            set_thread_count(saved);
        }
    }
}

// Contact records are kept only on request; keeping them changes nothing, and
// what they hold adds up to the wall reactions.
TEST(ContactRecords, AreKeptOnRequestAndDoNotChangeTheRun) {
    const Case c{"cylinder_epsd", LawSpec{"hertz", "mindlin", "epsd"}, false};
    Simulation plain = make_case(c), recorded = make_case(c);
    recorded.contact_model().record_contacts(true);
    plain.initialize();
    recorded.initialize();
    for (int s = 0; s < 100; ++s) {
        plain.step();
        recorded.step();
    }
    EXPECT_TRUE(same_bits(plain.particles.x, recorded.particles.x));
    EXPECT_TRUE(same_bits(plain.particles.f, recorded.particles.f));
    EXPECT_THROW(plain.contact_model().for_each_contact(plain.pair_list(), [](const ContactRecord&) {}),
                 std::logic_error);
    std::size_t n = 0;
    std::vector<Vec3> on_wall(recorded.walls.size(), Vec3::Zero());
    recorded.contact_model().for_each_contact(recorded.pair_list(), [&](const ContactRecord& r) {
        ++n;
        if (r.j < 0) on_wall[static_cast<std::size_t>(-1 - r.j)] -= r.force_on_i;
    });
    EXPECT_EQ(n, recorded.contacts());
    for (std::size_t w = 0; w < recorded.walls.size(); ++w)
        EXPECT_NEAR((on_wall[w] - recorded.walls[w].force).norm(), 0.0, 1e-12 * (1.0 + on_wall[w].norm())) << w;
}

TEST(ThreadShares, BadSharesAreRefused) {
    const Case c{"cylinder_epsd", LawSpec{"hertz", "mindlin", "epsd"}, false};
    Simulation sim = make_case(c);
    EXPECT_THROW(sim.contact_model().set_thread_shares({0.5, -0.5}), std::invalid_argument);
    EXPECT_THROW(sim.contact_model().set_thread_shares({0.3, 0.3}), std::invalid_argument);
    const int saved = thread_count();
    set_thread_count(2);
    sim.parallel_threshold = 0;
    sim.contact_model().set_thread_shares({0.2, 0.3, 0.5});  // valid, but for 3 threads
    EXPECT_THROW(sim.initialize(), std::invalid_argument);
    set_thread_count(saved);
}

INSTANTIATE_TEST_SUITE_P(
    Cases, ThreadInvariance,
    ::testing::Values(Case{"cylinder_epsd", LawSpec{"hertz", "mindlin", "epsd"}, false},
                      Case{"cylinder_constant_torque", LawSpec{"hertz", "mindlin", "constant_torque"}, false},
                      Case{"periodic_epsd", LawSpec{"hertz", "mindlin", "epsd"}, true},
                      Case{"periodic_linear", LawSpec{"linear", "linear", "none"}, true},
                      Case{"cylinder_damped_fixed", LawSpec{"hertz", "mindlin", "epsd"}, false, true}),
    [](const ::testing::TestParamInfo<Case>& param_info) { return param_info.param.name; });

}  // namespace
}  // namespace shearlab
