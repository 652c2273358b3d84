#include "study/io/bond_parameters.hpp"

#include <cmath>
#include <initializer_list>
#include <limits>
#include <utility>
#include <stdexcept>

#include "study/io/json_reader.hpp"

namespace shearlab {

namespace {

struct Problem {
    std::string path;
    std::string what;
};

struct Problems {
    std::vector<Problem> list;
    void push_back(const std::string& s) {  // "PATH: WHAT"
        const auto c = s.find(": ");
        list.push_back({s.substr(0, c), s.substr(c + 2)});
    }
};

// "PATH: expected a number > 0 (UNIT), got X" when x is not finite and > 0.
void check_positive(Problems& err, const std::string& path, double x, const char* unit) {
    if (!(x > 0.0) || !std::isfinite(x))
        err.push_back(path + ": expected a number > 0 (" + unit + "), got " + format_number(x));
}

Problems find_problems(const BondParameters& spec, const MaterialTable& mats, const std::string& path) {
    Problems err;
    if (!(spec.bond_time >= 0.0) || !std::isfinite(spec.bond_time))
        err.push_back(path + "/bond_time: expected a number >= 0 (s), got " + format_number(spec.bond_time));
    if (!(spec.contact_gap >= 0.0) || !std::isfinite(spec.contact_gap))
        err.push_back(path + "/contact_gap: expected a number >= 0 (m) (a contact radius cannot be smaller than "
                             "the contact), got " + format_number(spec.contact_gap));
    if (!(spec.contact_radius_scale >= 1.0) || !std::isfinite(spec.contact_radius_scale))
        err.push_back(path + "/contact_radius_scale: expected a number >= 1 (-) (the contact radius cannot be "
                             "smaller than the particle radius), got " + format_number(spec.contact_radius_scale));
    std::vector<std::pair<int, int>> seen;
    for (std::size_t k = 0; k < spec.pairs.size(); ++k) {
        const BondPairSpec& b = spec.pairs[k];
        const std::string pp = path + "/pairs/" + std::to_string(k);
        const int ia = mats.index(b.material_a), ib = mats.index(b.material_b);
        if (ia < 0) err.push_back(pp + "/materials/0: expected the name of a defined material, got \"" + b.material_a + "\"");
        if (ib < 0) err.push_back(pp + "/materials/1: expected the name of a defined material, got \"" + b.material_b + "\"");
        if (ia >= 0 && ib >= 0) {
            const std::pair<int, int> key{std::min(ia, ib), std::max(ia, ib)};
            for (const auto& s : seen)
                if (s == key)
                    err.push_back(pp + "/materials: expected each material pair once, got a second entry for (" +
                                  b.material_a + ", " + b.material_b + ")");
            seen.push_back(key);
        }
        if (b.radius.has_value() == b.radius_scale.has_value())
            err.push_back(pp + ": expected exactly one of radius (m) or radius_scale (x smaller particle radius), got " +
                          (b.radius ? "both" : "neither"));
        if (b.radius) check_positive(err, pp + "/radius", *b.radius, "m");
        if (b.radius_scale) check_positive(err, pp + "/radius_scale", *b.radius_scale, "-");
        check_positive(err, pp + "/normal_stiffness", b.normal_stiffness, "N/m^3");
        check_positive(err, pp + "/shear_stiffness", b.shear_stiffness, "N/m^3");
        check_positive(err, pp + "/normal_strength", b.normal_strength, "Pa");
        check_positive(err, pp + "/shear_strength", b.shear_strength, "Pa");
    }
    return err;
}

}  // namespace

std::vector<std::string> bond_parameter_errors(const BondParameters& spec, const MaterialTable& mats, const std::string& path) {
    std::vector<std::string> out;
    for (const Problem& p : find_problems(spec, mats, path).list) out.push_back(p.path + ": " + p.what);
    return out;
}

void validate_bond_parameters(const BondParameters& spec, const MaterialTable& mats, const std::string& path) {
    const std::vector<std::string> err = bond_parameter_errors(spec, mats, path);
    if (err.empty()) return;
    std::string msg = "invalid bond input:";
    for (const auto& e : err) msg += "\n  " + e;
    throw std::invalid_argument(msg);
}

namespace {

// The engine's parameters of one material pair's bonds.
BondParams params_of(const BondPairSpec& b) {
    BondParams p;
    p.radius = b.radius.value_or(0.0);
    p.radius_scale = b.radius_scale.value_or(0.0);
    p.normal_stiffness = b.normal_stiffness;
    p.shear_stiffness = b.shear_stiffness;
    p.normal_strength = b.normal_strength;
    p.shear_strength = b.shear_strength;
    p.compression_breaks = b.compression_breaks;
    return p;
}

}  // namespace

BondTable make_bond_table(const BondParameters& spec, const MaterialTable& mats) {
    validate_bond_parameters(spec, mats);
    BondTable t(mats.size());
    for (const BondPairSpec& b : spec.pairs) t.set(mats.index(b.material_a), mats.index(b.material_b), params_of(b));
    return t;
}

std::shared_ptr<BondModel> make_bond_model(const BondParameters& spec, const MaterialTable& mats) {
    return std::make_shared<BondModel>(make_bond_table(spec, mats),
                                       BondInstallRule{spec.contact_gap, spec.contact_radius_scale});
}

std::optional<BondPairProblem> implausible_bond_pair(const BondPairSpec& b, const BondedSpheres& s) {
    const BondParams prm = params_of(b);
    const std::string rkey = b.radius ? "radius" : "radius_scale";
    std::string spheres = "spheres of radius " + format_number(s.r_min * 1e3, 6);
    if (s.r_max > s.r_min) spheres += " to " + format_number(s.r_max * 1e3, 6);
    spheres += " mm";
    // the radius against the spheres it joins
    if (b.radius && !(*b.radius >= k_min_bond_radius_fraction * s.r_min))
        return BondPairProblem{"radius", "expected a bond radius of at least " + format_number(k_min_bond_radius_fraction, 6) +
                                             " of the smallest sphere's radius (" + format_number(s.r_min * 1e3, 6) +
                                             " mm: >= " + format_number(k_min_bond_radius_fraction * s.r_min, 6) +
                                             " m), got " + format_number(*b.radius, 6) + " m"};
    if (b.radius_scale && !(*b.radius_scale >= k_min_bond_radius_fraction))
        return BondPairProblem{"radius_scale", "expected at least " + format_number(k_min_bond_radius_fraction, 6) +
                                                   " (x the smaller sphere's radius), got " +
                                                   format_number(*b.radius_scale, 6)};
    // the products a bond forms, at the smallest and the largest section
    const double l = s.r_max;  // a stretch, a shear or a lever arm of one largest radius, a turn of 1 rad
    for (const double r_b : {prm.bond_radius(s.r_min, s.r_min), prm.bond_radius(s.r_max, s.r_max)}) {
        const BondSection sec = bond_section(r_b);
        const auto finite = [](std::initializer_list<double> xs) {
            for (const double x : xs)
                if (!std::isfinite(x)) return false;
            return true;
        };
        const auto refuse = [&](const std::string& key, const std::string& what, const std::string& got) {
            return BondPairProblem{key, "expected a value for which the bond's " + what + " are finite numbers (bond radius " +
                                            format_number(r_b, 6) + " m, " + spheres +
                                            ", stretched, sheared and levered by one largest radius, turned by 1 rad), got " +
                                            got};
        };
        if (!(sec.polar >= std::numeric_limits<double>::min()) || !finite({sec.area, sec.polar}))
            return refuse(rkey, "section area and polar moment",
                          format_number(b.radius ? *b.radius : *b.radius_scale, 6) + (b.radius ? " m" : ""));
        const BondSprings k = bond_springs(prm, sec);
        const double k_n = k.k_n, k_b = k.k_b;
        if (!finite({k_n * l, 0.5 * k_n * l * l, k_b, 0.5 * k_b, k_n * l / sec.area + 2.0 * k_b * r_b / sec.polar}))
            return refuse("normal_stiffness", "normal force, bending moment, stress and energy",
                          format_number(b.normal_stiffness, 6) + " N/m^3");
        const double k_t = k.k_t, k_tw = k.k_tw;
        if (!finite({k_t * l, 0.5 * k_t * l * l, k_t * l * l, k_tw, 0.5 * k_tw,
                     k_t * l / sec.area + k_tw * r_b / sec.polar}))
            return refuse("shear_stiffness", "shear force, twisting moment, stress and energy",
                          format_number(b.shear_stiffness, 6) + " N/m^3");
        const double f_n = prm.normal_strength * sec.area, m_b = prm.normal_strength * sec.polar / r_b;
        if (!finite({f_n, m_b}))
            return refuse("normal_strength", "force and moment at the normal strength",
                          format_number(b.normal_strength, 6) + " Pa");
        const double f_t = prm.shear_strength * sec.area, m_t = prm.shear_strength * sec.polar / r_b;
        if (!finite({f_t, m_t}))
            return refuse("shear_strength", "force and moment at the shear strength",
                          format_number(b.shear_strength, 6) + " Pa");
    }
    // the springs against the step: the pairs of the smallest and largest
    // spheres bound BondModel::characteristic_time (the lightest pair, and
    // the lightest sphere on the longest lever)
    double t_c = std::numeric_limits<double>::infinity();
    const auto sphere = [&](double r, double& inv_m, double& inv_i) {
        const double m = s.density * 4.0 / 3.0 * k_pi * r * r * r;
        inv_m = 1.0 / m;
        inv_i = 1.0 / (0.4 * m * r * r);
    };
    for (const auto& [ri, rj] : {std::pair{s.r_min, s.r_min}, std::pair{s.r_min, s.r_max}, std::pair{s.r_max, s.r_max}}) {
        double mi = 0.0, ii = 0.0, mj = 0.0, ij = 0.0;
        sphere(ri, mi, ii);
        sphere(rj, mj, ij);
        t_c = std::min(t_c, bond_spring_time(prm, bond_section(prm.bond_radius(ri, rj)), mi + mj, ii + ij,
                                             std::max(ri, rj)));
    }
    if (s.time_step > 0.0 && !(s.time_step <= k_bond_step_limit * t_c)) {
        const std::string key = b.normal_stiffness >= b.shear_stiffness ? "normal_stiffness" : "shear_stiffness";
        return BondPairProblem{
            key, "the bond's springs (normal_stiffness " + format_number(b.normal_stiffness, 6) + " N/m^3, shear_stiffness " +
                     format_number(b.shear_stiffness, 6) + " N/m^3, " + rkey + " " +
                     format_number(b.radius ? *b.radius : *b.radius_scale, 6) + (b.radius ? " m" : "") + ", " + spheres +
                     ", density " + format_number(s.density, 6) + " kg/m^3) oscillate in sqrt(m*/k) = " +
                     format_number(t_c, 4) + " s, and velocity Verlet is unstable above " +
                     format_number(k_bond_step_limit, 2) + " times that: expected " + s.time_step_path + " <= " +
                     format_number(k_bond_step_limit * t_c, 4) + " s, got " + format_number(s.time_step, 4) +
                     " s; use a smaller " + s.time_step_path + " (0.2 of the spring time, " +
                     format_number(0.2 * t_c, 4) + " s, is advised), softer or thinner bonds"};
    }
    return std::nullopt;
}

BondParameters read_bond_parameters(const JsonReader& r, const MaterialTable& mats) {
    r.only_keys({"bond_time", "contact_gap", "contact_radius_scale", "pairs"});
    BondParameters s;
    s.bond_time = r.number_or("bond_time", 0.0, Range::non_negative(), "s");
    s.contact_gap = r.number_or("contact_gap", 0.0, Range::non_negative(), "m");
    s.contact_radius_scale = r.number_or("contact_radius_scale", 1.0, Range::at_least(1.0), "-");
    for (const JsonReader& e : r.array("pairs", 1)) {
        e.only_keys({"materials", "radius", "radius_scale", "normal_stiffness", "shear_stiffness", "normal_strength",
                     "shear_strength", "compression_breaks"});
        BondPairSpec b;
        const std::vector<JsonReader> m = e.array("materials", 2);
        if (m.size() != 2) e.at("materials").fail_expected("an array of 2 material names");
        b.material_a = m[0].as_string();
        b.material_b = m[1].as_string();
        for (const JsonReader& name : m)
            if (mats.index(name.as_string()) < 0) {
                std::string known;
                for (int k = 0; k < mats.size(); ++k) known += (k ? ", " : "") + mats.material(k).name;
                name.fail_expected("the name of a defined material (" + known + ")");
            }
        if (e.one_of_keys({"radius", "radius_scale"}) == "radius")
            b.radius = e.number("radius", Range::positive(), "m");
        else
            b.radius_scale = e.number("radius_scale", Range::positive(), "x smaller particle radius");
        b.normal_stiffness = e.number("normal_stiffness", Range::positive(), "N/m^3");
        b.shear_stiffness = e.number("shear_stiffness", Range::positive(), "N/m^3");
        b.normal_strength = e.number("normal_strength", Range::positive(), "Pa");
        b.shear_strength = e.number("shear_strength", Range::positive(), "Pa");
        b.compression_breaks = e.boolean_or("compression_breaks", false);
        s.pairs.push_back(b);
    }
    // cross-entry checks (duplicates) with the JSON paths of the file
    const Problems err = find_problems(s, mats, r.path());
    if (!err.list.empty()) throw SpecError(r.file(), err.list.front().path, err.list.front().what);
    return s;
}

}  // namespace shearlab
