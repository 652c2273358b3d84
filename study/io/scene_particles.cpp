#include "study/io/scene_particles.hpp"

#include <algorithm>
#include <array>
#include <cstdlib>
#include <functional>
#include <limits>
#include <cmath>
#include <fstream>
#include <random>
#include <sstream>

namespace shearlab {

namespace {

// Above this requested solid fraction RSA cannot succeed (random close packing
// is 0.64 and RSA jams near 0.38), so fail at once instead of searching.
constexpr double k_max_fill_fraction = 0.5;

double sphere_volume(double r) { return 4.0 / 3.0 * k_pi * r * r * r; }

// Uniform double in [0, 1) from the 53 high bits: portable across libraries.
double u01(std::mt19937_64& rng) { return static_cast<double>(rng() >> 11) * 0x1.0p-53; }

double draw_radius(const RadiusSpec& s, std::mt19937_64& rng) {
    switch (s.kind) {
        case RadiusSpec::Kind::constant: return s.min;
        case RadiusSpec::Kind::uniform: return s.min + (s.max - s.min) * u01(rng);
        case RadiusSpec::Kind::discrete: {
            const double u = u01(rng);
            double c = 0.0;
            for (std::size_t i = 0; i < s.values.size(); ++i) {
                c += s.weights[i];
                if (u < c) return s.values[i];
            }
            return s.values.back();
        }
    }
    return s.min;
}

// A uniform hash grid over a bounding box for overlap queries during insertion.
class InsertionGrid {
public:
    InsertionGrid(const Vec3& lo, const Vec3& hi, double cell) : lo_(lo) {
        const double span = (hi - lo).maxCoeff();
        // keep the grid below ~4 M cells: coarser cells stay correct, only slower
        cell_ = std::max(cell, span / 160.0);
        for (int a = 0; a < 3; ++a) n_[a] = std::max(1, static_cast<int>(std::ceil((hi[a] - lo[a]) / cell_)));
        cells_.resize(static_cast<std::size_t>(n_[0]) * static_cast<std::size_t>(n_[1]) *
                      static_cast<std::size_t>(n_[2]));
    }
    void insert(int k, const Vec3& x) { cells_[index(coord(x))].push_back(k); }
    // True if a sphere (x, r) overlaps any inserted sphere of `all`.
    [[nodiscard]] bool overlaps(const Vec3& x, double r, const std::vector<SphereRow>& all) const {
        const auto c = coord(x);
        for (int dz = -1; dz <= 1; ++dz)
            for (int dy = -1; dy <= 1; ++dy)
                for (int dx = -1; dx <= 1; ++dx) {
                    const std::array<int, 3> q{c[0] + dx, c[1] + dy, c[2] + dz};
                    if (q[0] < 0 || q[1] < 0 || q[2] < 0 || q[0] >= n_[0] || q[1] >= n_[1] || q[2] >= n_[2]) continue;
                    for (int k : cells_[index(q)]) {
                        const SphereRow& s = all[static_cast<std::size_t>(k)];
                        const double rs = r + s.radius;
                        if ((s.x - x).squaredNorm() < rs * rs) return true;
                    }
                }
        return false;
    }

private:
    [[nodiscard]] std::array<int, 3> coord(const Vec3& x) const {
        std::array<int, 3> c{};
        for (int a = 0; a < 3; ++a)
            c[static_cast<std::size_t>(a)] =
                std::clamp(static_cast<int>(std::floor((x[a] - lo_[a]) / cell_)), 0, n_[a] - 1);
        return c;
    }
    [[nodiscard]] std::size_t index(const std::array<int, 3>& c) const {
        return (static_cast<std::size_t>(c[2]) * static_cast<std::size_t>(n_[1]) + static_cast<std::size_t>(c[1])) *
                   static_cast<std::size_t>(n_[0]) +
               static_cast<std::size_t>(c[0]);
    }
    Vec3 lo_;
    double cell_ = 1.0;
    int n_[3] = {1, 1, 1};
    std::vector<std::vector<int>> cells_;
};

std::string fmt(double x) {
    std::ostringstream os;
    os.precision(6);
    os << x;
    return os.str();
}

}  // namespace

double RadiusSpec::mean_volume() const {
    switch (kind) {
        case Kind::constant: return sphere_volume(min);
        case Kind::uniform:  // E[4/3 pi R^3] for R uniform in [a, b] = pi (b^4 - a^4) / (3 (b - a))
            if (max == min) return sphere_volume(min);
            return k_pi * (std::pow(max, 4) - std::pow(min, 4)) / (3.0 * (max - min));
        case Kind::discrete: {
            double v = 0.0;
            for (std::size_t i = 0; i < values.size(); ++i) v += weights[i] * sphere_volume(values[i]);
            return v;
        }
    }
    return 0.0;
}

double RegionSpec::volume() const {
    if (kind == Kind::box) return (max - min).prod();
    return k_pi * radius * radius * (zmax - zmin);
}

RadiusSpec read_radius_spec(const JsonReader& r) {
    RadiusSpec s;
    if (r.json().is_number()) {  // shorthand: "radius": 0.002
        s.min = s.max = r.as_number(Range::positive(), "m");
        return s;
    }
    r.require_object();
    const std::string d = r.choice("distribution", {"constant", "uniform", "discrete"});
    if (d == "constant") {
        r.only_keys({"distribution", "value"});
        s.kind = RadiusSpec::Kind::constant;
        s.min = s.max = r.number("value", Range::positive(), "m");
    } else if (d == "uniform") {
        r.only_keys({"distribution", "min", "max"});
        s.kind = RadiusSpec::Kind::uniform;
        s.min = r.number("min", Range::positive(), "m");
        s.max = r.number("max", Range::at_least(s.min), "m");
    } else {
        r.only_keys({"distribution", "values", "weights"});
        s.kind = RadiusSpec::Kind::discrete;
        for (const JsonReader& e : r.array("values", 1)) s.values.push_back(e.as_number(Range::positive(), "m"));
        if (r.has("weights")) {
            const auto w = r.array("weights", 1);
            if (w.size() != s.values.size())
                r.at("weights").fail_expected("an array of " + std::to_string(s.values.size()) +
                                              " weights (one per value)");
            double sum = 0.0;
            for (const JsonReader& e : w) {
                s.weights.push_back(e.as_number(Range::non_negative(), "-"));
                sum += s.weights.back();
            }
            if (!(sum > 0.0)) r.at("weights").fail_expected("weights with a positive sum");
            for (double& x : s.weights) x /= sum;
        } else {
            s.weights.assign(s.values.size(), 1.0 / static_cast<double>(s.values.size()));
        }
        s.min = *std::min_element(s.values.begin(), s.values.end());
        s.max = *std::max_element(s.values.begin(), s.values.end());
    }
    return s;
}

RegionSpec read_region_spec(const JsonReader& r) {
    r.only_keys({"box", "cylinder"});
    RegionSpec s;
    if (r.one_of_keys({"box", "cylinder"}) == "box") {
        const JsonReader b = r.at("box");
        b.only_keys({"min", "max"});
        s.kind = RegionSpec::Kind::box;
        s.min = b.vec3("min", "m");
        s.max = b.vec3("max", "m");
        for (int a = 0; a < 3; ++a)
            if (!(s.max[a] > s.min[a]))
                b.at("max").fail_expected("max > min on every axis (m), min = [" + fmt(s.min[0]) + ", " +
                                          fmt(s.min[1]) + ", " + fmt(s.min[2]) + "]");
    } else {
        const JsonReader c = r.at("cylinder");
        c.only_keys({"centre", "axis", "radius", "zmin", "zmax"});
        s.kind = RegionSpec::Kind::cylinder;
        s.centre = c.vec3("centre", "m");
        (void)c.choice_or("axis", "z", {"z"});  // only z-aligned cylinders for now
        s.radius = c.number("radius", Range::positive(), "m");
        s.zmin = c.number("zmin", Range::any(), "m");
        s.zmax = c.number("zmax", Range::any(), "m");
        if (!(s.zmax > s.zmin)) c.at("zmax").fail_expected("a number > zmin = " + fmt(s.zmin) + " (m)");
    }
    return s;
}

GenerateSpec read_generate_spec(const JsonReader& r) {
    r.only_keys({"material", "radius", "region", "count", "fill_fraction", "seed", "velocity", "max_attempts"});
    GenerateSpec g;
    g.path = r.path();
    g.file = r.file();
    g.material = r.string("material");
    g.radius = read_radius_spec(r.at("radius"));
    g.region = read_region_spec(r.at("region"));
    if (r.one_of_keys({"count", "fill_fraction"}) == "count") g.count = r.integer("count", 1, 100'000'000);
    else g.fill_fraction = r.number("fill_fraction", Range::open_closed(0.0, 1.0), "-");
    g.seed = static_cast<std::uint64_t>(r.integer("seed", 0, std::numeric_limits<std::int64_t>::max()));
    g.velocity = r.vec3_or("velocity", Vec3::Zero(), "m/s");
    g.max_attempts = r.integer_or("max_attempts", g.max_attempts, 1, 100'000'000);
    return g;
}

std::vector<SphereRow> generate_spheres(const GenerateSpec& g, const std::vector<SphereRow>& existing,
                                        const std::vector<Wall>& walls) {
    auto fail = [&](const std::string& what) -> void { throw SpecError(g.file, g.path, what); };
    std::mt19937_64 rng(g.seed);
    const double v_region = g.region.volume();

    // 1. the radii
    std::vector<double> radii;
    if (g.count) {
        radii.reserve(static_cast<std::size_t>(*g.count));
        for (std::int64_t i = 0; i < *g.count; ++i) radii.push_back(draw_radius(g.radius, rng));
    } else {
        const double target = *g.fill_fraction * v_region;
        double v = 0.0;
        while (v < target) {
            radii.push_back(draw_radius(g.radius, rng));
            v += sphere_volume(radii.back());
            if (radii.size() > 100'000'000u) fail("expected a fill_fraction needing at most 1e8 spheres, got more");
        }
    }
    double v_solid = 0.0;
    for (double r : radii) v_solid += sphere_volume(r);
    const double phi = v_solid / v_region;
    if (phi > k_max_fill_fraction)
        fail("expected a region that can hold the requested spheres, got a requested solid fraction of " + fmt(phi) +
             " (" + std::to_string(radii.size()) + " spheres, " + fmt(v_solid) + " m^3 in " + fmt(v_region) +
             " m^3); random insertion cannot exceed about 0.38: enlarge the region or lower count/fill_fraction");
    std::stable_sort(radii.begin(), radii.end(), std::greater<>());

    // 2. the search structure, with the existing spheres near the region
    const double r_max = g.radius.largest();
    Vec3 lo, hi;
    if (g.region.kind == RegionSpec::Kind::box) {
        lo = g.region.min;
        hi = g.region.max;
    } else {
        lo = Vec3(g.region.centre.x() - g.region.radius, g.region.centre.y() - g.region.radius, g.region.zmin);
        hi = Vec3(g.region.centre.x() + g.region.radius, g.region.centre.y() + g.region.radius, g.region.zmax);
    }
    double r_near = r_max;
    for (const SphereRow& s : existing) r_near = std::max(r_near, s.radius);
    const double margin = r_max + r_near;
    std::vector<SphereRow> all;
    InsertionGrid grid(lo - Vec3::Constant(margin), hi + Vec3::Constant(margin), r_max + r_near);
    for (const SphereRow& s : existing) {
        if (((s.x - lo).array() < -margin).any() || ((s.x - hi).array() > margin).any()) continue;
        grid.insert(static_cast<int>(all.size()), s.x);
        all.push_back(s);
    }

    // 3. random sequential insertion, largest first
    auto candidate = [&](double r, Vec3& x) -> bool {
        if (g.region.kind == RegionSpec::Kind::box) {
            for (int a = 0; a < 3; ++a) {
                const double a0 = g.region.min[a] + r, a1 = g.region.max[a] - r;
                if (a1 < a0) return false;
                x[a] = a0 + (a1 - a0) * u01(rng);
            }
        } else {
            const double rho_max = g.region.radius - r, z0 = g.region.zmin + r, z1 = g.region.zmax - r;
            if (rho_max < 0.0 || z1 < z0) return false;
            const double rho = rho_max * std::sqrt(u01(rng)), th = 2.0 * k_pi * u01(rng);
            x = Vec3(g.region.centre.x() + rho * std::cos(th), g.region.centre.y() + rho * std::sin(th),
                     z0 + (z1 - z0) * u01(rng));
        }
        return true;
    };
    std::vector<SphereRow> out;
    out.reserve(radii.size());
    double placed_volume = 0.0;
    for (std::size_t k = 0; k < radii.size(); ++k) {
        const double r = radii[k];
        bool ok = false;
        Vec3 x;
        for (std::int64_t attempt = 0; attempt < g.max_attempts && !ok; ++attempt) {
            if (!candidate(r, x))
                fail("expected a region larger than a sphere of radius " + fmt(r) + " m, got a region too small for it");
            if (grid.overlaps(x, r, all)) continue;
            bool touches_wall = false;
            for (const Wall& w : walls) {
                double dist = 0.0;
                Vec3 n;
                if (w.closest(x, r, dist, n)) {
                    touches_wall = true;
                    break;
                }
            }
            ok = !touches_wall;
        }
        if (!ok)
            fail("expected a region that can hold the requested spheres, got only " + std::to_string(k) + " of " +
                 std::to_string(radii.size()) + " placed (solid fraction " + fmt(placed_volume / v_region) +
                 ", requested " + fmt(phi) + ") before a sphere of radius " + fmt(r) + " m found no free place in " +
                 std::to_string(g.max_attempts) +
                 " attempts: enlarge the region (e.g. taller, then let it settle) or lower count/fill_fraction");
        grid.insert(static_cast<int>(all.size()), x);
        all.push_back({0, r, x});
        out.push_back({0, r, x});
        placed_volume += sphere_volume(r);
    }
    return out;
}

std::vector<SphereRow> read_sphere_file(const std::string& path) {
    std::ifstream in(path);
    if (!in) throw std::runtime_error("cannot open particle file '" + path + "'");
    std::vector<SphereRow> out;
    std::string line;
    int lineno = 0;
    // column indices of id radius x y z; default positional
    std::array<int, 5> col{0, 1, 2, 3, 4};
    bool dump = false, in_atoms = false, seen_data = false;
    auto split = [](const std::string& s) {
        std::string t = s;
        std::replace(t.begin(), t.end(), ',', ' ');
        std::istringstream ss(t);
        std::vector<std::string> f;
        std::string w;
        while (ss >> w) f.push_back(w);
        return f;
    };
    auto set_columns = [&](const std::vector<std::string>& names, std::size_t skip) {
        const char* want[5] = {"id", "radius", "x", "y", "z"};
        for (int c = 0; c < 5; ++c) {
            auto it = std::find(names.begin() + static_cast<long>(skip), names.end(), want[c]);
            if (it == names.end())
                throw std::runtime_error(path + ":" + std::to_string(lineno) + ": expected a header naming the columns id radius x y z, got '" + line + "'");
            col[static_cast<std::size_t>(c)] = static_cast<int>(it - names.begin() - static_cast<long>(skip));
        }
    };
    while (std::getline(in, line)) {
        ++lineno;
        if (!line.empty() && line.back() == '\r') line.pop_back();
        const auto f = split(line);
        if (f.empty() || f[0][0] == '#') continue;
        if (f[0] == "ITEM:") {
            dump = true;
            in_atoms = f.size() > 1 && f[1] == "ATOMS";
            if (in_atoms) set_columns(f, 2);
            continue;
        }
        if (dump && !in_atoms) continue;  // timestep, atom count, box bounds
        std::vector<double> v(f.size());
        bool numeric = true;
        for (std::size_t i = 0; i < f.size() && numeric; ++i) {
            char* end = nullptr;
            v[i] = std::strtod(f[i].c_str(), &end);
            numeric = end && *end == '\0';
        }
        if (!numeric && !seen_data && !dump) {  // a header line naming the columns
            set_columns(f, 0);
            seen_data = true;
            continue;
        }
        const int need = *std::max_element(col.begin(), col.end()) + 1;
        if (!numeric || static_cast<int>(f.size()) < need)
            throw std::runtime_error(path + ":" + std::to_string(lineno) +
                                     ": expected numbers 'id radius x y z', got '" + line + "'");
        seen_data = true;
        SphereRow s;
        const double id = v[static_cast<std::size_t>(col[0])];
        if (std::floor(id) != id) throw std::runtime_error(path + ":" + std::to_string(lineno) + ": expected an integer id, got " + f[static_cast<std::size_t>(col[0])]);
        s.id = static_cast<std::int64_t>(id);
        s.radius = v[static_cast<std::size_t>(col[1])];
        s.x = Vec3(v[static_cast<std::size_t>(col[2])], v[static_cast<std::size_t>(col[3])], v[static_cast<std::size_t>(col[4])]);
        if (!(s.radius > 0.0) || !std::isfinite(s.radius))
            throw std::runtime_error(path + ":" + std::to_string(lineno) + ": expected a radius > 0 (m), got " +
                                     f[static_cast<std::size_t>(col[1])]);
        if (!s.x.allFinite()) throw std::runtime_error(path + ":" + std::to_string(lineno) + ": expected finite x y z (m)");
        out.push_back(s);
    }
    if (out.empty()) throw std::runtime_error(path + ": expected at least one particle row 'id radius x y z', got none");
    return out;
}

}  // namespace shearlab
