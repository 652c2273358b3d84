// The batched (SIMD) contact evaluation against the scalar law.
//
// BatchLaw<HertzMindlin> (contact/batch_laws.hpp) calls the same sub-model
// kernels as the scalar law, per lane; what differs is its own contact
// geometry (1/dist, R* and m* from one division), c_t from a loop constant for
// a single material pair, and the assembly of force and torques, which move a
// result by a few ulp (a compiler that fuses multiplies and adds differently
// in the two forms adds a few more). Tolerance: 1e-12 relative to the
// contact's force scale (or to the history length), i.e. ~5000 ulp, far below
// any physical effect and far above that rounding; a wrong sign, a missing
// term or a swapped branch gives O(1) errors. The contacts are random and cover
// sticking, the viscous cap and sliding, zero and non-zero histories, spin
// about the normal, and several material pairs.
//
// Sphere-wall lanes (PairBatch::push_wall / evaluate_walls) are compared with
// wall_geometry + Law::evaluate the same way.
//
// Reproducibility: a contact's result must not depend on its lane, on the
// batch size (unused lanes of the last group) or on its neighbours in the
// batch: compared bit for bit.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <random>
#include <string>
#include <type_traits>
#include <utility>
#include <vector>

#include "contact/contact_law.hpp"
#include "contact/pair_batch.hpp"
#include "core/particles.hpp"

