#include "study/io/shear_case.hpp"

#include <sstream>

#include "core/timestep.hpp"
#include "study/io/json_reader.hpp"

namespace shearlab {

namespace {

// The most particles a case may have (/sample/count, or the count its
// height makes): 5e6 spheres take about four days for the default case's
// 660,000 settling and shear steps at the ~1e7 particle-steps/s measured on
// two cores (docs/performance.md), and gigabytes of memory; a box of 1e6 m
// asked for 1e17 and died of std::bad_alloc.
constexpr double k_max_sample_particles = 5e6;

Material read_material(const JsonReader& r, const std::string& name) {
    r.require_object();
    r.only_keys({"shear_modulus", "poisson_ratio", "density"});
    Material m;
    m.name = name;
    m.shear_modulus = r.number("shear_modulus", Range::positive(), "Pa");
    m.poisson_ratio = r.number("poisson_ratio", Range::open(-1.0, 0.5), "-");
    m.density = r.number("density", Range::positive(), "kg/m^3");
    return m;
}

InteractionProps read_interaction(const JsonReader& r, bool with_law, LawSpec* law) {
    r.require_object();
    if (with_law)
        r.only_keys({"law", "restitution", "friction", "rolling_friction", "rolling_damping", "normal_stiffness", "tangential_stiffness"});
    else
        r.only_keys({"restitution", "friction", "rolling_friction", "rolling_damping", "normal_stiffness", "tangential_stiffness"});
    InteractionProps p;
    p.restitution = r.number("restitution", Range::open_closed(0.0, 1.0), "-");
    p.friction = r.number("friction", Range::non_negative(), "-");
    p.rolling_friction = r.number_or("rolling_friction", 0.0, Range::non_negative(), "-");
    p.rolling_damping = r.number_or("rolling_damping", 0.0, Range::closed(0.0, 1.0), "-");
    p.normal_stiffness = r.number_or("normal_stiffness", 0.0, Range::non_negative(), "N/m");
    p.tangential_stiffness = r.number_or("tangential_stiffness", 0.0, Range::non_negative(), "N/m");
    if (with_law && law && r.has("law")) {
        const JsonReader l = r.at("law");
        l.require_object();
        l.only_keys({"normal", "tangential", "rolling"});
        law->normal = l.choice_or("normal", "hertz", {"hertz", "linear"});
        law->tangential = l.choice_or("tangential", law->normal == "hertz" ? "mindlin" : "linear", {"mindlin", "linear"});
        law->rolling = l.choice_or("rolling", "none", {"none", "constant_torque", "epsd"});
        try {
            (void)make_contact_model(*law);
        } catch (const std::invalid_argument& e) {
            l.fail(e.what());
        }
        if (law->normal == "linear" && !(p.normal_stiffness > 0.0))
            r.fail("normal_stiffness", "expected a number > 0 (N/m) for the linear normal law, got none");
        if (law->tangential == "linear" && !(p.tangential_stiffness > 0.0))
            r.fail("tangential_stiffness", "expected a number > 0 (N/m) for the linear tangential law, got none");
    }
    return p;
}

// /sample/preparation. radius_expansion fills the box up to the specimen
// height, so it needs /sample/height (the count follows from the target).
void read_preparation(const JsonReader& s, ShearCase& c) {
    const JsonReader r = s.at("preparation");
    r.require_object();
    r.only_keys({"method", "target_solid_fraction", "target_solid_fraction_offset", "friction", "damping", "tolerance",
                 "max_overlap", "max_time"});
    SamplePreparation& p = c.sample.preparation;
    const std::string method = r.choice_or("method", "gravity", {"gravity", "radius_expansion"});
    if (method == "gravity") {
        // nothing else applies to gravity settling: a key here would be ignored
        r.only_keys({"method"});
        return;
    }
    p.method = SamplePreparation::Method::radius_expansion;
    // 0.74 is the densest packing of equal spheres (Kepler, Hales 2005); a
    // random packing stops well below it (random close packing ~0.64, a little
    // more for mixed sizes), which the growth reports when it jams.
    p.target_solid_fraction = r.number("target_solid_fraction", Range::open(0.3, 0.74), "- (solids volume / volume)");
    // An offset added to the target: spheres pack differently from the grains
    // whose density a lab file gives (random close packing of spheres is
    // about 0.64), so a calibration that takes each specimen's solid fraction
    // from its file can fit how much denser (or looser) the sphere packing
    // must be to behave alike.
    p.target_solid_fraction_offset =
        r.number_or("target_solid_fraction_offset", 0.0, Range::closed(-0.1, 0.1), "- (solid fraction)");
    if (p.target_solid_fraction_offset != 0.0) {
        const double t = p.target_solid_fraction + p.target_solid_fraction_offset;
        if (!(t > 0.3 && t < 0.74))
            r.fail("target_solid_fraction_offset",
                   "expected target_solid_fraction + target_solid_fraction_offset in (0.3, 0.74), got " +
                       format_number(p.target_solid_fraction, 6) + " + " +
                       format_number(p.target_solid_fraction_offset, 6) + " = " + format_number(t, 6));
        p.target_solid_fraction = t;
    }
    p.friction = r.number_or("friction", 0.0, Range::non_negative(), "-");
    p.damping = r.number_or("damping", p.damping, Range{0.0, 1.0, false, true}, "-");
    p.tolerance = r.number_or("tolerance", p.tolerance, Range::open(0.0, 0.05), "- (solid fraction)");
    p.max_overlap = r.number_or("max_overlap", p.max_overlap, Range::open(0.0, 0.1), "- (of the smaller radius)");
    p.max_time = r.number_or("max_time", p.max_time, Range::positive(), "s");
    if (!c.sample.height)
        s.fail("preparation", "radius_expansion fills the box up to the specimen height: expected /sample/height (m), "
                              "not /sample/count (the count follows from target_solid_fraction)");
    if (s.has("solid_fraction_guess"))
        c.warnings.push_back("/sample/solid_fraction_guess is not used by /sample/preparation/method radius_expansion "
                             "(the count follows from target_solid_fraction)");
}

}  // namespace

void set_case_value(nlohmann::json& doc, const std::string& key, const nlohmann::json& value, const std::string& file) {
    nlohmann::json* node = &doc;
    std::string path;
    std::stringstream ss(key);
    std::string part;
    std::vector<std::string> parts;
    while (std::getline(ss, part, '.')) parts.push_back(part);
    if (parts.empty() || key.back() == '.') throw SpecError(file, "", "case key '" + key + "' has an empty component");
    for (std::size_t i = 0; i < parts.size(); ++i) {
        if (parts[i].empty()) throw SpecError(file, path, "case key '" + key + "' has an empty component");
        path += '/';
        path += pointer_escape(parts[i]);
        if (!node->is_object()) throw SpecError(file, path, "the parent of case key '" + key + "' is not an object");
        if (i + 1 == parts.size()) {
            if (value.is_null()) {
                // null removes the key: the reader's default applies
                if (!node->contains(parts[i]))
                    throw SpecError(file, path, "no such key in the case to remove (from '" + key + "': null)");
                node->erase(parts[i]);
            } else
                (*node)[parts[i]] = value;
        } else {
            if (!node->contains(parts[i])) throw SpecError(file, path, "no such key in the case (from '" + key + "')");
            node = &(*node)[parts[i]];
        }
    }
}

std::string case_key_pointer(const std::string& dotted_key) {
    std::string pointer;
    std::stringstream ss(dotted_key);
    std::string part;
    while (std::getline(ss, part, '.')) {
        pointer += '/';
        pointer += pointer_escape(part);
    }
    return pointer;
}

const nlohmann::json* find_case_value(const nlohmann::json& doc, const std::string& key) {
    const nlohmann::json* node = &doc;
    std::stringstream ss(key);
    std::string part;
    while (std::getline(ss, part, '.')) {
        if (!node->is_object() || !node->contains(part)) return nullptr;
        node = &(*node)[part];
    }
    return node;
}

void apply_override(nlohmann::json& doc, const std::string& assignment, const std::string& file) {
    const auto eq = assignment.find('=');
    if (eq == std::string::npos || eq == 0)
        throw SpecError(file, "", "--set expects KEY=VALUE with a dotted key (e.g. material.shear_modulus=2e7), got '" +
                                      assignment + "'");
    const std::string key = assignment.substr(0, eq), text = assignment.substr(eq + 1);
    nlohmann::json value;
    try {
        value = nlohmann::json::parse(text);
    } catch (const nlohmann::json::parse_error&) {
        value = text;
    } catch (const nlohmann::json::out_of_range&) {
        // a number beyond the double range (1e400): not a string either
        std::string path;
        std::stringstream ss(key);
        for (std::string part; std::getline(ss, part, '.');) path += "/" + pointer_escape(part);
        throw SpecError(file, path,
                        "--set " + key + "=" + text + ": the value '" + text +
                            "' is out of the double range (expected numbers of magnitude below about 1.8e308)");
    }
    set_case_value(doc, key, value, file);
}

std::string not_a_case_file(const nlohmann::json& doc, const std::string& path) {
    if (doc.is_object())
        for (const char* k : {"base_case", "tests", "parameters", "design", "effects"})
            if (doc.contains(k))
                return "expected a shear case file (data/cases/), got '" + path + "', which has \"" + k +
                       "\": a calibration, loop or study file";
    return "";
}

ShearCase read_shear_case(const nlohmann::json& doc, const std::string& file) {
    const JsonReader root(doc, file);
    root.require_object();
    root.only_keys({"description", "material", "wall_material", "contact", "wall_contact", "plate_material",
                    "plate_contact", "bond", "box", "sample", "protocol"});
    ShearCase c;
    c.file = file;
    c.resolved = doc;
    c.material = read_material(root.at("material"), "soil");
    c.wall_material = read_material(root.at("wall_material"), "wall");
    c.contact = read_interaction(root.at("contact"), true, &c.law);
    c.wall_contact = read_interaction(root.at("wall_contact"), false, nullptr);
    if (root.has("plate_material")) c.plate_material = read_material(root.at("plate_material"), "plate");
    if (root.has("plate_contact")) c.plate_contact = read_interaction(root.at("plate_contact"), false, nullptr);
    if (c.law.normal == "linear" && !(c.wall_contact.normal_stiffness > 0.0))
        root.at("wall_contact").fail("normal_stiffness", "expected a number > 0 (N/m) for the linear normal law, got none");
    if (c.law.tangential == "linear" && !(c.wall_contact.tangential_stiffness > 0.0))
        root.at("wall_contact").fail("tangential_stiffness", "expected a number > 0 (N/m) for the linear tangential law, got none");

    {
        const JsonReader b = root.at("bond");
        b.require_object();
        b.only_keys({"enabled", "radius", "radius_scale", "normal_stiffness", "shear_stiffness", "normal_strength",
                     "shear_strength", "compression_breaks", "contact_gap", "contact_radius_scale"});
        c.bonded = b.boolean_or("enabled", true);
        if (c.bonded) {
            BondPairSpec p;
            p.material_a = p.material_b = c.material.name;
            const std::string which = b.one_of_keys({"radius", "radius_scale"});
            if (which == "radius") p.radius = b.number("radius", Range::positive(), "m");
            else p.radius_scale = b.number("radius_scale", Range::positive(), "-");
            p.normal_stiffness = b.number("normal_stiffness", Range::positive(), "N/m^3");
            p.shear_stiffness = b.number("shear_stiffness", Range::positive(), "N/m^3");
            p.normal_strength = b.number("normal_strength", Range::positive(), "Pa");
            p.shear_strength = b.number("shear_strength", Range::positive(), "Pa");
            p.compression_breaks = b.boolean_or("compression_breaks", false);
            c.bonds.contact_gap = b.number_or("contact_gap", 0.0, Range::non_negative(), "m");
            c.bonds.contact_radius_scale = b.number_or("contact_radius_scale", 1.0, Range::at_least(1.0), "-");
            c.bonds.pairs = {p};
        }
    }
    {
        const JsonReader b = root.at("box");
        b.require_object();
        b.only_keys({"shape", "width", "ring_height", "upper_ring_height", "gap", "wall_thickness", "allow_leaky_gap",
                     "lid_tilt", "lid_max_tilt"});
        c.allow_leaky_gap = b.boolean_or("allow_leaky_gap", false);
        c.box.shape = b.choice_or("shape", "cylinder", {"cylinder", "square"}) == "square" ? ShearBoxSpec::Shape::square
                                                                                           : ShearBoxSpec::Shape::cylinder;
        c.box.width = b.number_or("width", 0.060, Range::positive(), "m");
        c.box.ring_height = b.number_or("ring_height", 0.0127, Range::positive(), "m");
        c.box.upper_ring_height = b.number_or("upper_ring_height", c.box.ring_height, Range::positive(), "m");
        c.box.gap = b.number_or("gap", 0.0, Range::non_negative(), "m");
        c.box.wall_thickness = b.number_or("wall_thickness", 0.020, Range::positive(), "m");
        c.box.lid_tilt = b.number_or("lid_tilt", 0.0, Range::closed(0.0, 1.0), "- (0: fixed lid, 1: free to tilt)");
        c.box.lid_max_tilt = b.number_or("lid_max_tilt", 0.05, Range::open(0.0, 0.5), "rad");
        c.box.ring_material = 1;
        c.box.plate_material = (root.has("plate_material") || root.has("plate_contact")) ? 2 : 1;
    }
    {
        const JsonReader s = root.at("sample");
        s.require_object();
        s.only_keys({"radius", "height", "count", "seed", "solid_fraction_guess", "preparation"});
        c.sample.radius = read_radius_spec(s.at("radius"));
        const std::string which = s.one_of_keys({"height", "count"});
        if (which == "height") c.sample.height = s.number("height", Range::positive(), "m");
        else c.sample.count = s.integer("count", 1, static_cast<std::int64_t>(k_max_sample_particles));
        c.sample.seed = static_cast<std::uint64_t>(s.integer_or("seed", 1, 0, std::numeric_limits<std::int64_t>::max()));
        c.sample.solid_fraction_guess = s.number_or("solid_fraction_guess", 0.58, Range::open(0.0, 0.74), "-");
        if (s.has("preparation")) read_preparation(s, c);
        const double rmin = c.sample.radius.min;
        if (c.box.gap > 2.0 * rmin) {
            const std::string msg = "the ring gap /box/gap = " + format_number(c.box.gap * 1e3, 6) +
                                    " mm is wider than the smallest particle (diameter " + format_number(2e3 * rmin, 6) +
                                    " mm): particles can escape through it";
            if (!c.allow_leaky_gap)
                root.at("box").fail("gap", msg + "; use a smaller gap, or set /box/allow_leaky_gap to true to run anyway (lost particles are counted)");
            c.warnings.push_back(msg);
        }
        // ASTM D3080: a box at least ten of the largest grains wide
        if (const double across = c.box.width / (2.0 * c.sample.radius.largest()); across < 10.0 * (1.0 - 1e-9))
            c.warnings.push_back("the box (/box/width " + format_number(c.box.width * 1e3, 6) + " mm) is " +
                                 format_number(across, 3) +
                                 " of the largest spheres wide (/sample/radius): below the 10 a shear box should be "
                                 "(ASTM D3080), the walls take much of the shear and one packing differs much from "
                                 "another; use smaller spheres or a wider box");
        const double top_limit = c.box.ring_height + c.box.gap + c.box.upper_ring_height;
        // the bed reaches a diameter above the shear plane, and its rough top
        // up to one more: with less room than two diameters no height fits
        const double plane = c.box.ring_height + c.box.gap, d_max = 2.0 * c.sample.radius.max;
        if (c.sample.height && top_limit - plane < 2.0 * d_max)
            root.at("box").fail("upper_ring_height",
                                "expected an upper ring at least two particle diameters high (" +
                                    format_number(2e3 * d_max, 6) + " mm for spheres of up to " +
                                    format_number(1e3 * d_max, 6) +
                                    " mm: the sample must reach one diameter above the shear plane, and its settled "
                                    "top lies up to one more above that), got " +
                                    format_number((top_limit - plane) * 1e3, 6) +
                                    " mm above the shear plane; raise /box/upper_ring_height or use smaller "
                                    "/sample/radius");
        if (c.sample.height && *c.sample.height <= c.box.ring_height + c.box.gap + 2.0 * c.sample.radius.max)
            s.fail("height", "expected a sample higher than the shear plane by at least one particle diameter (> " +
                                 format_number((c.box.ring_height + c.box.gap + 2.0 * c.sample.radius.max) * 1e3, 6) +
                                 " mm), got " + format_number(*c.sample.height * 1e3, 6) + " mm");
        if (c.sample.height && *c.sample.height >= top_limit)
            s.fail("height", "expected a sample lower than the top of the upper ring (" + format_number(top_limit * 1e3, 6) +
                                 " mm), got " + format_number(*c.sample.height * 1e3, 6) + " mm");
        if (2.0 * c.sample.radius.max >= 0.5 * c.box.width)
            s.fail("radius", "expected particles smaller than a quarter of the box width, got diameter " +
                                 format_number(2e3 * c.sample.radius.max, 6) + " mm");
        // the particle count a height makes (as study/protocol/packing.cpp
        // and radius_expansion.cpp compute it), before anything is allocated
        if (c.sample.height) {
            const bool grown = c.sample.preparation.method == SamplePreparation::Method::radius_expansion;
            const double fraction = grown ? c.sample.preparation.target_solid_fraction : c.sample.solid_fraction_guess;
            const double n = *c.sample.height * sample_area(c.box) * fraction / c.sample.radius.mean_volume();
            std::string radii = format_number(c.sample.radius.min * 1e3, 6);
            if (c.sample.radius.max > c.sample.radius.min) radii += "-" + format_number(c.sample.radius.max * 1e3, 6);
            if (!(n <= k_max_sample_particles))
                s.fail("height", "gives about " + format_number(n, 3) + " particles (/sample/height " +
                                     format_number(*c.sample.height * 1e3, 6) + " mm x the area of /box/width " +
                                     format_number(c.box.width * 1e3, 6) + " mm x " +
                                     (grown ? "/sample/preparation/target_solid_fraction " : "/sample/solid_fraction_guess ") +
                                     format_number(fraction, 3) + " / the mean volume of /sample/radius, " + radii +
                                     " mm), above the bound of " +
                                     format_number(k_max_sample_particles, 3) +
                                     " particles; use a narrower /box/width, a lower /sample/height or larger "
                                     "/sample/radius");
        }
    }
    {
        const JsonReader p = root.at("protocol");
        p.require_object();
        p.only_keys({"time_step", "settle_speed", "settle_max_time", "settle_check_every", "settle_damping",
                     "settle_rayleigh_fraction", "normal_load",
                     "load_tolerance", "load_hold_time", "load_max_time", "load_max_velocity", "load_fast_velocity",
                     "load_fast_fraction", "shear_speed", "max_displacement",
                     "record_every", "reequilibrate_time", "max_steps", "settle_material", "settle_friction", "settle_rolling_friction", "servo"});
        ShearProtocol& q = c.protocol;
        if (const auto t = p.find("time_step"); t && t->json().is_object()) {
            // a step that follows the material: a fraction of the Rayleigh
            // step of the smallest sphere of the case (/sample/radius/min) in
            // the soil material, so that a calibration or a study that moves
            // the shear modulus or the radius keeps the same stability margin
            t->only_keys({"rayleigh_fraction"});
            q.time_step_rayleigh_fraction = t->number("rayleigh_fraction", Range::open_closed(0.0, 0.5), "-");
            q.time_step = *q.time_step_rayleigh_fraction *
                          rayleigh_time_step(c.sample.radius.min, c.material.density, c.material.shear_modulus,
                                             c.material.poisson_ratio);
        } else {
            q.time_step = p.number_or("time_step", q.time_step, Range::positive(), "s");
        }
        if (p.has("settle_material")) q.settle_material = read_material(p.at("settle_material"), "soil");
        // The step against the Rayleigh step of the smallest sphere
        // (/sample/radius/min) in each material it runs with: the case's own
        // /material (re-equilibration, loading, shearing) and the settling's
        // /protocol/settle_material (the settling step is never below
        // time_step). Refused here, before any settling; the run checks it
        // again on the spheres present.
        const auto check_rayleigh = [&](const Material& m, const std::string& where) {
            const double r = c.sample.radius.min;
            const double t_r = rayleigh_time_step(r, m.density, m.shear_modulus, m.poisson_ratio);
            if (!(q.time_step <= t_r))
                p.fail("time_step",
                       "expected a step <= the Rayleigh step " + format_number(t_r, 6) +
                           " s of the smallest sphere (/sample/radius/min " + format_number(r * 1e3, 6) + " mm) in " +
                           where + " (shear_modulus " + format_number(m.shear_modulus, 6) + " Pa, density " +
                           format_number(m.density, 6) + " kg/m^3, poisson_ratio " + format_number(m.poisson_ratio, 6) +
                           "), got " + format_number(q.time_step, 6) + " s (" + format_number(q.time_step / t_r, 4) +
                           " times it); use a smaller /protocol/time_step, or {\"rayleigh_fraction\": f} with f <= 0.5 "
                           "for a step that follows /material");
        };
        check_rayleigh(c.material, "/material");
        check_rayleigh(q.settle_material, p.has("settle_material")
                                              ? "/protocol/settle_material, the material the sample is settled with"
                                              : "the material the sample is settled with (the default of "
                                                "/protocol/settle_material)");
        q.settle_speed = p.number_or("settle_speed", q.settle_speed, Range::positive(), "m/s");
        q.settle_max_time = p.number_or("settle_max_time", q.settle_max_time, Range::positive(), "s");
        q.settle_check_every = p.number_or("settle_check_every", q.settle_check_every, Range::positive(), "s");
        q.settle_damping = p.number_or("settle_damping", q.settle_damping, Range{0.0, 1.0, false, true}, "-");
        q.settle_rayleigh_fraction =
            p.number_or("settle_rayleigh_fraction", q.settle_rayleigh_fraction, Range::closed(0.0, 0.5), "-");
        q.normal_load = p.number_or("normal_load", q.normal_load, Range::positive(), "N");
        q.load_tolerance = p.number_or("load_tolerance", q.load_tolerance, Range::open(0.0, 0.5), "-");
        q.load_hold_time = p.number_or("load_hold_time", q.load_hold_time, Range::non_negative(), "s");
        q.load_max_time = p.number_or("load_max_time", q.load_max_time, Range::positive(), "s");
        q.load_max_velocity = p.number_or("load_max_velocity", q.load_max_velocity, Range::positive(), "m/s");
        q.load_fast_velocity = p.number_or("load_fast_velocity", q.load_fast_velocity, Range::positive(), "m/s");
        q.load_fast_fraction = p.number_or("load_fast_fraction", q.load_fast_fraction, Range{0.0, 1.0, false, true}, "-");
        q.shear_speed = p.number_or("shear_speed", q.shear_speed, Range::positive(), "m/s");
        q.max_displacement = p.number_or("max_displacement", q.max_displacement, Range::positive(), "m");
        q.record_every = p.number_or("record_every", q.record_every, Range::positive(), "m");
        q.reequilibrate_time = p.number_or("reequilibrate_time", q.reequilibrate_time, Range::non_negative(), "s");
        // every stage's step count below a stated bound, so that an absurd
        // but well-typed value (a time of 1e300 s, a speed of 1e-300 m/s) is
        // refused before running instead of running without end
        q.max_steps = p.number_or("max_steps", q.max_steps, Range::positive(), "steps");
        const auto check_steps = [&](const char* key, double steps, const std::string& what) {
            if (!(steps <= q.max_steps))
                p.fail(key, "gives " + format_number(steps, 4) + " steps (" + what + ", with time_step " +
                                format_number(q.time_step, 4) + " s), above the bound /protocol/max_steps = " +
                                format_number(q.max_steps, 4) +
                                " steps per stage; set /protocol/max_steps higher to run it anyway");
        };
        check_steps("reequilibrate_time", q.reequilibrate_time / q.time_step, "reequilibrate_time / time_step");
        check_steps("settle_max_time", q.settle_max_time / q.time_step, "settle_max_time / time_step");
        check_steps("load_max_time", q.load_max_time / q.time_step, "load_max_time / time_step");
        check_steps("shear_speed", q.max_displacement / (q.shear_speed * q.time_step),
                    "max_displacement / (shear_speed x time_step)");
        // The ring's travel per step, at most 1 % of the smallest sphere's
        // radius. A contact carries its load at an overlap of a few % of a
        // radius (below ~4 % at the highest load of enschede_sand.json,
        // data/cases/README.md), built up over many steps; a ring that
        // advances 1 % of a radius a step pushes a sphere through that whole
        // working overlap in a few steps, so the forces follow the step and
        // not the contact law, and the curve is no quasi-static test (1e3 m/s
        // gave a "peak" at 520 mm of a 3 mm travel). The bound is about 50
        // times the default travel (0.05 m/s x 5e-6 s = 0.25 um, 0.019 % of
        // 1.33 mm): 2.66 m/s with the default step and radii.
        constexpr double k_max_travel_per_step = 0.01;  // of /sample/radius/min
        const double travel = q.shear_speed * q.time_step;
        if (!(travel <= k_max_travel_per_step * c.sample.radius.min))
            p.fail("shear_speed",
                   "moves the ring " + format_number(travel * 1e3, 4) + " mm per time step (shear_speed x time_step, "
                   "with time_step " + format_number(q.time_step, 4) + " s), more than 1 % of the smallest sphere's "
                   "radius (/sample/radius/min " + format_number(c.sample.radius.min * 1e3, 6) +
                   " mm); expected a shear_speed <= " +
                   format_number(k_max_travel_per_step * c.sample.radius.min / q.time_step, 4) +
                   " m/s for a quasi-static test, got " + format_number(q.shear_speed, 6) + " m/s");
        if (q.max_displacement >= 0.5 * c.box.width)
            p.fail("max_displacement", "expected less than half the box width (" + format_number(500.0 * c.box.width, 6) +
                                           " mm), got " + format_number(q.max_displacement * 1e3, 6) + " mm");
        if (c.box.wall_thickness < q.max_displacement)
            c.warnings.push_back("/box/wall_thickness (" + format_number(c.box.wall_thickness * 1e3, 6) +
                                 " mm) is less than /protocol/max_displacement: the ring ends will not cover the "
                                 "openings the offset makes, and particles may escape (they are counted)");
        if (q.record_every > q.max_displacement)
            p.fail("record_every", "expected at most max_displacement, got " + format_number(q.record_every, 6) + " m");
        if (p.has("settle_friction"))
            q.settle_friction = p.number("settle_friction", Range::non_negative(), "-");
        if (p.has("settle_rolling_friction"))
            q.settle_rolling_friction = p.number("settle_rolling_friction", Range::non_negative(), "-");
        if (p.has("servo")) {
            const JsonReader s = p.at("servo");
            s.require_object();
            s.only_keys({"gain", "alpha", "max_velocity", "approach_velocity"});
            q.servo.gain = s.number_or("gain", q.servo.gain, Range::open_closed(0.0, 1.0), "-");
            q.servo.alpha = s.number_or("alpha", q.servo.alpha, Range::open_closed(0.0, 1.0), "-");
            q.servo.max_velocity = s.number_or("max_velocity", q.servo.max_velocity, Range::positive(), "m/s");
            q.servo.approach_velocity = s.number_or("approach_velocity", q.servo.approach_velocity, Range::positive(), "m/s");
        }
        // A dilating sample lifts the lid at tan(psi) times the shear speed;
        // a cap below that holds the sample down and raises the normal load
        // (a dense Enschede specimen at 0.05 m/s: 40 % above the load and a
        // peak of 797 N under the 0.02 m/s cap, 9 % and 656 N under 0.05 m/s).
        // Unless the case sets it, the shear stage's cap is at least the
        // shear speed (tan(psi) up to 1). The loading and the lid's tilt keep
        // the servo's own cap.
        q.shear_lid_max_velocity = (p.has("servo") && p.at("servo").has("max_velocity"))
                                       ? q.servo.max_velocity
                                       : std::max(q.servo.max_velocity, q.shear_speed);
    }
    if (c.bonded) {
        try {
            validate_bond_parameters(c.bonds, case_materials(c), "/bond");
        } catch (const std::invalid_argument& e) {
            throw SpecError(file, "/bond", e.what());
        }
        // values that cannot give data: against the spheres they join and the step
        if (const auto bad = implausible_bond_pair(c.bonds.pairs.front(),
                                                   {c.sample.radius.min, c.sample.radius.max, c.material.density,
                                                    c.protocol.time_step, "/protocol/time_step"}))
            root.at("bond").fail(bad->key, bad->what);
    }
    return c;
}

ShearCase load_shear_case(const std::string& path, const std::vector<std::string>& overrides) {
    nlohmann::json doc = load_json_file(path);
    for (const std::string& o : overrides) apply_override(doc, o, path);
    return read_shear_case(doc, path);
}

MaterialTable case_materials(const ShearCase& c) {
    MaterialTable t;
    const int s = t.add(c.material);
    const int w = t.add(c.wall_material);
    t.set_interaction(s, s, c.contact);
    t.set_interaction(s, w, c.wall_contact);
    t.set_interaction(w, w, c.wall_contact);
    if (c.plate_material || c.plate_contact) {
        const int pl = t.add(c.plate_material.value_or(Material{"plate", c.wall_material.shear_modulus,
                                                               c.wall_material.poisson_ratio, c.wall_material.density}));
        const InteractionProps pc = c.plate_contact.value_or(c.wall_contact);
        t.set_interaction(s, pl, pc);
        t.set_interaction(w, pl, pc);
        t.set_interaction(pl, pl, pc);
    }
    return t;
}

}  // namespace shearlab
