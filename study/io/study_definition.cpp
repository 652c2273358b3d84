#include "study/io/study_definition.hpp"

#include <algorithm>
#include <cctype>
#include <limits>
#include <cmath>
#include <filesystem>
#include <map>
#include <random>
#include <set>

#include "study/io/json_reader.hpp"

namespace shearlab {

namespace {

// Units of the case keys a study usually sweeps (case paths without the
// leading object for the interaction blocks, which share their keys).
std::string known_unit(const std::string& path) {
    static const std::map<std::string, std::string> table = {
        {"shear_modulus", "Pa"},     {"poisson_ratio", "-"},       {"density", "kg/m^3"},
        {"restitution", "-"},        {"friction", "-"},            {"rolling_friction", "-"}, {"rolling_damping", "-"},
        {"bond.radius", "m"},        {"bond.radius_scale", "-"},   {"bond.normal_stiffness", "N/m^3"},
        {"bond.shear_stiffness", "N/m^3"}, {"bond.normal_strength", "Pa"}, {"bond.shear_strength", "Pa"},
        {"bond.contact_gap", "m"},   {"bond.contact_radius_scale", "-"},
        {"protocol.normal_load", "N"}, {"protocol.shear_speed", "m/s"}, {"protocol.time_step", "s"},
        {"protocol.max_displacement", "m"}, {"protocol.settle_damping", "-"},
        {"sample.height", "m"},      {"sample.solid_fraction_guess", "-"}, {"box.width", "m"}, {"box.gap", "m"},
        {"box.ring_height", "m"},    {"box.wall_thickness", "m"}, {"box.lid_tilt", "-"},
        {"box.lid_max_tilt", "rad"}};
    if (auto it = table.find(path); it != table.end()) return it->second;
    const auto dot = path.find('.');
    if (dot != std::string::npos) {
        const std::string head = path.substr(0, dot), leaf = path.substr(dot + 1);
        static const std::set<std::string> blocks = {"material", "wall_material", "plate_material",
                                                     "contact", "wall_contact", "plate_contact"};
        if (blocks.count(head))
            if (auto it = table.find(leaf); it != table.end()) return it->second;
    }
    return "";
}

std::string unit_suffix(const std::string& unit) {
    if (unit == "-" || unit.empty()) return "";
    std::string out;
    for (char ch : unit) {
        if (ch == '/') out += "_per_";
        else if (ch == '^' || ch == ' ') continue;
        else if (ch == '*') out += "_";
        else out += ch;
    }
    return "_" + out;
}

bool is_identifier(const std::string& s) {
    if (s.empty()) return false;
    return std::all_of(s.begin(), s.end(), [](char ch) {
        return (ch >= 'a' && ch <= 'z') || (ch >= '0' && ch <= '9') || ch == '_';
    });
}

// "1.44e+06" -> "1.44e6": short and safe in file names.
std::string value_tag(double v) {
    std::string s = format_number(v, 6);
    std::string out;
    for (std::size_t i = 0; i < s.size(); ++i) {
        if (s[i] == '+') continue;
        if (s[i] == 'e' && i + 1 < s.size() && (s[i + 1] == '+' || s[i + 1] == '-')) {
            out += 'e';
            if (s[i + 1] == '-') out += '-';
            ++i;
            while (i + 1 < s.size() && s[i + 1] == '0' && i + 2 < s.size()) ++i;
            continue;
        }
        out += s[i];
    }
    return out;
}

// A range {min, max[, count][, spacing]}; its spacing (linear | log) replaces
// the parameter's.
std::vector<double> range_values(const JsonReader& r, std::string& spacing, double& lo, double& hi,
                                 bool with_count) {
    r.require_object();
    if (with_count) r.only_keys({"min", "max", "count", "spacing"});
    else r.only_keys({"min", "max", "spacing"});
    spacing = r.choice_or("spacing", spacing, {"linear", "log"});
    const Range any = spacing == "log" ? Range::positive() : Range::any();
    lo = r.number("min", any, "the parameter's unit");
    hi = r.number("max", any, "the parameter's unit");
    if (!(hi > lo)) r.fail("max", "expected a number > min (" + format_number(lo) + "), got " + format_number(hi));
    if (!with_count) return {};
    const auto n = r.integer("count", 2, 1000);
    std::vector<double> v(static_cast<std::size_t>(n));
    for (std::int64_t i = 0; i < n; ++i) {
        const double t = static_cast<double>(i) / static_cast<double>(n - 1);
        v[static_cast<std::size_t>(i)] =
            spacing == "log" ? std::exp(std::log(lo) + t * (std::log(hi) - std::log(lo))) : lo + t * (hi - lo);
    }
    v.back() = hi;
    return v;
}

StudyParameter read_parameter(const JsonReader& r, const std::string& design, const nlohmann::json& base_doc,
                              const std::string& base_file) {
    r.require_object();
    r.only_keys({"name", "path", "paths", "unit", "values", "range", "spacing"});
    StudyParameter p;
    p.name = r.string("name");
    if (!is_identifier(p.name))
        r.fail("name", "expected an identifier of lower-case letters, digits and '_' (it names CSV columns), got \"" +
                           p.name + "\"");
    const std::string which = r.one_of_keys({"path", "paths"});
    if (which == "path") {
        p.paths = {r.string("path")};
    } else {
        for (const JsonReader& e : r.array("paths", 1)) p.paths.push_back(e.as_string());
    }
    for (std::size_t i = 0; i < p.paths.size(); ++i) {
        const std::string at = which == "path" ? "path" : "paths/" + std::to_string(i);
        const std::string& path = p.paths[i];
        if (path.empty() || path.front() == '.' || path.back() == '.' || path.find("..") != std::string::npos)
            r.fail(which, "expected a dotted case key such as material.shear_modulus, got \"" + path + "\"");
    }
    p.spacing = r.choice_or("spacing", "linear", {"linear", "log"});
    const std::string known = known_unit(p.paths.front());
    if (known.empty() && find_case_value(base_doc, p.paths.front()) == nullptr) {
        // a key the table of units does not know and the base case lacks: a
        // misspelt path is named as such, before its unit is asked for
        nlohmann::json doc = base_doc;
        try {
            set_case_value(doc, p.paths.front(), 1.0, base_file);
            (void)read_shear_case(doc, base_file);
        } catch (const SpecError& e) {
            if (std::string(e.what()).find("unknown key") != std::string::npos)
                r.fail(which == "path" ? "path" : "paths", "expected a number key of the shear case, got '" +
                                                               p.paths.front() + "': " + e.what());
        }
    }
    if (r.has("unit")) {
        p.unit = r.string("unit");
        if (!known.empty() && p.unit != known)
            r.fail("unit", "case key '" + p.paths.front() + "' is in " + known + ", got \"" + p.unit +
                               "\" (leave \"unit\" out, or give \"" + known + "\")");
    } else {
        p.unit = known_unit(p.paths.front());
        if (p.unit.empty())
            r.fail("unit", "expected a unit string (\"-\" for a dimensionless number) for case key '" +
                               p.paths.front() + "': it names the CSV column, got none");
    }
    if (design == "list") {
        for (const char* k : {"values", "range"})
            if (r.has(k)) r.fail(k, "a list design gives each case's values in \"cases\", not per parameter");
    } else if (design == "latin_hypercube") {
        if (r.has("values"))
            r.fail("values", "a latin_hypercube design samples a range: give \"range\": {\"min\", \"max\"} instead");
        (void)range_values(r.at("range"), p.spacing, p.min, p.max, false);
    } else {
        const std::string src = r.one_of_keys({"values", "range"});
        if (src == "values") {
            for (const JsonReader& e : r.array("values", 1)) p.values.push_back(e.as_number(Range::any(), p.unit));
            std::set<double> seen;
            for (std::size_t i = 0; i < p.values.size(); ++i)
                if (!seen.insert(p.values[i]).second)
                    r.at("values").fail(std::to_string(i), "expected distinct values, got " +
                                                               format_number(p.values[i]) + " twice");
        } else {
            p.values = range_values(r.at("range"), p.spacing, p.min, p.max, true);
        }
        p.min = *std::min_element(p.values.begin(), p.values.end());
        p.max = *std::max_element(p.values.begin(), p.values.end());
        // each value names its cases (to 6 significant digits): two that name
        // alike would share one record
        std::map<std::string, std::size_t> tag_of;
        for (std::size_t i = 0; i < p.values.size(); ++i)
            if (const auto [it, fresh] = tag_of.emplace(value_tag(p.values[i]), i); !fresh)
                r.at(src).fail(src == "values" ? std::to_string(i) : "count",
                               "expected values that differ in their first 6 significant digits (each names its "
                               "cases' files), got " + format_number(p.values[i], 17) + " and " +
                               format_number(p.values[it->second], 17) + ", both \"" + it->first + "\"");
    }
    p.base = std::nan("");
    if (const nlohmann::json* b = find_case_value(base_doc, p.paths.front()); b && b->is_number()) {
        p.base = b->get<double>();
    } else if (design == "one_at_a_time") {
        r.fail(which, "one-at-a-time sweeps hold the other parameters at the base case's value, but case key '" +
                          p.paths.front() + "' is not a number in " + base_file +
                          " (give it there or in the study's \"set\")");
    }
    return p;
}

// Raises a case-reader error at the study's JSON path of the entry that made it.
[[noreturn]] void fail_case(const Study& s, const SpecError& e, const StudyCase& c,
                            const std::vector<std::size_t>& level_of) {
    // the parameter whose case path the error is at (or inside)
    for (std::size_t i = 0; i < s.parameters.size(); ++i)
        for (std::size_t k = 0; k < s.parameters[i].paths.size(); ++k) {
            const bool at_key = pointer_within(e.path(), case_key_pointer(s.parameters[i].paths[k]));
            // a key the case reader does not know is a bad path, not a bad value
            const bool unknown = at_key && std::string(e.what()).find("unknown key") != std::string::npos;
            if (!at_key) continue;
            std::string where = "/parameters/" + std::to_string(i);
            if (unknown) {
                where += s.parameters[i].paths.size() > 1 ? "/paths/" + std::to_string(k) : "/path";
                throw SpecError(s.file, where, "case key '" + s.parameters[i].paths[k] +
                                                   "' is not accepted by the shear case: " + e.what());
            }
            if (level_of[i] != static_cast<std::size_t>(-1) && !s.parameters[i].values.empty())
                where += "/values/" + std::to_string(level_of[i]);
            else
                where += "/range";
            throw SpecError(s.file, where, "case " + c.id + " (" + s.parameters[i].paths[k] + " = " +
                                               format_number(c.values[i]) + ") is not a valid shear case: " + e.what());
        }
    throw SpecError(s.file, "/base_case", "case " + c.id + " is not a valid shear case: " + std::string(e.what()));
}

// A list design: every case given with its id, parameter values, seed and
// extra case keys ({"id", "values": [...], "seed", "set": {key: value}}).
void expand_listed_cases(Study& s) {
    const JsonReader root(s.source, s.file);
    std::set<std::string> ids;
    for (const JsonReader& e : root.array("cases", 1)) {
        e.require_object();
        e.only_keys({"id", "values", "seed", "set"});
        StudyCase c;
        c.id = e.string("id");
        if (!ids.insert(c.id).second) e.fail("id", "expected a unique case id, got \"" + c.id + "\" twice");
        for (char ch : c.id)
            if (!(std::isalnum(static_cast<unsigned char>(ch)) || ch == '_' || ch == '-' || ch == '.'))
                e.fail("id", "expected letters, digits, '_', '-' or '.' (it names files), got \"" + c.id + "\"");
        const std::vector<JsonReader> vals = e.array("values");
        if (vals.size() != s.parameters.size())
            e.fail("values", "expected one value per parameter (" + std::to_string(s.parameters.size()) + "), got " +
                                 std::to_string(vals.size()));
        for (std::size_t i = 0; i < vals.size(); ++i) c.values.push_back(vals[i].as_number(Range::any(), s.parameters[i].unit));
        c.seed = static_cast<std::uint64_t>(e.integer("seed", 0, std::numeric_limits<std::int64_t>::max()));
        if (std::find(s.seeds.begin(), s.seeds.end(), c.seed) == s.seeds.end()) s.seeds.push_back(c.seed);
        c.doc = s.base_doc;
        try {
            if (e.has("set")) {
                e.at("set").require_object();
                for (const auto& [key, v] : e.at("set").json().items()) set_case_value(c.doc, key, v, s.file);
            }
            for (std::size_t i = 0; i < s.parameters.size(); ++i)
                for (const std::string& path : s.parameters[i].paths) set_case_value(c.doc, path, c.values[i], s.file);
            set_case_value(c.doc, "sample.seed", c.seed, s.file);
            c.parsed = read_shear_case(c.doc, s.file + " [case " + c.id + "]");
        } catch (const SpecError& err) {
            e.fail("values", std::string("the case is not valid: ") + err.what());
        }
        c.key = c.doc;
        s.cases.push_back(std::move(c));
    }
}

void expand_cases(Study& s) {
    const std::size_t np = s.parameters.size();
    struct Point {
        std::vector<double> values;
        std::vector<std::size_t> level;  // index into values[] per parameter, or -1 (base / lhs)
        std::string sweep;
        std::string tag;
    };
    const std::size_t none = static_cast<std::size_t>(-1);
    std::vector<Point> points;
    std::vector<double> base(np);
    for (std::size_t i = 0; i < np; ++i) base[i] = s.parameters[i].base;
    if (s.design == "one_at_a_time") {
        for (std::size_t i = 0; i < np; ++i)
            for (std::size_t k = 0; k < s.parameters[i].values.size(); ++k) {
                Point p{base, std::vector<std::size_t>(np, none), s.parameters[i].name, ""};
                p.values[i] = s.parameters[i].values[k];
                p.level[i] = k;
                p.tag = p.values == base ? "base" : s.parameters[i].name + "=" + value_tag(p.values[i]);
                points.push_back(std::move(p));
            }
    } else if (s.design == "grid") {
        std::vector<std::size_t> idx(np, 0);
        for (;;) {
            Point p{std::vector<double>(np), idx, "", ""};
            for (std::size_t i = 0; i < np; ++i) {
                p.values[i] = s.parameters[i].values[idx[i]];
                p.tag += (i ? "__" : "") + s.parameters[i].name + "=" + value_tag(p.values[i]);
            }
            points.push_back(std::move(p));
            std::size_t i = 0;
            while (i < np && ++idx[i] == s.parameters[i].values.size()) idx[i++] = 0;
            if (i == np) break;
        }
    } else {  // latin_hypercube
        const std::size_t n = static_cast<std::size_t>(s.source.value("samples", 0));
        std::mt19937_64 gen(s.source.value("sample_seed", 1u));
        auto uniform = [&gen] { return static_cast<double>(gen() >> 11) * 0x1.0p-53; };
        std::vector<std::vector<double>> cols(np, std::vector<double>(n));
        for (std::size_t i = 0; i < np; ++i) {
            std::vector<std::size_t> perm(n);
            for (std::size_t k = 0; k < n; ++k) perm[k] = k;
            for (std::size_t k = n; k > 1; --k) std::swap(perm[k - 1], perm[static_cast<std::size_t>(uniform() * static_cast<double>(k))]);
            const StudyParameter& q = s.parameters[i];
            for (std::size_t k = 0; k < n; ++k) {
                const double t = (static_cast<double>(perm[k]) + uniform()) / static_cast<double>(n);
                cols[i][k] = q.spacing == "log" ? std::exp(std::log(q.min) + t * (std::log(q.max) - std::log(q.min)))
                                                : q.min + t * (q.max - q.min);
            }
        }
        for (std::size_t k = 0; k < n; ++k) {
            Point p{std::vector<double>(np), std::vector<std::size_t>(np, none), "", ""};
            for (std::size_t i = 0; i < np; ++i) p.values[i] = cols[i][k];
            char tag[32];
            std::snprintf(tag, sizeof tag, "lhs%03zu", k + 1);
            p.tag = tag;
            points.push_back(std::move(p));
        }
    }

    if (s.design == "list") {
        expand_listed_cases(s);
        return;
    }
    std::map<std::pair<std::vector<double>, std::uint64_t>, std::size_t> index;
    for (const std::uint64_t seed : s.seeds)
        for (const Point& p : points) {
            const auto key = std::make_pair(p.values, seed);
            if (auto it = index.find(key); it != index.end()) {
                StudyCase& c = s.cases[it->second];
                if (!p.sweep.empty() && std::find(c.sweeps.begin(), c.sweeps.end(), p.sweep) == c.sweeps.end())
                    c.sweeps.push_back(p.sweep);
                continue;
            }
            StudyCase c;
            c.id = p.tag + "_s" + std::to_string(seed);
            c.values = p.values;
            c.seed = seed;
            if (!p.sweep.empty()) c.sweeps = {p.sweep};
            c.doc = s.base_doc;
            try {
                for (std::size_t i = 0; i < np; ++i)
                    for (const std::string& path : s.parameters[i].paths) set_case_value(c.doc, path, p.values[i], s.file);
                set_case_value(c.doc, "sample.seed", seed, s.file);
                c.parsed = read_shear_case(c.doc, s.file + " [case " + c.id + "]");
            } catch (const SpecError& e) {
                fail_case(s, e, c, p.level);
            }
            c.key = c.doc;
            index.emplace(key, s.cases.size());
            s.cases.push_back(std::move(c));
        }
}

MetricOptions read_metric_options(const JsonReader& r) {
    MetricOptions m;
    r.require_object();
    r.only_keys({"cutoff_wavelength", "gradient_range", "force_at", "residual_window", "peaked_drop"});
    m.cutoff_wavelength_m = r.number_or("cutoff_wavelength", m.cutoff_wavelength_m, Range::positive(), "m");
    m.gradient_range_m = r.number_or("gradient_range", m.gradient_range_m, Range::positive(), "m");
    m.residual_window_m = r.number_or("residual_window", m.residual_window_m, Range::positive(), "m");
    m.peaked_drop = r.number_or("peaked_drop", m.peaked_drop, Range::open(0.0, 1.0), "-");
    if (r.has("force_at")) {
        m.force_at_m.clear();
        for (const JsonReader& e : r.array("force_at", 1)) {
            m.force_at_m.push_back(e.as_number(Range::positive(), "m"));
            if (std::count(m.force_at_m.begin(), m.force_at_m.end(), m.force_at_m.back()) > 1)
                e.fail_expected("a distance not given before (each names a column)");
        }
    }
    return m;
}

}  // namespace

std::string StudyParameter::column() const { return name + unit_suffix(unit); }

std::size_t Study::parameter_index(const std::string& name) const {
    for (std::size_t i = 0; i < parameters.size(); ++i)
        if (parameters[i].name == name) return i;
    throw std::out_of_range("no study parameter named '" + name + "'");
}

const StudyParameter& Study::parameter(const std::string& name) const { return parameters[parameter_index(name)]; }

Study read_study(const nlohmann::json& doc, const std::string& file, const std::string& base_dir) {
    const JsonReader root(doc, file);
    root.require_object();
    root.only_keys({"description", "base_case", "base", "set", "design", "samples", "sample_seed", "seeds",
                    "repetitions", "parameters", "metrics", "fits", "mohr_coulomb", "sensitivity", "cases"});
    Study s;
    s.file = file;
    s.source = doc;
    s.description = root.string_or("description", "");
    if (root.has("base")) {  // a resolved study: the base case embedded
        if (root.has("base_case") && root.at("base_case").json().is_string())
            s.base_case_file = root.string("base_case");
        root.at("base").require_object();
        s.base_doc = root.at("base").json();
    } else {
        s.base_case_file = root.string("base_case");
        const std::filesystem::path bp = std::filesystem::path(base_dir) / s.base_case_file;
        s.base_doc = load_json_file(bp.string());
        if (const std::string why = not_a_case_file(s.base_doc, bp.string()); !why.empty()) root.fail("base_case", why);
        if (root.has("set")) {
            const JsonReader set = root.at("set");
            set.require_object();
            for (const auto& [k, v] : set.json().items()) {
                try {
                    set_case_value(s.base_doc, k, v, file);
                } catch (const SpecError& e) {
                    set.fail(k, e.what());
                }
            }
        }
        try {
            (void)read_shear_case(s.base_doc, bp.string());
        } catch (const SpecError& e) {
            root.fail(root.has("set") ? "set" : "base_case", std::string("the base case is not valid: ") + e.what());
        }
    }
    s.design = root.choice("design", {"one_at_a_time", "grid", "latin_hypercube", "list"});
    if (s.design == "list") {
        for (const char* k : {"seeds", "repetitions", "mohr_coulomb"})
            if (root.has(k)) root.fail(k, "a list design gives each case's seed in \"cases\"");
        (void)root.array("cases", 1);
    } else if (root.has("cases")) {
        root.fail("cases", "only a list design takes \"cases\"");
    }
    if (s.design == "latin_hypercube") {
        (void)root.integer("samples", 2, 100000);
        (void)root.integer_or("sample_seed", 1, 0, std::numeric_limits<std::int64_t>::max());
    } else {
        for (const char* k : {"samples", "sample_seed"})
            if (root.has(k)) root.fail(k, "only a latin_hypercube design takes \"" + std::string(k) + "\"");
    }
    if (s.design == "list") {
        // seeds from the cases (read with them in expand_cases)
    } else if (root.has("seeds") && root.has("repetitions")) root.fail("repetitions", "give \"seeds\" or \"repetitions\", not both");
    if (root.has("seeds")) {
        std::set<std::uint64_t> seen;
        for (const JsonReader& e : root.array("seeds", 1)) {
            const std::int64_t v = e.json().is_number_integer() || e.json().is_number_unsigned()
                                       ? e.json().get<std::int64_t>()
                                       : -1;
            if (v < 0) e.fail_expected("a non-negative integer packing seed");
            if (!seen.insert(static_cast<std::uint64_t>(v)).second) e.fail_expected("distinct seeds");
            s.seeds.push_back(static_cast<std::uint64_t>(v));
        }
    } else if (s.design != "list") {
        const std::int64_t n = root.integer_or("repetitions", 1, 1, 1000);
        const nlohmann::json* b = find_case_value(s.base_doc, "sample.seed");
        const std::uint64_t first =
            b && b->is_number_integer() && b->get<std::int64_t>() >= 0 ? static_cast<std::uint64_t>(b->get<std::int64_t>()) : 1;
        for (std::int64_t i = 0; i < n; ++i) s.seeds.push_back(first + static_cast<std::uint64_t>(i));
    }
    const std::string base_name = s.base_case_file.empty() ? file + " /base" : s.base_case_file;
    std::set<std::string> names, paths;
    for (const JsonReader& e : root.array("parameters", 1)) {
        StudyParameter p = read_parameter(e, s.design, s.base_doc, base_name);
        if (!names.insert(p.name).second) e.fail("name", "expected a unique parameter name, got \"" + p.name + "\" twice");
        for (const std::string& q : p.paths) {
            if (q == "sample.seed") e.fail(p.paths.size() > 1 ? "paths" : "path", "the packing seed is set by \"seeds\"");
            if (!paths.insert(q).second)
                e.fail(p.paths.size() > 1 ? "paths" : "path", "case key '" + q + "' is set by two parameters");
        }
        // a key the study's "set" gives too would be overwritten by the sweep in
        // every case of a grid or a hypercube (one at a time holds it there)
        if (s.design != "one_at_a_time" && root.has("set") && root.at("set").json().is_object())
            for (const std::string& q : p.paths)
                if (root.at("set").json().contains(q))
                    root.at("set").fail(q, "case key '" + q + "' is swept by /parameters (\"" + p.name +
                                               "\"), which would overwrite it: remove it from one of them");
        s.parameters.push_back(std::move(p));
    }
    // with "repetitions", "set" gives the first seed; with "seeds" or a list's
    // cases it would be ignored
    if ((root.has("seeds") || s.design == "list") && root.has("set") && root.at("set").json().is_object() &&
        root.at("set").json().contains("sample.seed"))
        root.at("set").fail("sample.seed", "the packing seed of every case is set by " +
                                               std::string(s.design == "list" ? "its case" : "\"seeds\"") +
                                               ", so a value here would be ignored: remove it");
    if (root.has("metrics")) s.metrics = read_metric_options(root.at("metrics"));
    const std::vector<std::string> metric_names = study_metric_names(s.metrics);
    if (root.has("fits")) {
        for (const JsonReader& e : root.array("fits")) {
            e.require_object();
            e.only_keys({"parameter", "metric", "degree"});
            StudyFit f;
            f.parameter = e.string("parameter");
            if (!names.count(f.parameter))
                e.fail("parameter", "expected one of the study's parameter names, got \"" + f.parameter + "\"");
            f.metric = e.string_or("metric", "peak_shear_force_N");
            if (std::find(metric_names.begin(), metric_names.end(), f.metric) == metric_names.end()) {
                std::string list;
                for (const auto& m : metric_names) list += (list.empty() ? "" : ", ") + m;
                e.fail("metric", "expected a metric (" + list + "), got \"" + f.metric + "\"");
            }
            f.degree = static_cast<int>(e.integer_or("degree", 2, 1, 6));
            s.fits.push_back(f);
        }
    } else {
        // the method's fit: peak force against each swept parameter, quadratic
        for (const StudyParameter& p : s.parameters)
            if (s.design == "latin_hypercube" || p.values.size() >= 3) s.fits.push_back({p.name, "peak_shear_force_N", 2});
    }
    if (root.has("mohr_coulomb")) {
        const JsonReader m = root.at("mohr_coulomb");
        m.require_object();
        m.only_keys({"parameter"});
        s.mohr_coulomb_parameter = m.string("parameter");
        if (!names.count(s.mohr_coulomb_parameter))
            m.fail("parameter", "expected one of the study's parameter names, got \"" + s.mohr_coulomb_parameter + "\"");
        const StudyParameter& p = s.parameter(s.mohr_coulomb_parameter);
        if (p.paths.front() != "protocol.normal_load")
            m.fail("parameter", "expected the parameter that sets protocol.normal_load, got \"" + p.name + "\" (" +
                                    p.paths.front() + ")");
        if (p.values.size() < 2 && s.design != "latin_hypercube")
            m.fail("parameter", "a Mohr-Coulomb fit needs at least two normal loads");
    }
    if (root.has("sensitivity")) {
        const JsonReader r = root.at("sensitivity");
        r.require_object();
        r.only_keys({"alpha", "min_ratio"});
        s.alpha = r.number_or("alpha", s.alpha, Range::open(0.0, 1.0), "-");
        s.min_ratio = r.number_or("min_ratio", s.min_ratio, Range::at_least(0.0), "-");
    }
    s.box_area = sample_area(read_shear_case(s.base_doc, base_name).box);
    expand_cases(s);
    // What the cases can give, known before any run: a fit needs more
    // distinct values of its parameter than its degree, and a force at a
    // displacement needs every case to shear that far.
    if (root.has("fits")) {
        std::size_t k = 0;
        for (const JsonReader& e : root.array("fits")) {
            const StudyFit& f = s.fits[k++];
            std::size_t at = 0;
            while (s.parameters[at].name != f.parameter) ++at;
            std::set<double> distinct;
            for (const StudyCase& c : s.cases) distinct.insert(c.values[at]);
            if (distinct.size() < static_cast<std::size_t>(f.degree) + 1)
                e.fail("degree", "a degree-" + std::to_string(f.degree) + " fit needs at least " +
                                     std::to_string(f.degree + 1) + " distinct values of '" + f.parameter +
                                     "', and the design gives " + std::to_string(distinct.size()));
        }
    }
    double shortest = std::numeric_limits<double>::infinity();
    for (const StudyCase& c : s.cases) shortest = std::min(shortest, c.parsed.protocol.max_displacement);
    if (!(root.has("metrics") && root.at("metrics").has("force_at"))) {
        // the default distances (5 and 10 mm) a case does not reach would be
        // columns left empty in every row: they are left out
        std::erase_if(s.metrics.force_at_m, [&](double d) { return d > shortest; });
    } else {
        std::size_t k = 0;
        for (const JsonReader& e : root.at("metrics").array("force_at", 1)) {
            const double d = s.metrics.force_at_m[k++];
            if (d > shortest)
                e.fail_expected("a displacement (m) within the shortest travel of the cases (" +
                                format_number(shortest * 1e3, 6) + " mm, /protocol/max_displacement)");
        }
    }
    return s;
}

Study load_study(const std::string& path) {
    const nlohmann::json doc = load_json_file(path);
    const std::filesystem::path dir = std::filesystem::path(path).parent_path();
    return read_study(doc, path, dir.empty() ? "." : dir.string());
}

nlohmann::json Study::resolved() const {
    nlohmann::json r = source;
    r.erase("set");
    r["base"] = base_doc;
    if (!base_case_file.empty()) r["base_case"] = base_case_file;
    return r;
}

Study study_from_resolved(const nlohmann::json& resolved, const std::string& file) {
    return read_study(resolved, file, ".");
}

}  // namespace shearlab

namespace shearlab {

std::string case_key_unit(const std::string& dotted_path) { return known_unit(dotted_path); }

bool is_column_name(const std::string& s) { return is_identifier(s); }

MetricOptions read_metric_options_at(const JsonReader& r) { return read_metric_options(r); }

}  // namespace shearlab