namespace shearlab {
namespace {

struct Contact {
    int i = 0, j = 0, param = 0;
    Vec3 dx;
    TangentialHistory spring;
};

struct Scene {
    Particles p;
    std::vector<HertzMindlin::Params> table;
    std::vector<Contact> contacts;
};

// 2n particles, contact c between particles 2c and 2c+1.
Scene random_scene(int n, unsigned seed, int n_params) {
    std::mt19937_64 rng(seed);
    std::uniform_real_distribution<double> u(0.0, 1.0);
    const auto uvec = [&](double s) { return Vec3(s * (2 * u(rng) - 1), s * (2 * u(rng) - 1), s * (2 * u(rng) - 1)); };
    Scene s;
    for (int q = 0; q < n_params; ++q) {
        InteractionProps ip;
        ip.restitution = q == 0 ? 1.0 : 0.2 + 0.7 * u(rng);  // e = 1: no damping
        ip.friction = q == 1 ? 0.0 : 0.1 + 0.8 * u(rng);
        const Material a{"a", 1e6 + 1e8 * u(rng), 0.1 + 0.35 * u(rng), 1000.0 + 2000.0 * u(rng)};
        const Material b{"b", 1e6 + 1e8 * u(rng), 0.1 + 0.35 * u(rng), 1000.0 + 2000.0 * u(rng)};
        s.table.push_back(HertzMindlin::mix(PairInput{a, b, ip}));
    }
    for (int c = 0; c < n; ++c) {
        const double ri = 1e-3 * (1.0 + 2.0 * u(rng)), rj = 1e-3 * (1.0 + 2.0 * u(rng));
        const double rho = 1500.0 + 1500.0 * u(rng);
        const Vec3 nrm = uvec(1.0).normalized();
        const double overlap = (ri + rj) * std::pow(10.0, -6.0 + 4.5 * u(rng));  // 1e-6 .. 3e-2 of the sum
        Contact k;
        k.i = 2 * c;
        k.j = 2 * c + 1;
        k.param = static_cast<int>(rng() % static_cast<unsigned>(n_params));
        k.dx = (ri + rj - overlap) * nrm;
        // history: zero, small (sticks), or long (slides); partly off the tangent plane
        const int kind = c % 3;
        if (kind == 1) k.spring.spring = uvec(1e-7);
        if (kind == 2) k.spring.spring = uvec(1e-3);
        const Vec3 w_common = (c % 4 == 0) ? Vec3(40.0 * nrm) : Vec3::Zero();  // spin about n
        s.p.add(k.i, 0, ri, rho, Vec3::Zero(), uvec(0.2), uvec(50.0) + w_common);
        s.p.add(k.j, 0, rj, rho, -k.dx, uvec(0.2), uvec(50.0) + w_common);
        s.contacts.push_back(k);
    }
    return s;
}

// The history contact c starts with.
template <class Law>
typename Law::History initial_history(const Scene& s, int c) {
    const Contact& k = s.contacts[static_cast<std::size_t>(c)];
    typename Law::History h{};
    h.tangential = k.spring;
    if constexpr (std::is_same_v<typename Law::RollingT, EpsdRolling>)  // a rolling spring too
        h.rolling.spring = (c % 2 ? 1e-9 : 1e-5) * k.spring.spring.cross(k.dx).normalized();
    return h;
}

template <class Law>
void fill(PairBatch<Law>& b, const Scene& s, const std::vector<int>& order) {
    b.clear();
    for (int c : order) {
        const Contact& k = s.contacts[static_cast<std::size_t>(c)];
        b.push(c, k.i, k.j, k.param, k.dx, k.dx.squaredNorm(), initial_history<Law>(s, c));
    }
}

double rel(const Vec3& a, const Vec3& b, double scale) { return (a - b).norm() / std::max(scale, 1e-300); }

// The law's Params from the scene's Hertz-Mindlin table, with rolling friction mu_r.
template <class Law>
std::vector<typename Law::Params> law_table(const Scene& s, double mu_r) {
    std::vector<typename Law::Params> t;
    for (const auto& h : s.table) {
        typename Law::Params p{};
        p.normal = h.normal;
        p.damping = h.damping;
        p.tangential = h.tangential;
        if constexpr (!std::is_same_v<typename Law::RollingT, NoRolling>) p.rolling.mu_r = mu_r;
        t.push_back(p);
    }
    return t;
}

// One lane against the scalar law's result for the same contact (`n` its
// normal, `lever` its length scale for torques; torque_j is not compared for
// a wall). Returns whether the scalar contact slides (its tangential force
// sits on the Coulomb limit).
template <class Law, class LaneView>
bool expect_lane_matches(const LaneView& got, const ContactForce& want, const typename Law::History& h,
                         const Vec3& n, double lever, double mu, double tol, bool with_torque_j,
                         const std::string& what) {
    const double scale = want.f.norm();
    const double tscale = scale * lever + want.torque_i.norm();
    EXPECT_LE(rel(got.force(), want.f, scale), tol) << what;
    EXPECT_LE(std::abs(got.fn() - want.fn), tol * scale) << what;
    EXPECT_LE(std::abs(got.kn() - want.kn), tol * want.kn) << what;
    EXPECT_LE(rel(got.torque_i(), want.torque_i, tscale), tol) << what;
    if (with_torque_j) {
        EXPECT_LE(rel(got.torque_j(), want.torque_j, tscale), tol) << what;
    }
    typename Law::History gh{};
    got.history(gh);
    EXPECT_LE(rel(gh.tangential.spring, h.tangential.spring, h.tangential.spring.norm()), tol) << what;
    if constexpr (std::is_same_v<typename Law::RollingT, EpsdRolling>) {
        EXPECT_LE(rel(gh.rolling.spring, h.rolling.spring, h.rolling.spring.norm()), tol) << what;
    }
    const Vec3 ft = want.f - want.fn * n;
    return mu > 0.0 && std::abs(ft.norm() - mu * std::max(want.fn, 0.0)) <= 1e-9 * scale;
}

// Every lane of a batch of random contacts against Law::evaluate on the same
// contact; returns {sliding, sticking} counts of the scalar law.
template <class Law>
std::pair<int, int> compare_with_scalar(int n_params, double tol) {
    constexpr double dt = 2e-6;
    const Scene s = random_scene(301, 7u + static_cast<unsigned>(n_params), n_params);
    const auto table = law_table<Law>(s, 0.3);
    std::vector<int> order(s.contacts.size());
    for (std::size_t c = 0; c < order.size(); ++c) order[c] = static_cast<int>(c);
    PairBatch<Law> b;
    fill(b, s, order);
    b.evaluate(s.p, table.data(), n_params == 1 ? 0 : -1, dt);
    int sliding = 0, sticking = 0;
    for (int c : order) {
        const Contact& k = s.contacts[static_cast<std::size_t>(c)];
        const auto i = static_cast<std::size_t>(k.i), j = static_cast<std::size_t>(k.j);
        const ContactGeometry g = pair_geometry(k.dx, k.dx.norm(), s.p.radius[i], s.p.radius[j], s.p.mass[i],
                                                s.p.mass[j], s.p.v[i], s.p.v[j], s.p.omega[i], s.p.omega[j]);
        typename Law::History h = initial_history<Law>(s, c);
        const ContactForce want = Law::evaluate(g, table[static_cast<std::size_t>(k.param)], h, dt);
        const double lever = s.p.radius[i] + s.p.radius[j];
        const double mu = table[static_cast<std::size_t>(k.param)].tangential.mu;
        if (expect_lane_matches<Law>(b.lane(c), want, h, k.dx.normalized(), lever, mu, tol, true,
                                     "contact " + std::to_string(c)))
            ++sliding;
        else ++sticking;
    }
    return {sliding, sticking};
}

// The scene's contacts turned into sphere-wall contacts: particle i against a
// wall along -dx at distance |dx| - r_j from its centre (the same overlap),
// moving with a random velocity. Returns {sliding, sticking} as above.
template <class Law>
std::pair<int, int> compare_walls_with_scalar(int n_params, double tol) {
    constexpr double dt = 2e-6;
    const Scene s = random_scene(203, 11u + static_cast<unsigned>(n_params), n_params);
    const auto table = law_table<Law>(s, 0.3);
    std::mt19937_64 rng(3);
    std::uniform_real_distribution<double> u(-1.0, 1.0);
    std::vector<Vec3> v_wall;
    PairBatch<Law> b;
    for (std::size_t c = 0; c < s.contacts.size(); ++c) {
        const Contact& k = s.contacts[c];
        const double dist = k.dx.norm() - s.p.radius[static_cast<std::size_t>(k.j)];
        v_wall.push_back(c % 5 == 0 ? Vec3::Zero() : Vec3(0.3 * u(rng), 0.3 * u(rng), 0.3 * u(rng)));
        b.push_wall(static_cast<int>(c), k.i, 0, k.param, dist, k.dx.normalized(), v_wall.back(),
                    initial_history<Law>(s, static_cast<int>(c)));
    }
    b.evaluate_walls(s.p, table.data(), n_params == 1 ? 0 : -1, dt);
    int sliding = 0, sticking = 0;
    for (std::size_t c = 0; c < s.contacts.size(); ++c) {
        const Contact& k = s.contacts[c];
        const auto i = static_cast<std::size_t>(k.i);
        const double dist = k.dx.norm() - s.p.radius[static_cast<std::size_t>(k.j)];
        const Vec3 n = k.dx.normalized();
        const ContactGeometry g = wall_geometry(dist, n, s.p.radius[i], s.p.mass[i], s.p.v[i], s.p.omega[i], v_wall[c]);
        typename Law::History h = initial_history<Law>(s, static_cast<int>(c));
        const ContactForce want = Law::evaluate(g, table[static_cast<std::size_t>(k.param)], h, dt);
        const double mu = table[static_cast<std::size_t>(k.param)].tangential.mu;
        if (expect_lane_matches<Law>(b.lane(static_cast<int>(c)), want, h, n, s.p.radius[i], mu, tol, false,
                                     "wall contact " + std::to_string(c)))
            ++sliding;
        else ++sticking;
    }
    return {sliding, sticking};
}

TEST(BatchLaw, HertzMindlinMatchesTheScalarLawOnRandomContacts) {
    for (int n_params : {1, 3}) {
        const auto [sliding, sticking] = compare_with_scalar<HertzMindlin>(n_params, 1e-12);
        EXPECT_GT(sliding, 30);  // both regimes are exercised
        EXPECT_GT(sticking, 30);
    }
}

TEST(BatchLaw, HertzMindlinWithEpsdRollingMatchesTheScalarLaw) {
    using Law = ContactLaw<HertzNormal, MindlinTangential, EpsdRolling>;
    static_assert(BatchLaw<Law>::available);
    for (int n_params : {1, 3}) {
        const auto [sliding, sticking] = compare_with_scalar<Law>(n_params, 1e-12);
        EXPECT_GT(sliding, 30);
        EXPECT_GT(sticking, 30);
    }
}

TEST(BatchLaw, LawWithoutALaneFormIsEvaluatedWithItsScalarCode) {
    using Law = ContactLaw<HertzNormal, MindlinTangential, ConstantTorqueRolling>;
    static_assert(!BatchLaw<Law>::available);
    compare_with_scalar<Law>(3, 1e-14);
}

TEST(BatchLaw, WallLanesMatchTheScalarLawWithWallGeometry) {
    for (int n_params : {1, 3}) {
        const auto [sliding, sticking] = compare_walls_with_scalar<HertzMindlin>(n_params, 1e-12);
        EXPECT_GT(sliding, 20);
        EXPECT_GT(sticking, 20);
        compare_walls_with_scalar<ContactLaw<HertzNormal, MindlinTangential, EpsdRolling>>(n_params, 1e-12);
    }
    // a law without a lane form: its own scalar code with wall_geometry
    compare_walls_with_scalar<ContactLaw<HertzNormal, MindlinTangential, ConstantTorqueRolling>>(3, 1e-14);
}

TEST(BatchLaw, AResultDoesNotDependOnItsLaneOrTheBatchSize) {
    const Scene s = random_scene(40, 5u, 2);
    PairBatch<HertzMindlin> alone, crowd;
    for (int c = 0; c < 40; c += 7) {
        fill(alone, s, {c});
        alone.evaluate(s.p, s.table.data(), -1, 1e-6);
        // the same contact at lane 10 of 13 (last group partly unused), others around it
        std::vector<int> order;
        for (int q = 0; q < 13; ++q) order.push_back(q == 10 ? c : (c + 1 + q) % 40);
        fill(crowd, s, order);
        crowd.evaluate(s.p, s.table.data(), -1, 1e-6);
        const auto a = alone.lane(0), z = crowd.lane(10);
        for (int d = 0; d < 3; ++d) {
            EXPECT_EQ(a.force()[d], z.force()[d]) << c;
            EXPECT_EQ(a.torque_i()[d], z.torque_i()[d]) << c;
            EXPECT_EQ(a.torque_j()[d], z.torque_j()[d]) << c;
        }
        EXPECT_EQ(a.fn(), z.fn());
    }
}

}  // namespace
}  // namespace shearlab
