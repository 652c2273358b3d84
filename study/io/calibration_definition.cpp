#include "study/io/calibration_definition.hpp"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <set>
#include <stdexcept>

#include "geometry/shear_box.hpp"
#include "study/io/json_reader.hpp"
#include "study/io/shear_case.hpp"
#include "study/io/study_definition.hpp"

namespace shearlab {

namespace {

constexpr double k_g = 9.81;  // m/s^2, as the DST-1 software turns the weight applied into a load

CsvColumns read_columns(const JsonReader& r) {
    r.require_object();
    r.only_keys({"displacement", "shear_force", "shear_stress", "vertical_displacement", "displacement_unit",
                 "force_unit", "stress_unit", "stress_area", "vertical_unit", "delimiter", "decimal", "header_line",
                 "repeated_displacement"});
    CsvColumns c;
    c.displacement = r.string_or("displacement", c.displacement);
    if (r.has("shear_stress") && (r.has("shear_force") || r.has("force_unit")))
        r.fail("shear_stress", "expected either a shear force column (shear_force, force_unit) or a shear stress "
                               "column (shear_stress, stress_unit, stress_area), got both");
    c.shear_force = r.string_or("shear_force", c.shear_force);
    if (r.has("shear_stress")) {
        c.shear_stress = r.string("shear_stress");
        c.stress_unit = r.choice_or("stress_unit", c.stress_unit, {"Pa", "kPa", "MPa", "psi"});
        c.stress_area = r.choice("stress_area", {"corrected", "initial"});
    } else {
        for (const char* k : {"stress_unit", "stress_area"})
            if (r.has(k)) r.fail(k, "expected only with a shear_stress column");
    }
    c.delimiter = r.choice_or("delimiter", c.delimiter, {"auto", ",", ";", "tab", "\t"});
    if (c.delimiter == "tab") c.delimiter = "\t";
    c.decimal = r.choice_or("decimal", c.decimal, {".", ","});
    c.header_line = static_cast<std::size_t>(r.integer_or("header_line", 0, 1, 100000));
    c.repeated_displacement = r.choice_or("repeated_displacement", c.repeated_displacement, {"refuse", "mean"});
    c.vertical_displacement = r.string_or("vertical_displacement", "");
    c.displacement_unit = r.choice_or("displacement_unit", c.displacement_unit, {"mm", "m", "um", "in"});
    c.force_unit = r.choice_or("force_unit", c.force_unit, {"N", "kN", "lbf", "kgf"});
    if (r.has("vertical_unit") && c.vertical_displacement.empty())
        r.fail("vertical_unit", "expected only with a vertical_displacement column");
    c.vertical_unit = r.choice_or("vertical_unit", c.vertical_unit, {"mm", "m", "um", "in"});
    // one column, one role
    const std::string force_key = c.shear_stress.empty() ? "shear_force" : "shear_stress";
    const std::string force_col = c.shear_stress.empty() ? c.shear_force : c.shear_stress;
    if (force_col == c.displacement)
        r.fail(force_key, "expected another column than the displacement's (\"" + c.displacement + "\"), got the same");
    if (!c.vertical_displacement.empty() && (c.vertical_displacement == c.displacement || c.vertical_displacement == force_col))
        r.fail("vertical_displacement", "expected a column of its own, got \"" + c.vertical_displacement +
                                            "\", which is already the " +
                                            (c.vertical_displacement == c.displacement ? "displacement" : force_key));
    return c;
}

// The "preparation" object of r over `base`: the keys it gives replace
// base's (the definition's own over the defaults, a test's over the
// definition's).
PreparationOptions read_preparation(const JsonReader& r, const PreparationOptions& base) {
    PreparationOptions p = base;
    if (!r.has("preparation")) return p;
    const JsonReader q = r.at("preparation");
    q.require_object();
    q.only_keys({"zero_force_points", "displacement_origin", "resample_step"});
    const auto k = q.integer_or("zero_force_points", static_cast<long long>(base.zero_force_points.value_or(0)), 0, 1000);
    p.zero_force_points = k > 0 ? std::optional<std::size_t>(static_cast<std::size_t>(k)) : std::nullopt;
    p.displacement_origin = q.boolean_or("displacement_origin", base.displacement_origin);
    if (q.has("resample_step")) p.resample_step_m = q.number("resample_step", Range::positive(), "m");
    return p;
}

PreparationOptions default_preparation() {
    PreparationOptions p;
    p.zero_force_points = 3;
    p.displacement_origin = true;
    return p;
}

CalibrationTestSpec read_test(const JsonReader& r, const std::string& base_dir, const PreparationOptions& prep,
                              const ShearCase& base) {
    r.require_object();
    r.only_keys({"name", "file", "format", "columns", "stage", "normal_load", "held_out", "solid_fraction",
                 "specimen_height", "preparation"});
    CalibrationTestSpec t;
    t.name = r.string("name");
    if (!is_column_name(t.name))
        r.fail("name", "expected an identifier of lower-case letters, digits and '_' (it names files and columns), "
                       "got \"" + t.name + "\"");
    const std::string file = r.string("file");
    t.file = std::filesystem::path(file).is_absolute() ? file : (std::filesystem::path(base_dir) / file).string();
    t.format = r.choice("format", {"csv", "dst1_ini"});
    t.held_out = r.boolean_or("held_out", false);
    t.normal_load_N = r.optional_number("normal_load", Range::positive(), "N");
    if (t.format == "dst1_ini" && r.has("columns")) r.fail("columns", "only a csv test takes \"columns\"");
    if (t.format == "csv" && r.has("stage"))
        r.fail("stage", "only a dst1_ini test takes \"stage\" (the shearing stage to read)");
    Dst1ReadOptions dst1;
    if (r.has("stage")) dst1.stage = r.string("stage");
    const PreparationOptions preparation = read_preparation(r, prep);
    // where a preparation key was given: the test's own, else the definition's
    const auto fail_preparation = [&](const char* key, const std::string& what) {
        if (r.has("preparation") && r.at("preparation").has(key)) r.at("preparation").fail(key, what);
        throw SpecError(r.file(), "/preparation/" + std::string(key), what + " (for test \"" + t.name + "\")");
    };
    try {
        if (t.format == "csv") {
            CsvReadOptions o;
            if (r.has("columns")) o.columns = read_columns(r.at("columns"));
            o.normal_load_N = t.normal_load_N;
            // a stress record becomes a force on the case's own box
            if (!o.columns.shear_stress.empty()) {
                o.specimen_width_m = base.box.width;
                o.box_shape = base.box.shape == ShearBoxSpec::Shape::square ? BoxShape::square : BoxShape::circular;
            }
            t.measured = read_measured_csv(t.file, o);
        } else {
            t.measured = read_measured_dst1(t.file, dst1);
        }
    } catch (const SpecError&) {
        throw;
    } catch (const std::exception& e) {
        r.fail("file", std::string("expected a readable measured curve, got: ") + e.what());
    }
    // the preparation, checked against the record it prepares
    if (preparation.zero_force_points && *preparation.zero_force_points > t.measured.size())
        fail_preparation("zero_force_points", "expected at most the record's " + std::to_string(t.measured.size()) +
                                                  " points, got " + std::to_string(*preparation.zero_force_points));
    if (preparation.resample_step_m) {
        const double h = *preparation.resample_step_m;
        const double span = t.measured.displacement_m.back() - t.measured.displacement_m.front();
        const double n = std::floor(span / h + 1e-9) + 1.0;
        if (n < static_cast<double>(k_min_measured_points) || n > static_cast<double>(k_max_resampled_points))
            fail_preparation("resample_step",
                             "expected a step (m) that puts " + std::to_string(k_min_measured_points) + " to " +
                                 std::to_string(k_max_resampled_points) + " points on the record's " +
                                 format_number(span * 1e3, 6) + " mm (" + format_number(span / (k_max_resampled_points - 1), 3) +
                                 " to " + format_number(span / (k_min_measured_points - 1), 3) + " m), got " +
                                 format_number(h, 6) + " m, " + format_number(n, 6) + " points");
    }
    try {
        t.measured = prepare_measured(t.measured, preparation);
    } catch (const std::exception& e) {
        r.fail("file", std::string("expected a curve the preparation can take, got: ") + e.what());
    }
    {
        const auto [lo, hi] = std::minmax_element(t.measured.shear_force_N.begin(), t.measured.shear_force_N.end());
        if (!(*hi > *lo))
            r.fail("file", "the file '" + t.file + "' has a shear force that never varies (" +
                               format_number(*lo, 6) + " N at every point): nothing to fit");
        const double travel = t.measured.displacement_m.back();
        if (travel >= 0.5 * base.box.width)
            r.fail("file", "the file '" + t.file + "' reaches a shear displacement of " +
                               format_number(travel * 1e3, 6) + " mm, half the base case's box (/box/width " +
                               format_number(base.box.width * 1e3, 6) +
                               " mm) or more: check the displacement unit, or the box");
    }
    if (t.measured.specimen_width_m) {
        const double w = *t.measured.specimen_width_m, wc = base.box.width;
        const bool square = base.box.shape == ShearBoxSpec::Shape::square;
        const bool same_shape = (t.measured.box_shape == BoxShape::square) == square;
        if (!same_shape || std::abs(w - wc) > 1e-3 * wc)
            r.fail("file", "the file '" + t.file + "' is a test in a " +
                               (t.measured.box_shape == BoxShape::square ? "square" : "circular") + " box of " +
                               format_number(w * 1e3, 6) + " mm, the base case's box (/box/shape, /box/width) is " +
                               (square ? "square" : "circular") + " of " + format_number(wc * 1e3, 6) +
                               " mm: every force scales with the box's area, so set \"box.width\" (and "
                               "\"box.shape\") in \"set\" to the file's box, or use a case of that box");
    }
    if (!t.measured.load_conflict.empty()) {
        if (!t.normal_load_N)
            r.fail("normal_load", "expected the normal load in N: the file '" + t.file +
                                      "' states it differently (" + t.measured.load_conflict +
                                      ", more than 1 % apart), so give the load the test ran under");
        t.measured.notes.push_back("the file states its load differently (" + t.measured.load_conflict +
                                   "); /normal_load " + format_number(*t.normal_load_N, 6) + " N is used");
    } else if (t.normal_load_N && t.measured.normal_load_N &&
               std::abs(*t.normal_load_N - *t.measured.normal_load_N) > 0.01 * *t.measured.normal_load_N) {
        t.measured.notes.push_back("/normal_load " + format_number(*t.normal_load_N, 6) + " N replaces the file's " +
                                   format_number(*t.measured.normal_load_N, 6) + " N");
    }
    if (t.normal_load_N) t.normal_load = *t.normal_load_N;
    else if (t.measured.normal_load_N) t.normal_load = *t.measured.normal_load_N;
    else if (t.measured.normal_stress_Pa && t.measured.specimen_width_m)
        t.normal_load = *t.measured.normal_stress_Pa *
                        shear_plane_area(t.measured.box_shape, *t.measured.specimen_width_m, 0.0);
    else
        r.fail("normal_load", "expected the normal load in N: the file '" + t.file + "' does not give it");
    // a normal stress no soil shear test runs under: a unit is wrong
    {
        const double a0 = sample_area(base.box);
        const double sigma = t.normal_load / a0;
        if (sigma < k_min_normal_stress_Pa || sigma > k_max_normal_stress_Pa)
            r.fail(t.normal_load_N ? "normal_load" : "file",
                   "a normal load of " + format_number(t.normal_load, 6) + " N on the base case's box (" +
                       format_number(a0 * 1e6, 6) + " mm^2) is a normal stress of " + format_number(sigma * 1e-3, 6) +
                       " kPa: expected 0.01 to 10,000 kPa for a soil shear test (is the load in N?)");
    }
    // a record that cannot be a shear test as read: a unit or a sign is wrong
    {
        const auto [lowest, highest] =
            std::minmax_element(t.measured.shear_force_N.begin(), t.measured.shear_force_N.end());
        const double peak = *highest;
        const double travel = t.measured.displacement_m.back() - t.measured.displacement_m.front();
        const std::string units = t.format == "csv" ? " (/columns/force_unit, default N)" : "";
        if (!(peak > -*lowest))
            r.fail("file", "the file '" + t.file + "' has a shear force mostly below zero (from " +
                               format_number(*lowest, 6) + " to " + format_number(peak, 6) +
                               " N): a shear test resists the shear; is the force's sign reversed?");
        if (travel < 0.5e-3)
            r.fail("file", "the file '" + t.file + "' covers " + format_number(travel * 1e3, 6) +
                               " mm of shear displacement, less than 0.5 mm: no shear curve" +
                               (t.format == "csv" ? "; is /columns/displacement_unit (default mm) right?" : ""));
        const double ratio = peak / t.normal_load;
        if (ratio < 0.005 || ratio > 50.0)
            r.fail("file", "the file '" + t.file + "' peaks at " + format_number(peak, 6) + " N of shear under " +
                               format_number(t.normal_load, 6) + " N of normal load, a ratio of " +
                               format_number(ratio, 3) + " where a soil gives 0.005 to 50: is the force unit" + units +
                               " or the normal load right?");
    }
    return t;
}

// The test's specimen height from `r`'s "specimen_height" (nullptr: the
// default, "from_file"): see the header.
void read_specimen_height(const JsonReader* r, const nlohmann::json& base_doc, CalibrationTestSpec& t) {
    const bool by_count = base_doc.contains("sample") && base_doc["sample"].contains("count");
    std::string mode = "from_file";
    if (r && r->json().at("specimen_height").is_string()) {
        mode = r->choice("specimen_height", {"from_file", "case"});
    } else if (r) {
        const double h = r->number("specimen_height", Range::open(0.0, 1.0), "m");
        if (by_count)
            r->fail("specimen_height", "the base case sizes its sample by /sample/count: a specimen height needs "
                                       "/sample/height instead (e.g. in \"set\")");
        t.specimen_height_m = h;
        return;
    }
    if (mode == "case" || !t.measured.specimen_height_m) return;
    if (by_count) {
        if (r)
            r->fail("specimen_height", "the base case sizes its sample by /sample/count: \"from_file\" needs "
                                       "/sample/height instead (e.g. in \"set\"), or say \"case\"");
        return;
    }
    t.specimen_height_m = *t.measured.specimen_height_m;
    t.specimen_height_from_file = true;
}

// The test's target solid fraction from `r`'s "solid_fraction": a number, or
// "from_file": the specimen's mass over the solids' mass at full density
// (the base case's particle density, the plan area and height from the file).
void read_solid_fraction(const JsonReader& r, const ShearCase& base, CalibrationTestSpec& t) {
    if (base.sample.preparation.method != SamplePreparation::Method::radius_expansion)
        r.fail("solid_fraction", "a target solid fraction needs a base case prepared to one: set "
                                 "/sample/preparation/method to \"radius_expansion\" (e.g. in \"set\")");
    const Range range = Range::open(0.3, 0.74);
    if (r.json().at("solid_fraction").is_string()) {
        if (r.string("solid_fraction") != "from_file")
            r.fail("solid_fraction", "expected a number in (0.3, 0.74) or \"from_file\", got \"" +
                                         r.string("solid_fraction") + "\"");
        const MeasuredTest& m = t.measured;
        if (!m.specimen_mass_kg || !m.specimen_height_m || !m.specimen_width_m) {
            std::string missing;
            const auto miss = [&missing](bool absent, const char* what) {
                if (absent) missing += (missing.empty() ? "" : ", ") + std::string(what);
            };
            miss(!m.specimen_mass_kg, "the mass (DST-1: Sample Weight)");
            miss(!m.specimen_height_m, "the height (Sample Height)");
            miss(!m.specimen_width_m, "the width (Box Area)");
            r.fail("solid_fraction", "\"from_file\" needs the specimen's mass, height and width, and the file '" +
                                         t.file + "' (test " + t.name + ") does not give " + missing +
                                         " (a DST-1 file writes 0 for a value not entered)");
        }
        const double phi = *m.specimen_mass_kg / (base.material.density *
                                                  shear_plane_area(m.box_shape, *m.specimen_width_m, 0.0) *
                                                  *m.specimen_height_m);
        if (!range.contains(phi))
            r.fail("solid_fraction", "the file '" + t.file + "' gives a solid fraction of " + format_number(phi, 4) +
                                         " (mass " + format_number(*m.specimen_mass_kg * 1e3, 6) + " g, height " +
                                         format_number(*m.specimen_height_m * 1e3, 6) + " mm, particle density " +
                                         format_number(base.material.density, 6) + " kg/m^3), expected " +
                                         range.describe());
        t.solid_fraction = phi;
        t.solid_fraction_from_file = true;
    } else {
        t.solid_fraction = r.number("solid_fraction", range, "- (solids volume / volume)");
    }
}

CalibrationParameterSpec read_parameter(const JsonReader& r, const nlohmann::json& base_doc, const std::string& file) {
    r.require_object();
    r.only_keys({"name", "path", "paths", "min", "max", "scale", "unit"});
    CalibrationParameterSpec p;
    p.name = r.string("name");
    if (!is_column_name(p.name))
        r.fail("name", "expected an identifier of lower-case letters, digits and '_', got \"" + p.name + "\"");
    const std::string which = r.one_of_keys({"path", "paths"});
    if (which == "path") p.paths = {r.string("path")};
    else
        for (const JsonReader& e : r.array("paths", 1)) p.paths.push_back(e.as_string());
    for (const std::string& path : p.paths)
        if (path == "sample.seed" || path == "protocol.normal_load")
            r.fail(which, "'" + path + "' is set by the calibration (seeds, the tests' loads), not fitted");
    p.log_scale = r.choice_or("scale", "linear", {"linear", "log"}) == "log";
    const Range any = p.log_scale ? Range::positive() : Range::any();
    p.lower = r.number("min", any, "the parameter's unit");
    p.upper = r.number("max", any, "the parameter's unit");
    if (!(p.upper > p.lower))
        r.fail("max", "expected a number > min (" + format_number(p.lower) + "), got " + format_number(p.upper));
    const std::string known = case_key_unit(p.paths.front());
    const auto shown_unit = [](const std::string& u) { return u.empty() ? std::string("an unknown unit") : u; };
    for (std::size_t k = 1; k < p.paths.size(); ++k)
        if (const std::string u = case_key_unit(p.paths[k]); u != known)
            r.array("paths", 1)[k].fail("case key '" + p.paths[k] + "' is in " + shown_unit(u) + ", the first path '" +
                                        p.paths.front() + "' in " + shown_unit(known) +
                                        ": one value can only set keys of one unit");
    if (known.empty()) {
        // an unknown path is named as such (with a unit given or not), before
        // its unit is asked for
        nlohmann::json doc = base_doc;
        try {
            set_case_value(doc, p.paths.front(), 0.5 * (p.lower + p.upper), file);
            (void)read_shear_case(doc, file);
        } catch (const SpecError& e) {
            if (which == "path")
                r.fail("path", "expected a number key of the base case, got '" + p.paths.front() + "': " + e.what());
            r.array("paths", 1)[0].fail("expected a number key of the base case, got '" + p.paths.front() + "': " +
                                        e.what());
        }
    }
    if (r.has("unit")) {
        p.unit = r.string("unit");
        if (!known.empty() && p.unit != known)
            r.fail("unit", "case key '" + p.paths.front() + "' is in " + known + ", got \"" + p.unit +
                               "\" (leave \"unit\" out, or give \"" + known + "\")");
    } else {
        p.unit = known;
        if (p.unit.empty())
            r.fail("unit", "expected a unit string (\"-\" for a dimensionless number) for case key '" +
                               p.paths.front() + "', got none");
    }
    return p;
}

}  // namespace

std::size_t CalibrationDefinition::fitted_tests() const {
    return static_cast<std::size_t>(std::count_if(tests.begin(), tests.end(),
                                                  [](const CalibrationTestSpec& t) { return !t.held_out; }));
}

nlohmann::json calibration_case_doc(const CalibrationDefinition& d, const std::vector<double>& values,
                                    const CalibrationTestSpec& test, std::uint64_t seed) {
    nlohmann::json doc = d.base_doc;
    for (std::size_t i = 0; i < d.parameters.size(); ++i)
        for (const std::string& path : d.parameters[i].paths) set_case_value(doc, path, values.at(i), d.file);
    set_case_value(doc, "protocol.normal_load", test.normal_load, d.file);
    // travel: the measured curve's last displacement plus two recording steps
    const double record = doc["protocol"].value("record_every", 5e-5);
    const double travel = test.measured.displacement_m.back() + 2.0 * record;
    const double base_travel = doc["protocol"].value("max_displacement", 0.0);
    if (!(base_travel >= travel)) set_case_value(doc, "protocol.max_displacement", travel, d.file);
    set_case_value(doc, "sample.seed", seed, d.file);
    if (test.specimen_height_m) set_case_value(doc, "sample.height", *test.specimen_height_m, d.file);
    if (test.solid_fraction)
        set_case_value(doc, "sample.preparation.target_solid_fraction", *test.solid_fraction, d.file);
    return doc;
}

CalibrationDefinition read_calibration(const nlohmann::json& doc, const std::string& file, const std::string& base_dir) {
    const JsonReader root(doc, file);
    root.require_object();
    root.only_keys(calibration_keys());
    CalibrationDefinition d;
    d.file = file;
    d.source = doc;
    d.description = root.string_or("description", "");
    d.base_case_file = root.string("base_case");
    const std::filesystem::path bp = std::filesystem::path(base_dir) / d.base_case_file;
    try {
        d.base_doc = load_json_file(bp.string());
    } catch (const std::exception& e) {
        root.fail("base_case", std::string("expected a readable case file, got: ") + e.what());
    }
    if (const std::string why = not_a_case_file(d.base_doc, bp.string()); !why.empty()) root.fail("base_case", why);
    if (root.has("set")) {
        const JsonReader set = root.at("set");
        set.require_object();
        for (const auto& [k, v] : set.json().items()) {
            if (k == "sample.seed" || k == "protocol.normal_load")
                set.fail(k, "'" + k + "' is set by the calibration for every run (" +
                                (k == "sample.seed" ? "the seeds: /seeds" : "each test's load: /tests/i/normal_load") +
                                "), so a value here would be ignored: remove it");
            try {
                set_case_value(d.base_doc, k, v, file);
            } catch (const SpecError& e) {
                set.fail(k, e.what());
            }
        }
    }
    ShearCase base;
    try {
        base = read_shear_case(d.base_doc, bp.string());
    } catch (const SpecError& e) {
        // a value "set" gave is named at its key in "set"
        if (root.has("set") && root.at("set").json().is_object())
            for (const auto& [k, v] : root.at("set").json().items()) {
                if (pointer_within(e.path(), case_key_pointer(k))) {
                    const std::string prefix = e.file() + ": " + e.path() + ": ";
                    const std::string what = e.what();
                    root.at("set").fail(k, "makes the base case invalid (" + e.path() + "): " +
                                               (what.rfind(prefix, 0) == 0 ? what.substr(prefix.size()) : what));
                }
            }
        root.fail(root.has("set") ? "set" : "base_case", std::string("the base case is not valid: ") + e.what());
    }

    const PreparationOptions prep = read_preparation(root, default_preparation());
    std::set<std::string> names;
    for (const JsonReader& e : root.array("tests", 1)) {
        CalibrationTestSpec t = read_test(e, base_dir, prep, base);
        if (e.has("solid_fraction")) read_solid_fraction(e, base, t);
        else if (root.has("solid_fraction")) read_solid_fraction(root, base, t);
        read_specimen_height(e.has("specimen_height") ? &e : root.has("specimen_height") ? &root : nullptr,
                             d.base_doc, t);
        if (!names.insert(t.name).second) e.fail("name", "expected a unique test name, got \"" + t.name + "\" twice");
        for (const CalibrationTestSpec& u : d.tests) {
            std::error_code ec;
            if (std::filesystem::equivalent(u.file, t.file, ec) && u.measured.stage == t.measured.stage &&
                u.measured.displacement_m == t.measured.displacement_m &&
                u.measured.shear_force_N == t.measured.shear_force_N)
                e.fail("file", "expected each measured test once: '" + t.file + "' is test \"" + u.name +
                                   "\" already (it would count twice in the fit)");
        }
        d.tests.push_back(std::move(t));
    }
    if (d.fitted_tests() == 0) root.fail("tests", "expected at least one test that is not held out, got none");

    std::set<std::string> pnames, ppaths;
    for (const JsonReader& e : root.array("parameters", 1)) {
        CalibrationParameterSpec p = read_parameter(e, d.base_doc, file);
        if (!pnames.insert(p.name).second) e.fail("name", "expected a unique parameter name, got \"" + p.name + "\" twice");
        for (const std::string& q : p.paths)
            if (!ppaths.insert(q).second) e.fail("path", "case key '" + q + "' is set by two parameters");
        if (root.has("set"))
            for (const std::string& q : p.paths)
                if (root.at("set").json().contains(q))
                    e.fail("path", "case key '" + q + "' is fitted here and also set in \"set\" (the fit would overwrite "
                                   "it): remove it from one of them");
        d.parameters.push_back(std::move(p));
    }
    if (d.parameters.size() > 8) root.fail("parameters", "expected at most 8 parameters, got " +
                                                             std::to_string(d.parameters.size()));

    if (root.has("objective")) {
        const JsonReader o = root.at("objective");
        o.require_object();
        o.only_keys({"peak_force", "displacement_at_peak", "dilation"});
        // weights of terms of order one beside the NRMSE: up to 1e3 times it
        d.weight_peak_force = o.number_or("peak_force", 0.0, Range::closed(0.0, 1e3), "-");
        d.weight_displacement_at_peak = o.number_or("displacement_at_peak", 0.0, Range::closed(0.0, 1e3), "-");
        d.weight_dilation = o.number_or("dilation", 0.0, Range::closed(0.0, 1e3), "-");
    }
    if (d.weight_dilation > 0.0)
        for (std::size_t ti = 0; ti < d.tests.size(); ++ti)
            if (!d.tests[ti].held_out && !d.tests[ti].measured.has_vertical())
                root.at("objective").fail("dilation", "expected the vertical displacement in every fitted test, test \"" +
                                                           d.tests[ti].name + "\" (/tests/" + std::to_string(ti) +
                                                           ") has none" +
                                                           (d.tests[ti].format == "csv"
                                                                ? " (name its column: columns/vertical_displacement)"
                                                                : "") +
                                                           ": the dilation term would be left out");
    if (root.has("metrics")) d.metrics = read_metric_options_at(root.at("metrics"));
    if (root.has("seeds")) {
        const JsonReader s = root.at("seeds");
        s.require_object();
        s.only_keys({"first", "pool"});
        d.first_seed = static_cast<std::uint64_t>(s.integer_or("first", 1, 1, 1'000'000'000));
        d.seed_pool = static_cast<std::uint64_t>(s.integer_or("pool", 0, 0, 1'000'000));
    }
    if (root.has("budget")) {
        const JsonReader b = root.at("budget");
        b.require_object();
        b.only_keys({"points", "initial_points", "batch", "replicates"});
        d.budget = static_cast<std::size_t>(b.integer_or("points", 40, 2, 10000));
        d.initial_points = static_cast<std::size_t>(b.integer_or("initial_points", 0, 0, 10000));
        if (d.initial_points == 1)
            b.fail("initial_points", "expected 0 (the default design) or an integer >= 2 (a surrogate needs two "
                                     "points), got 1");
        d.batch = static_cast<std::size_t>(b.integer_or("batch", 2, 1, 256));
        d.replicates = static_cast<std::size_t>(b.integer_or("replicates", 3, 0, 100));
        const std::size_t n0 = d.initial_points ? d.initial_points
                                                : std::max<std::size_t>(4 * d.parameters.size(), d.parameters.size() + 3);
        const std::size_t least = n0 + k_calibration_refine_steps + d.replicates;
        if (d.budget >= least && d.batch > d.budget - n0)
            b.fail("batch", "expected at most the points left for the search after the initial design (" +
                                std::to_string(d.budget) + " - " + std::to_string(n0) + " = " +
                                std::to_string(d.budget - n0) + "), got " + std::to_string(d.batch));
        if (d.budget < least)
            b.fail("points", "expected a budget of at least the initial design (" + std::to_string(n0) + "), " +
                                 std::to_string(k_calibration_refine_steps) + " refinement steps and the replicates (" +
                                 std::to_string(d.replicates) + "): " + std::to_string(least) + " points, got " +
                                 std::to_string(d.budget));
    }
    if (d.seed_pool != 0 && d.seed_pool < d.replicates)
        root.fail("seeds", "expected a seed pool (/seeds/pool) of at least the replicates (/budget/replicates, " +
                               std::to_string(d.replicates) + (root.has("budget") ? "" : " by default") + "), got " +
                               std::to_string(d.seed_pool));
    if (root.has("stop")) {
        const JsonReader s = root.at("stop");
        s.require_object();
        s.only_keys({"expected_improvement", "patience"});
        d.stop_expected_improvement = s.number_or("expected_improvement", 0.01, Range::non_negative(), "-");
        d.stop_patience = static_cast<std::size_t>(s.integer_or("patience", 2, 1, 100));
    }

    // Every run the calibration can make must be a valid case.
    try {
        check_runs_at_bounds(d, "");
    } catch (const SpecError& e) {
        root.fail("parameters", std::string("a run at the bounds is not a valid case: ") + e.what());
    }
    return d;
}

void check_runs_at_bounds(const CalibrationDefinition& d, const std::string& context) {
    for (const CalibrationTestSpec& t : d.tests)
        for (int corner = 0; corner < 2; ++corner) {
            std::vector<double> v;
            for (const auto& p : d.parameters) v.push_back(corner ? p.upper : p.lower);
            (void)read_shear_case(calibration_case_doc(d, v, t, d.first_seed),
                                  d.file + " [" + context + "test " + t.name + ", parameters at their " +
                                      (corner ? "max" : "min") + "]");
        }
}

const std::vector<std::string>& calibration_keys() {
    static const std::vector<std::string> keys = {"description", "base_case",  "set",      "tests",
                                                  "preparation", "parameters", "objective", "metrics",
                                                  "seeds",       "budget",     "stop",      "solid_fraction",
                                                  "specimen_height"};
    return keys;
}

CalibrationDefinition load_calibration(const std::string& path) {
    const std::string dir = std::filesystem::path(path).parent_path().string();
    return read_calibration(load_json_file(path), path, dir.empty() ? "." : dir);
}

}  // namespace shearlab
