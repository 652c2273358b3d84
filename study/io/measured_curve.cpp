#include "study/io/measured_curve.hpp"

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <functional>
#include <limits>
#include <map>
#include <numbers>
#include <sstream>
#include <string_view>
#include <system_error>

#include "study/io/json_reader.hpp"

namespace shearlab {
namespace {

// g with which the DST-1 software turns its Weight Applied into Stress Applied
// (18 kg on 3600 mm^2 -> 49.05 kPa), so load and stress agree.
constexpr double k_dst1_gravity = 9.81;

std::string compose(const std::string& file, const std::string& where, const std::string& what) {
    if (where.empty()) return file + ": " + what;
    if (std::isdigit(static_cast<unsigned char>(where.front())) != 0) return file + ":" + where + ": " + what;
    return file + ": " + where + ": " + what;
}

std::string_view trim(std::string_view s) {
    const auto ws = [](char c) { return c == ' ' || c == '\t' || c == '\r' || c == '\n'; };
    while (!s.empty() && ws(s.front())) s.remove_prefix(1);
    while (!s.empty() && ws(s.back())) s.remove_suffix(1);
    return s;
}

// A quoted or long text for a message.
std::string shown(std::string_view s) {
    constexpr std::size_t k_max = 40;
    std::string t;
    for (const char c : s.substr(0, k_max)) {  // a control byte (a NUL, a broken file) as \xNN
        const auto u = static_cast<unsigned char>(c);
        if (u < 0x20 || u == 0x7f) {
            char b[8];
            std::snprintf(b, sizeof b, "\\x%02x", u);
            t += b;
        } else {
            t += c;
        }
    }
    if (s.size() > k_max) t += "...";
    return "'" + t + "'";
}

enum class NumberStatus { ok, not_a_number, not_finite };

// The whole (trimmed) text as a double: "1.5", "-2e-3", "+4"; anything left
// over ("12a", "1,5") is not a number; "nan" and "inf" parse but are not finite.
NumberStatus parse_number(std::string_view text, double& out) {
    std::string_view s = trim(text);
    if (!s.empty() && s.front() == '+') {
        s.remove_prefix(1);
        if (!s.empty() && (s.front() == '+' || s.front() == '-')) return NumberStatus::not_a_number;  // "++1", "+-1"
    }
    if (s.empty()) return NumberStatus::not_a_number;
    const char* end = s.data() + s.size();
    const auto [ptr, ec] = std::from_chars(s.data(), end, out);
    if (ec == std::errc::result_out_of_range && ptr == end) {
        // below the smallest double ("1e-400") reads as zero; above the largest is not finite
        const std::string copy(s);
        const double v = std::strtod(copy.c_str(), nullptr);
        if (std::abs(v) <= std::numeric_limits<double>::min()) {
            out = v;
            return NumberStatus::ok;
        }
        return NumberStatus::not_finite;
    }
    if (ec == std::errc::result_out_of_range) return NumberStatus::not_a_number;
    if (ec != std::errc() || ptr != end) return NumberStatus::not_a_number;
    if (!std::isfinite(out)) return NumberStatus::not_finite;
    return NumberStatus::ok;
}

// A CSV field as a number, its decimal mark ',' when `comma`.
NumberStatus parse_field(std::string_view text, bool comma, double& out) {
    if (!comma) return parse_number(text, out);
    std::string q(text);
    std::replace(q.begin(), q.end(), ',', '.');
    return parse_number(q, out);
}

// (`in_csv`: the hint for a decimal comma names the CSV test's "columns";
// a DST-1 file has no such key.)
std::string number_problem(NumberStatus st, std::string_view text, bool in_csv = true) {
    if (trim(text).empty()) return "an empty field where a number was expected";
    if (st == NumberStatus::not_finite) return shown(trim(text)) + " is not a finite number (NaN and inf are refused)";
    const std::string_view t = trim(text);
    // digits around one comma and no point: a decimal comma, most likely
    const std::size_t comma = t.find(',');
    const bool decimal_comma = comma != std::string_view::npos && t.find(',', comma + 1) == std::string_view::npos &&
                               t.find('.') == std::string_view::npos && comma > 0 && comma + 1 < t.size() &&
                               std::isdigit(static_cast<unsigned char>(t[comma - 1])) &&
                               std::isdigit(static_cast<unsigned char>(t[comma + 1]));
    return shown(t) + " is not a number" +
           (!decimal_comma ? std::string()
            : in_csv      ? std::string(" (a decimal comma? set \"decimal\": \",\" in the test's \"columns\")")
                          : std::string(" (a decimal comma? the DST-1 software writes '.' decimals: export the "
                                        "test again with '.' as the decimal mark)"));
}

std::string read_whole_file(const std::string& path) {
    std::error_code ec;
    if (std::filesystem::is_directory(path, ec)) throw MeasuredDataError(path, "", "expected a file, got a directory");
    std::ifstream in(path, std::ios::binary);
    if (!in) throw MeasuredDataError(path, "", "cannot open the file");
    std::ostringstream os;
    os << in.rdbuf();
    return os.str();
}

struct Line {
    std::size_t number;  // 1-based
    std::string_view text;
};

// Lines ended by "\n", "\r\n" or (old Mac exports) "\r" alone.
std::vector<Line> split_lines(const std::string& text) {
    std::vector<Line> lines;
    std::size_t start = 0, n = 1;
    while (start < text.size()) {
        std::size_t end = text.find_first_of("\r\n", start);
        if (end == std::string::npos) end = text.size();
        lines.push_back({n++, std::string_view(text.data() + start, end - start)});
        start = end + (end + 1 < text.size() && text[end] == '\r' && text[end + 1] == '\n' ? 2 : 1);
    }
    if (!lines.empty() && lines.front().text.substr(0, 3) == "\xEF\xBB\xBF") lines.front().text.remove_prefix(3);
    return lines;
}

std::vector<std::string_view> split_fields(std::string_view line, char sep = ',') {
    std::vector<std::string_view> out;
    std::size_t start = 0;
    while (true) {
        const std::size_t c = line.find(sep, start);
        out.push_back(line.substr(start, c == std::string_view::npos ? std::string_view::npos : c - start));
        if (c == std::string_view::npos) break;
        start = c + 1;
    }
    return out;
}

std::string unquote(std::string_view s) {
    s = trim(s);
    if (s.size() >= 2 && s.front() == '"' && s.back() == '"') s = s.substr(1, s.size() - 2);
    return std::string(s);
}

// The fields of a CSV line split at `sep` outside double quotes, each trimmed
// and unquoted ("Force, N" in quotes stays one field; "" inside quotes is one
// quote). false when a quote is left open.
bool csv_fields(std::string_view line, char sep, std::vector<std::string>& out) {
    out.clear();
    std::string cur;
    bool quoted = false;
    for (std::size_t i = 0; i < line.size(); ++i) {
        const char ch = line[i];
        if (quoted) {
            if (ch != '"') {
                cur += ch;
            } else if (i + 1 < line.size() && line[i + 1] == '"') {
                cur += '"';
                ++i;
            } else {
                quoted = false;
            }
        } else if (ch == '"') {
            quoted = true;
        } else if (ch == sep) {
            out.emplace_back(trim(cur));
            cur.clear();
        } else {
            cur += ch;
        }
    }
    out.emplace_back(trim(cur));
    return !quoted;
}

// How often `sep` occurs in `line` outside double quotes.
std::size_t count_outside_quotes(std::string_view line, char sep) {
    std::size_t n = 0;
    bool quoted = false;
    for (const char ch : line) {
        if (ch == '"') quoted = !quoted;
        else if (ch == sep && !quoted) ++n;
    }
    return n;
}

enum class UnitKind { length, force, stress };

const char* kind_name(UnitKind k) {
    return k == UnitKind::length ? "a length" : k == UnitKind::force ? "a force" : "a stress";
}

// A unit a column's name or a units row states: the text in its last
// brackets ("Displacement (mm)", "Force [kN]"), after its last comma
// ("Force, N"), or after its last '_' or space ("shear_force_N"); the unit
// and its kind when the text is one this reader knows, nullopt otherwise.
std::optional<std::pair<std::string, UnitKind>> unit_in_name(std::string_view name) {
    std::string_view t = trim(name);
    std::string_view tok;
    bool suffix = false;  // the text after '_' or a space: the unit exactly as written, and not "in"
    if (!t.empty() && (t.back() == ')' || t.back() == ']')) {
        const char open = t.back() == ')' ? '(' : '[';
        const std::size_t o = t.rfind(open);
        if (o == std::string_view::npos) return std::nullopt;
        tok = trim(t.substr(o + 1, t.size() - o - 2));
    } else if (const std::size_t c = t.rfind(','); c != std::string_view::npos) {
        tok = trim(t.substr(c + 1));
    } else if (const std::size_t u = t.find_last_of("_ "); u != std::string_view::npos) {
        tok = t.substr(u + 1);
        suffix = true;
    } else {
        tok = t;
    }
    std::string low;
    for (const char ch : tok) low += static_cast<char>(std::tolower(static_cast<unsigned char>(ch)));
    static const std::map<std::string, std::pair<std::string, UnitKind>, std::less<>> known = {
        {"mm", {"mm", UnitKind::length}},    {"m", {"m", UnitKind::length}},
        {"um", {"um", UnitKind::length}},    {"\xc2\xb5m", {"um", UnitKind::length}},
        {"\xce\xbcm", {"um", UnitKind::length}}, {"micron", {"um", UnitKind::length}},
        {"in", {"in", UnitKind::length}},    {"inch", {"in", UnitKind::length}},
        {"n", {"N", UnitKind::force}},       {"kn", {"kN", UnitKind::force}},
        {"lbf", {"lbf", UnitKind::force}},   {"lb", {"lbf", UnitKind::force}},
        {"kgf", {"kgf", UnitKind::force}},   {"pa", {"Pa", UnitKind::stress}},
        {"kpa", {"kPa", UnitKind::stress}},  {"mpa", {"MPa", UnitKind::stress}},
        {"psi", {"psi", UnitKind::stress}}};
    const auto it = known.find(low);
    if (it == known.end()) return std::nullopt;
    // "dz_n", "time_in", "x_MM" name no unit; "force_N", "x_mm" do
    if (suffix && (tok != it->second.first || tok == "in")) return std::nullopt;
    return it->second;
}

std::string mm(double x_m) { return format_number(x_m * 1e3, 6) + " mm"; }

std::string too_few_points_message(std::size_t n, std::size_t min_points, double last_disp_m) {
    return std::to_string(n) + " points (to " + mm(last_disp_m) + "), fewer than the minimum of " +
           std::to_string(min_points) + ": the test looks aborted (a full test records its peak and beyond)";
}

// ------------------------------------------------------------------ .ini --

struct IniEntry {
    std::string value;  // unquoted
    std::size_t line;
};

struct IniSection {
    std::string name;
    std::size_t line;
    std::map<std::string, IniEntry, std::less<>> entries;
};

std::vector<IniSection> parse_ini(const std::string& path, const std::string& text) {
    std::vector<IniSection> sections;
    const bool ends_with_newline = !text.empty() && (text.back() == '\n' || text.back() == '\r');
    const std::vector<Line> lines = split_lines(text);
    for (const Line& ln : lines) {
        const std::string where = std::to_string(ln.number);
        const std::string_view t = trim(ln.text);
        if (t.empty() || t.front() == ';' || t.front() == '#') continue;
        if (t.front() == '[') {
            if (t.back() != ']') throw MeasuredDataError(path, where, "a section header without its closing ']': " + shown(t));
            std::string name(trim(t.substr(1, t.size() - 2)));
            for (const IniSection& s : sections)
                if (s.name == name)
                    throw MeasuredDataError(path, where, "section [" + name + "] appears a second time (first at line " +
                                                             std::to_string(s.line) + ")");
            sections.push_back({name, ln.number, {}});
            continue;
        }
        const std::size_t eq = t.find('=');
        if (eq == std::string_view::npos)
            throw MeasuredDataError(path, where, "expected '[Section]' or 'key=value', got " + shown(t));
        if (sections.empty()) throw MeasuredDataError(path, where, "a 'key=value' line before any [Section]");
        IniSection& sec = sections.back();
        std::string key(trim(t.substr(0, eq)));
        std::string_view raw = trim(t.substr(eq + 1));
        if (!raw.empty() && raw.front() == '"' && (raw.size() < 2 || raw.back() != '"')) {
            const bool last = &ln == &lines.back();
            throw MeasuredDataError(path, where,
                                    "[" + sec.name + "] " + key + ": the quoted value is not closed" +
                                        (last && !ends_with_newline ? ": the file looks truncated" : ""));
        }
        if (sec.entries.count(key) != 0)
            throw MeasuredDataError(path, where, "[" + sec.name + "] " + key + " appears a second time (first at line " +
                                                     std::to_string(sec.entries.at(key).line) + ")");
        sec.entries.emplace(std::move(key), IniEntry{unquote(raw), ln.number});
    }
    return sections;
}

const IniSection* find_section(const std::vector<IniSection>& secs, std::string_view name) {
    for (const IniSection& s : secs)
        if (s.name == name) return &s;
    return nullptr;
}

// A single number, or nullopt when the key is absent.
std::optional<double> ini_scalar(const std::string& path, const IniSection* sec, std::string_view key) {
    if (sec == nullptr) return std::nullopt;
    const auto it = sec->entries.find(key);
    if (it == sec->entries.end()) return std::nullopt;
    double v = 0.0;
    const NumberStatus st = parse_number(it->second.value, v);
    if (st != NumberStatus::ok)
        throw MeasuredDataError(path, std::to_string(it->second.line),
                                "[" + sec->name + "] " + std::string(key) + ": " + number_problem(st, it->second.value, false));
    return v;
}

// A header quantity that the DST-1 writes as 0 when it was not entered: 0 is
// taken as absent (and noted), a negative value is refused with its line.
std::optional<double> ini_positive(const std::string& path, const IniSection* sec, std::string_view key,
                                   std::vector<std::string>& notes) {
    const std::optional<double> v = ini_scalar(path, sec, key);
    if (!v) return std::nullopt;
    if (*v < 0.0)
        throw MeasuredDataError(path, std::to_string(sec->entries.find(key)->second.line),
                                "[" + sec->name + "] " + std::string(key) +
                                    ": expected a positive value (0 when it was not entered), got " +
                                    format_number(*v, 6));
    if (*v > 0.0) return v;
    notes.push_back("[" + sec->name + "] " + std::string(key) + " is 0 (not entered): not read from the file");
    return std::nullopt;
}

std::vector<double> ini_array(const std::string& path, const IniSection& sec, std::string_view key, bool required) {
    const auto it = sec.entries.find(key);
    if (it == sec.entries.end()) {
        if (!required) return {};
        std::string present;
        for (const auto& [k, e] : sec.entries) present += (present.empty() ? "" : ", ") + k;
        throw MeasuredDataError(path, "[" + sec.name + "]",
                                "no '" + std::string(key) +
                                    "' array (required: Horizontal Displacement, Force; a truncated file?); keys "
                                    "present: " + present);
    }
    const std::string where = std::to_string(it->second.line);
    const std::vector<std::string_view> fields = split_fields(it->second.value);
    std::vector<double> out(fields.size());
    for (std::size_t i = 0; i < fields.size(); ++i) {
        const NumberStatus st = parse_number(fields[i], out[i]);
        if (st != NumberStatus::ok)
            throw MeasuredDataError(path, where,
                                    "[" + sec.name + "] " + std::string(key) + ": value " + std::to_string(i + 1) +
                                        " of " + std::to_string(fields.size()) + ": " + number_problem(st, fields[i], false));
    }
    return out;
}

std::size_t ini_array_size(const IniSection& sec, std::string_view key) {
    const auto it = sec.entries.find(key);
    if (it == sec.entries.end() || trim(it->second.value).empty()) return 0;
    return static_cast<std::size_t>(std::count(it->second.value.begin(), it->second.value.end(), ',')) + 1;
}

}  // namespace

MeasuredDataError::MeasuredDataError(const std::string& file, const std::string& where, const std::string& what)
    : std::runtime_error(compose(file, where, what)), file_(file), where_(where) {}

const char* to_string(BoxShape s) { return s == BoxShape::square ? "square" : "circular"; }

double length_unit_factor(const std::string& unit) {
    if (unit == "mm") return 1e-3;
    if (unit == "m") return 1.0;
    if (unit == "um") return 1e-6;
    if (unit == "in") return 0.0254;  // exact (international inch)
    throw std::invalid_argument("unknown length unit '" + unit + "' (expected mm, m, um or in)");
}

// one pound-force, N: 0.45359237 kg x 9.80665 m/s^2 (exact)
constexpr double k_lbf_N = 0.45359237 * 9.80665;

double force_unit_factor(const std::string& unit) {
    if (unit == "N") return 1.0;
    if (unit == "kN") return 1e3;
    if (unit == "lbf") return k_lbf_N;
    if (unit == "kgf") return 9.80665;          // exact
    throw std::invalid_argument("unknown force unit '" + unit + "' (expected N, kN, lbf or kgf)");
}

double stress_unit_factor(const std::string& unit) {
    if (unit == "Pa") return 1.0;
    if (unit == "kPa") return 1e3;
    if (unit == "MPa") return 1e6;
    if (unit == "psi") return k_lbf_N / (0.0254 * 0.0254);  // lbf per square inch
    throw std::invalid_argument("unknown stress unit '" + unit + "' (expected Pa, kPa, MPa or psi)");
}

// Values no laboratory shear test records: a unit given wrong (mm read as m,
// N as kN) or a corrupted file, refused rather than simulated. `where(i)`
// names the line of point i.
namespace {

void check_plausible(const std::string& path, const MeasuredTest& t,
                     const std::function<std::string(std::size_t)>& where) {
    constexpr double k_max_force_N = 1e7, k_max_travel_m = 0.5, k_max_vertical_m = 0.5;
    for (std::size_t i = 0; i < t.size(); ++i) {
        if (std::abs(t.shear_force_N[i]) > k_max_force_N)
            throw MeasuredDataError(path, where(i),
                                    "a shear force of " + format_number(t.shear_force_N[i], 6) +
                                        " N: expected at most 1e7 N in magnitude (check the force unit)");
        if (i < t.vertical_displacement_m.size() && std::abs(t.vertical_displacement_m[i]) > k_max_vertical_m)
            throw MeasuredDataError(path, where(i),
                                    "a vertical displacement of " + mm(t.vertical_displacement_m[i]) +
                                        ": expected at most 500 mm in magnitude (check the vertical unit)");
    }
    if (t.size() > 0 && t.displacement_m.back() - t.displacement_m.front() > k_max_travel_m)
        throw MeasuredDataError(path, where(t.size() - 1),
                                "the displacement spans " + mm(t.displacement_m.back() - t.displacement_m.front()) +
                                    ": expected at most 500 mm of travel (check the displacement unit)");
}

}  // namespace

MeasuredTest read_measured_csv(const std::string& path, const CsvReadOptions& opt) {
    const CsvColumns& c = opt.columns;
    double fx = 0.0, ff = 0.0, fv = 0.0;
    const bool stress = !c.shear_stress.empty();
    try {
        fx = length_unit_factor(c.displacement_unit);
        ff = stress ? stress_unit_factor(c.stress_unit) : force_unit_factor(c.force_unit);
        fv = length_unit_factor(c.vertical_unit);
    } catch (const std::invalid_argument& e) {
        throw MeasuredDataError(path, "", e.what());
    }
    if (stress && c.stress_area != "corrected" && c.stress_area != "initial")
        throw MeasuredDataError(path, "",
                                "a shear stress column needs the area it was computed with: stress_area \"corrected\" "
                                "(A(x), BS 1377-7) or \"initial\" (A0), got \"" + c.stress_area + "\"");
    if (stress && !(opt.specimen_width_m && *opt.specimen_width_m > 0.0))
        throw MeasuredDataError(path, "", "a shear stress column needs the specimen's width (m) to give the force");
    if (c.delimiter != "auto" && c.delimiter != "," && c.delimiter != ";" && c.delimiter != "\t")
        throw MeasuredDataError(path, "", "unknown delimiter '" + c.delimiter + "' (expected \",\", \";\", \"\\t\" or \"auto\")");
    if (c.decimal != "." && c.decimal != ",")
        throw MeasuredDataError(path, "", "unknown decimal mark '" + c.decimal + "' (expected \".\" or \",\")");
    if (c.repeated_displacement != "refuse" && c.repeated_displacement != "mean")
        throw MeasuredDataError(path, "", "unknown repeated_displacement '" + c.repeated_displacement +
                                              "' (expected \"refuse\" or \"mean\")");
    const bool comma = c.decimal == ",";
    const std::string text = read_whole_file(path);
    {
        // UTF-16 (a spreadsheet's "Unicode text") has a NUL in every other byte
        const bool bom16 = text.size() >= 2 && ((text[0] == '\xff' && text[1] == '\xfe') ||
                                                (text[0] == '\xfe' && text[1] == '\xff'));
        const std::size_t nul = text.find('\0');
        if (bom16 || (nul != std::string::npos && nul < 4096))
            throw MeasuredDataError(path, "",
                                    std::string(bom16 ? "the file is UTF-16 text" : "the file holds NUL bytes") +
                                        ": expected a text file in UTF-8 or ASCII (save the table as \"CSV UTF-8\" "
                                        "or plain CSV, not as Unicode/UTF-16 text)");
    }
    const bool ends_with_newline = !text.empty() && (text.back() == '\n' || text.back() == '\r');
    const std::vector<Line> lines = split_lines(text);

    std::size_t li = 0;
    const auto skip = [](std::string_view t) { return trim(t).empty() || trim(t).front() == '#'; };
    char sep = c.delimiter == ";" ? ';' : c.delimiter == "\t" ? '\t' : ',';
    bool sep_given = c.delimiter != "auto";
    if (c.header_line > 0) {
        if (c.header_line > lines.size())
            throw MeasuredDataError(path, "", "the header line " + std::to_string(c.header_line) + " is past the end (" +
                                                  std::to_string(lines.size()) + " lines)");
        li = c.header_line - 1;
        if (trim(lines[li].text).empty())
            throw MeasuredDataError(path, std::to_string(lines[li].number), "the header line is blank");
    } else {
        while (li < lines.size() && skip(lines[li].text)) ++li;
        // a spreadsheet's "sep=;" line names the separator
        std::string_view raw = li < lines.size() ? lines[li].text : std::string_view();
        while (!raw.empty() && raw.front() == ' ') raw.remove_prefix(1);
        while (!raw.empty() && (raw.back() == ' ' || raw.back() == '\r')) raw.remove_suffix(1);
        if (li < lines.size() && raw.size() == 5 && raw.substr(0, 4) == "sep=") {
            const char named = raw[4];
            if (named != ',' && named != ';' && named != '\t')
                throw MeasuredDataError(path, std::to_string(lines[li].number),
                                        "the line 'sep=" + std::string(1, named) +
                                            "' names a separator this reader does not take (\",\", \";\" or tab)");
            if (sep_given && named != sep)
                throw MeasuredDataError(path, std::to_string(lines[li].number),
                                        "the file's 'sep=" + std::string(1, named) + "' line contradicts columns/delimiter \"" +
                                            c.delimiter + "\"");
            sep = named;
            sep_given = true;
            ++li;
            while (li < lines.size() && skip(lines[li].text)) ++li;
        }
    }
    if (li == lines.size()) throw MeasuredDataError(path, "", "the file is empty (expected a header line)");
    const Line header = lines[li++];
    if (!sep_given) {
        // the candidate the header holds outside double quotes as often as
        // the first data row does (the most such, ties to ';' and tab before
        // ','); failing that, the one the header holds most often. With a
        // decimal comma, ',' cannot separate the fields.
        std::size_t first_row = li;
        while (first_row < lines.size() && skip(lines[first_row].text)) ++first_row;
        std::size_t best = 0;
        bool best_consistent = false;
        if (comma) sep = ';';
        for (const char cand : {';', '\t', ','}) {
            if (cand == ',' && comma) continue;
            const std::size_t n = count_outside_quotes(header.text, cand);
            if (n == 0) continue;
            const bool consistent =
                first_row < lines.size() && count_outside_quotes(lines[first_row].text, cand) == n;
            if ((consistent && !best_consistent) || (consistent == best_consistent && n > best)) {
                best = n;
                best_consistent = consistent;
                sep = cand;
            }
        }
    }
    if (comma && sep == ',')
        throw MeasuredDataError(path, std::to_string(header.number),
                                "the decimal mark ',' needs another field separator than ',' (the header is split at ',')");
    std::vector<std::string> names;
    if (!csv_fields(header.text, sep, names))
        throw MeasuredDataError(path, std::to_string(header.number), "a double quote opened and not closed in the header");
    for (std::size_t i = 0; i < names.size(); ++i)
        for (std::size_t j = 0; j < i; ++j)
            if (names[i] == names[j] && !names[i].empty())
                throw MeasuredDataError(path, std::to_string(header.number), "column '" + names[i] + "' appears twice");
    const auto column = [&](const std::string& name, const char* role) {
        const auto it = std::find(names.begin(), names.end(), name);
        if (it == names.end()) {
            std::string list;
            for (const std::string& n : names) list += (list.empty() ? "'" : ", '") + n + "'";
            throw MeasuredDataError(path, std::to_string(header.number),
                                    std::string("the header has no ") + role + " column '" + name + "' (columns: " +
                                        list + ", split at " + (sep == '\t' ? std::string("tab") : "'" + std::string(1, sep) + "'") +
                                        "); name the column in the test's \"columns\"" +
                                        (c.header_line == 0 ? ", and if the header is not the file's first line, "
                                                              "give its line number as columns/header_line"
                                                            : ""));
        }
        return static_cast<std::size_t>(it - names.begin());
    };
    const std::size_t ix = column(c.displacement, "displacement");
    const std::size_t iff = stress ? column(c.shear_stress, "shear stress") : column(c.shear_force, "shear force");
    // the vertical column: named, or the shearlab layout's when the file has it
    std::string vertical_name = c.vertical_displacement;
    if (vertical_name.empty() && std::find(names.begin(), names.end(), k_default_vertical_column) != names.end())
        vertical_name = k_default_vertical_column;
    const bool vertical = !vertical_name.empty();
    const std::size_t iv = vertical ? column(vertical_name, "vertical displacement") : 0;

    // a units row right under the header: no field a number
    std::vector<std::string> f;
    std::vector<std::string> unit_row;
    {
        std::size_t k = li;
        while (k < lines.size() && skip(lines[k].text)) ++k;
        if (k < lines.size() && csv_fields(lines[k].text, sep, f) && f.size() == names.size()) {
            bool any_number = false, any_text = false;
            for (const std::string& field : f) {
                if (!trim(field).empty()) any_text = true;
                double v = 0.0;
                if (!trim(field).empty() && parse_field(field, comma, v) != NumberStatus::not_a_number) any_number = true;
            }
            // and a unit this reader knows in a column it reads (else a row
            // of decimal commas or text is an error of the data, below);
            // unit_in_name takes "(mm)" and "[N]" as it takes a name's brackets
            const bool known_unit = unit_in_name(f[ix]) || unit_in_name(f[iff]);
            if (any_text && !any_number && known_unit) {
                unit_row = f;
                li = k + 1;
            }
        }
    }
    // the unit a column's name (or the units row) states must be the one it is read in
    const auto check_unit = [&](std::size_t i, const char* key, const std::string& unit, UnitKind kind) {
        std::optional<std::pair<std::string, UnitKind>> said = unit_in_name(names[i]);
        std::string where = "name";
        if (!unit_row.empty() && !trim(unit_row[i]).empty()) {
            said = unit_in_name(unit_row[i]);
            where = "units row (line " + std::to_string(lines[li - 1].number) + ")";
            if (!said)
                throw MeasuredDataError(path, std::to_string(lines[li - 1].number),
                                        "column '" + names[i] + "': the units row says '" + std::string(trim(unit_row[i])) +
                                            "', a unit this reader does not know (lengths mm, m, um, in; forces N, kN, "
                                            "lbf, kgf; stresses Pa, kPa, MPa, psi)");
        }
        if (!said) return;
        if (said->second != kind)
            throw MeasuredDataError(path, std::to_string(header.number),
                                    "column '" + names[i] + "' is read as columns/" + key + ", " + kind_name(kind) +
                                        ", but its " + where + " says " + said->first + ", " + kind_name(said->second) +
                                        ": is the right column named?");
        if (said->first != unit)
            throw MeasuredDataError(path, std::to_string(header.number),
                                    "column '" + names[i] + "': its " + where + " says " + said->first +
                                        ", but it would be read in " + unit + " (columns/" + key +
                                        "_unit): set \"" + key + "_unit\": \"" + said->first +
                                        "\" in the test's \"columns\", or correct the file");
    };
    check_unit(ix, "displacement", c.displacement_unit, UnitKind::length);
    if (stress) check_unit(iff, "stress", c.stress_unit, UnitKind::stress);
    else check_unit(iff, "force", c.force_unit, UnitKind::force);
    if (vertical) check_unit(iv, "vertical", c.vertical_unit, UnitKind::length);

    MeasuredTest t;
    t.source = path;
    t.format = "csv";
    std::vector<std::size_t> line_of;
    for (; li < lines.size(); ++li) {
        const Line& ln = lines[li];
        if (skip(ln.text)) continue;
        const std::string where = std::to_string(ln.number);
        if (!csv_fields(ln.text, sep, f))
            throw MeasuredDataError(path, where, "a double quote opened and not closed");
        if (f.size() != names.size()) {
            const bool truncated = li + 1 == lines.size() && !ends_with_newline;
            throw MeasuredDataError(path, where,
                                    std::to_string(f.size()) + " fields where the header (line " +
                                        std::to_string(header.number) + ") has " + std::to_string(names.size()) +
                                        (f.size() < names.size() ? ": a missing column" : ": an extra column") +
                                        (truncated ? " (the last line has no line end: the file looks truncated)" : ""));
        }
        const auto value = [&](std::size_t i) {
            double v = 0.0;
            const NumberStatus st = parse_field(f[i], comma, v);
            if (st != NumberStatus::ok)
                throw MeasuredDataError(path, where, "column '" + names[i] + "': " + number_problem(st, f[i]));
            return v;
        };
        // a last row without its line end may be cut inside a number (a
        // shorter number with all its fields): refused rather than read wrong
        if (li + 1 == lines.size() && !ends_with_newline)
            throw MeasuredDataError(path, where,
                                    "the last row has no line end: the file looks truncated (a number may be cut "
                                    "short); if the file is complete, end it with a line break");
        t.displacement_m.push_back(value(ix) * fx);
        t.shear_force_N.push_back(value(iff) * ff);
        if (vertical) t.vertical_displacement_m.push_back(value(iv) * fv);
        line_of.push_back(ln.number);
    }
    if (stress)  // tau -> F = tau A, the area at the displacement as recorded (or at 0)
        for (std::size_t i = 0; i < t.size(); ++i) {
            const double x = c.stress_area == "corrected" ? std::max(0.0, t.displacement_m[i]) : 0.0;
            double a = 0.0;
            try {
                a = shear_plane_area(opt.box_shape, *opt.specimen_width_m, x);
            } catch (const std::invalid_argument&) {
                a = 0.0;
            }
            if (!(a > 0.0))
                throw MeasuredDataError(path, std::to_string(line_of[i]),
                                        "the displacement " + mm(x) + " leaves no shearing plane in a box of width " +
                                            mm(*opt.specimen_width_m));
            t.shear_force_N[i] *= a;
        }
    if (c.repeated_displacement == "mean") {
        // a logger that samples in time repeats the displacement while the box
        // stands: each run of equal displacements becomes one point, the mean
        // of its forces (and vertical displacements)
        std::size_t merged = 0, out = 0;
        for (std::size_t i = 0; i < t.size();) {
            std::size_t j = i + 1;
            while (j < t.size() && t.displacement_m[j] == t.displacement_m[i]) ++j;
            double fs = 0.0, vs = 0.0;
            for (std::size_t k = i; k < j; ++k) {
                fs += t.shear_force_N[k];
                if (vertical) vs += t.vertical_displacement_m[k];
            }
            const auto n = static_cast<double>(j - i);
            t.displacement_m[out] = t.displacement_m[i];
            t.shear_force_N[out] = fs / n;
            if (vertical) t.vertical_displacement_m[out] = vs / n;
            line_of[out] = line_of[i];
            merged += j - i - 1;
            ++out;
            i = j;
        }
        t.displacement_m.resize(out);
        t.shear_force_N.resize(out);
        if (vertical) t.vertical_displacement_m.resize(out);
        line_of.resize(out);
        if (merged > 0)
            t.notes.push_back(std::to_string(merged) +
                              " row(s) repeated the displacement before them: each run of equal displacements is "
                              "read as one point, the mean of its forces (columns/repeated_displacement \"mean\")");
    }
    for (std::size_t i = 1; i < t.size(); ++i)
        if (!(t.displacement_m[i] > t.displacement_m[i - 1]))
            throw MeasuredDataError(
                path, std::to_string(line_of[i]),
                "displacement " + mm(t.displacement_m[i]) + " is not greater than " + mm(t.displacement_m[i - 1]) +
                    " on line " + std::to_string(line_of[i - 1]) + " (the displacement must increase strictly" +
                    (t.displacement_m[i] == t.displacement_m[i - 1] && c.repeated_displacement == "refuse"
                         ? "; a logger that samples in time repeats it while the box stands: set "
                           "\"repeated_displacement\": \"mean\" in the test's \"columns\" to read each run of equal "
                           "displacements as one point"
                         : "") +
                    ")");
    if (t.size() < opt.min_points)
        throw MeasuredDataError(path, "",
                                too_few_points_message(t.size(), opt.min_points,
                                                       t.displacement_m.empty() ? 0.0 : t.displacement_m.back()));
    check_plausible(path, t, [&line_of](std::size_t i) { return std::to_string(line_of[i]); });
    if (!vertical)
        t.notes.push_back("no vertical displacement column (columns/vertical_displacement, or a column '" +
                          std::string(k_default_vertical_column) + "'): the dilation is not read");
    t.normal_load_N = opt.normal_load_N;
    t.normal_stress_Pa = opt.normal_stress_Pa;
    t.specimen_width_m = opt.specimen_width_m;
    t.specimen_height_m = opt.specimen_height_m;
    t.box_shape = opt.box_shape;
    return t;
}

MeasuredTest read_measured_dst1(const std::string& path, const Dst1ReadOptions& opt) {
    const std::string text = read_whole_file(path);
    const std::vector<IniSection> secs = parse_ini(path, text);
    const std::string wanted = opt.stage.empty() ? std::string(k_dst1_default_stage) : opt.stage;
    const IniSection* stage = find_section(secs, wanted);
    std::string all;
    for (const IniSection& s : secs) all += (all.empty() ? "[" : ", [") + s.name + "]";
    if (stage == nullptr)
        throw MeasuredDataError(path, "", "no section [" + wanted + "] (sections: " + all + ")");
    const std::string sec = "[" + stage->name + "]";
    // the other shearing stages of a restarted test, with their lengths
    std::string others;
    for (const IniSection& s : secs)
        if (&s != stage && s.name.rfind("Shearing Stage", 0) == 0 && ini_array_size(s, "Horizontal Displacement") > 0) {
            const std::size_t n = ini_array_size(s, "Horizontal Displacement");
            std::string to;
            try {
                const std::vector<double> xs = ini_array(path, s, "Horizontal Displacement", false);
                if (!xs.empty()) to = " to " + format_number(xs.back(), 6) + " mm";
            } catch (const MeasuredDataError&) {
            }
            others += (others.empty() ? "" : ", ") + ("[" + s.name + "] with " + std::to_string(n) + " points" + to);
        }

    MeasuredTest t;
    t.source = path;
    t.format = "dst1_ini";
    t.stage = stage->name;
    const std::vector<double> x = ini_array(path, *stage, "Horizontal Displacement", true);
    const std::vector<double> f = ini_array(path, *stage, "Force", true);
    const std::vector<double> v = ini_array(path, *stage, "Vertical Displacement", false);
    const auto line_of = [&](const char* key) { return std::to_string(stage->entries.find(key)->second.line); };
    if (f.size() != x.size())
        throw MeasuredDataError(path, sec,
                                "Horizontal Displacement has " + std::to_string(x.size()) + " values (line " +
                                    line_of("Horizontal Displacement") + "), Force " + std::to_string(f.size()) +
                                    " (line " + line_of("Force") + "): the arrays must be as long (a truncated file?)");
    if (stage->entries.count("Vertical Displacement") != 0 && v.size() != x.size())
        throw MeasuredDataError(path, sec,
                                "Horizontal Displacement has " + std::to_string(x.size()) + " values (line " +
                                    line_of("Horizontal Displacement") + "), Vertical Displacement " +
                                    std::to_string(v.size()) + " (line " + line_of("Vertical Displacement") +
                                    "): the arrays must be as long (a truncated file?)");
    for (std::size_t i = 1; i < x.size(); ++i)
        if (!(x[i] > x[i - 1]))
            throw MeasuredDataError(path, line_of("Horizontal Displacement"),
                                    sec + " Horizontal Displacement: value " + std::to_string(i + 1) + " (" +
                                        format_number(x[i], 6) + " mm) is not greater than value " +
                                        std::to_string(i) + " (" + format_number(x[i - 1], 6) +
                                        " mm) (the displacement must increase strictly)");
    if (x.size() < opt.min_points)
        throw MeasuredDataError(path, sec,
                                too_few_points_message(x.size(), opt.min_points, x.empty() ? 0.0 : x.back() * 1e-3) +
                                    (others.empty() ? std::string()
                                                    : "; the file also holds " + others +
                                                          " (a restarted test: to read another stage, name it in the "
                                                          "test, e.g. \"stage\": \"Shearing Stage1\")"));
    if (opt.stage.empty() && !others.empty())
        throw MeasuredDataError(path, sec,
                                "the file holds more than one shearing stage: " + sec + " with " +
                                    std::to_string(x.size()) + " points to " + format_number(x.back(), 6) + " mm, " +
                                    others + " (a restarted test): name the stage to read in the test, e.g. "
                                             "\"stage\": \"" + stage->name + "\"");
    t.displacement_m.resize(x.size());
    t.shear_force_N = f;
    for (std::size_t i = 0; i < x.size(); ++i) t.displacement_m[i] = x[i] * 1e-3;
    for (double z : v) t.vertical_displacement_m.push_back(z * 1e-3);
    check_plausible(path, t, [&](std::size_t) { return line_of("Force"); });
    if (stage->entries.count("Vertical Displacement") == 0)
        t.notes.push_back(sec + " has no Vertical Displacement: the dilation is not read (a file cut short after "
                                "its Force?)");

    const IniSection* phys = find_section(secs, "Physical Properties");
    const IniSection* app = find_section(secs, "Apparatus Sizes");
    const IniSection* cons = find_section(secs, "Consolidation Stage");
    // the DST-1 writes mm and mm^2: a value in m or m^2 is refused with its line
    const auto in_unit = [&](const IniSection* where, std::string_view key, double value, double lo, double hi,
                             const char* unit) {
        if (value >= lo && value <= hi) return;
        throw MeasuredDataError(path, std::to_string(where->entries.find(key)->second.line),
                                "[" + where->name + "] " + std::string(key) + ": expected a value in " + unit + " (" +
                                    format_number(lo, 6) + " to " + format_number(hi, 6) + " for a shear box), got " +
                                    format_number(value, 6) + ": is it in another unit?");
    };
    if (const auto h = ini_positive(path, phys, "Sample Height", t.notes)) {
        in_unit(phys, "Sample Height", *h, 1.0, 1000.0, "mm");
        t.specimen_height_m = *h * 1e-3;
    }
    if (const auto m = ini_positive(path, phys, "Sample Weight", t.notes)) t.specimen_mass_kg = *m * 1e-3;
    const std::optional<double> area_mm2 = ini_positive(path, app, "Box Area", t.notes);
    if (area_mm2) {
        in_unit(app, "Box Area", *area_mm2, 100.0, 1e6, "mm^2");
        t.specimen_width_m = std::sqrt(*area_mm2) * 1e-3;
    }
    t.box_shape = BoxShape::square;
    const std::optional<double> stage_weight = ini_positive(path, stage, "Weight Applied", t.notes);
    const std::optional<double> cons_weight = ini_positive(path, cons, "Weight Applied", t.notes);
    const std::optional<double> stage_stress = ini_positive(path, stage, "Stress Applied", t.notes);
    const std::optional<double> cons_stress = ini_positive(path, cons, "Stress Applied", t.notes);
    if (const auto w = stage_weight ? stage_weight : cons_weight) t.normal_load_N = *w * k_dst1_gravity;
    if (const auto st = stage_stress ? stage_stress : cons_stress) t.normal_stress_Pa = *st * 1e3;
    if (const auto r = ini_positive(path, stage, "Rate of Shear Displacement", t.notes))
        t.shear_rate_m_per_s = *r * 1e-3 / 60.0;
    // every statement of the load, as a force: they must agree within 1 %
    struct LoadStatement {
        std::string what;
        double load_N;
    };
    std::vector<LoadStatement> said;
    const auto line_in = [](const IniSection* where, std::string_view key) {
        return std::to_string(where->entries.find(key)->second.line);
    };
    const auto weight_of = [&](const IniSection* where, const std::optional<double>& w) {
        if (w)
            said.push_back({"[" + where->name + "] Weight Applied " + format_number(*w, 6) + " kg (line " +
                                line_in(where, "Weight Applied") + ", " + format_number(*w * k_dst1_gravity, 6) + " N)",
                            *w * k_dst1_gravity});
    };
    const auto stress_of = [&](const IniSection* where, const std::optional<double>& st) {
        if (st && area_mm2)
            said.push_back({"[" + where->name + "] Stress Applied " + format_number(*st, 6) + " kPa (line " +
                                line_in(where, "Stress Applied") + ", " +
                                format_number(*st * *area_mm2 * 1e-3, 6) + " N on the box area)",
                            *st * *area_mm2 * 1e-3});
    };
    weight_of(stage, stage_weight);
    stress_of(stage, stage_stress);
    if (cons != nullptr) {
        weight_of(cons, cons_weight);
        stress_of(cons, cons_stress);
    }
    for (std::size_t i = 1; i < said.size(); ++i)
        if (std::abs(said[i].load_N - said[0].load_N) > 0.01 * std::max(said[i].load_N, said[0].load_N)) {
            t.load_conflict = said[0].what + " against " + said[i].what;
            break;
        }
    return t;
}

double shear_plane_area(BoxShape shape, double width_m, double x_m) {
    if (!(width_m > 0.0) || !std::isfinite(width_m))
        throw std::invalid_argument("shear_plane_area: the width must be finite and positive");
    if (!(x_m >= 0.0) || !(x_m < width_m))
        throw std::invalid_argument("shear_plane_area: displacement " + mm(x_m) + " outside [0, " + mm(width_m) + ")");
    if (shape == BoxShape::square) return width_m * (width_m - x_m);
    const double u = x_m / width_m;
    return 0.5 * width_m * width_m * (std::acos(u) - u * std::sqrt(1.0 - u * u));
}

double interpolate_linear(const std::vector<double>& x, const std::vector<double>& y, double q) {
    if (x.size() != y.size() || x.empty()) throw std::invalid_argument("interpolate_linear: x and y differ in length or are empty");
    if (!(q >= x.front()) || !(q <= x.back())) throw std::invalid_argument("interpolate_linear: point outside the data");
    auto it = std::upper_bound(x.begin(), x.end(), q);
    if (it == x.end()) return y.back();
    const std::size_t j = static_cast<std::size_t>(it - x.begin());
    if (j == 0) return y.front();
    const double w = (q - x[j - 1]) / (x[j] - x[j - 1]);
    return y[j - 1] + w * (y[j] - y[j - 1]);
}

namespace {

// The scatter of one reading about a smooth curve: the median absolute second
// difference over the record, / 0.6745 for a normal sd, / sqrt(6) for the
// three readings a second difference combines (F_{i-1} - 2 F_i + F_{i+1}
// has variance 6 sd^2 when the curve is straight over three readings). A
// quantised record whose readings mostly repeat gives 0.
double reading_noise_sd(const std::vector<double>& f) {
    if (f.size() < 3) return 0.0;
    std::vector<double> d2;
    d2.reserve(f.size() - 2);
    for (std::size_t i = 1; i + 1 < f.size(); ++i) d2.push_back(std::abs(f[i - 1] - 2.0 * f[i] + f[i + 1]));
    const auto mid = d2.begin() + static_cast<std::ptrdiff_t>(d2.size() / 2);
    std::nth_element(d2.begin(), mid, d2.end());
    return *mid / 0.6745 / std::sqrt(6.0);
}

}  // namespace

MeasuredTest prepare_measured(const MeasuredTest& test, const PreparationOptions& opt) {
    MeasuredTest t = test;
    const auto fail = [&](const std::string& what) {
        throw std::invalid_argument(t.source + ": preparation: " + what);
    };
    if (opt.zero_force_points) {
        const std::size_t k = *opt.zero_force_points;
        if (k == 0 || k > t.size())
            fail("the force zero offset needs 1 to " + std::to_string(t.size()) + " points, got " + std::to_string(k));
        // The first k points, of those within k_zero_offset_span of the first
        // displacement (a coarse record's third point is on the rising limb),
        // up to the first that departs from the first reading by more than
        // k_zero_offset_departure of the peak, or 3 sd of a difference of two
        // readings where the record's scatter is larger: the resistance has
        // begun.
        const double peak = *std::max_element(t.shear_force_N.begin(), t.shear_force_N.end());
        const double departure =
            peak > 0.0 ? std::max(k_zero_offset_departure * peak, 3.0 * std::sqrt(2.0) * reading_noise_sd(t.shear_force_N))
                       : std::numeric_limits<double>::infinity();
        std::size_t used = 1;
        bool rose = false;
        while (used < k && t.displacement_m[used] - t.displacement_m.front() <= k_zero_offset_span_m) {
            if (std::abs(t.shear_force_N[used] - t.shear_force_N.front()) > departure) {
                rose = true;
                break;
            }
            ++used;
        }
        double offset = 0.0;
        for (std::size_t i = 0; i < used; ++i) offset += t.shear_force_N[i] / static_cast<double>(used);
        for (double& f : t.shear_force_N) f -= offset;
        t.preparation.push_back(
            {"force_zero_offset",
             "subtracted " + format_number(offset, 6) + " N, the mean force of the first " + std::to_string(used) +
                 " point" + (used == 1 ? "" : "s") +
                 (used < k && rose ? " (of " + std::to_string(k) + " asked: the next departs from the first by more than " +
                                         format_number(departure, 4) + " N, the larger of " +
                                         format_number(100.0 * k_zero_offset_departure, 3) +
                                         " % of the peak and 3 sd of a difference of two readings)"
                  : used < k ? " (of " + std::to_string(k) + " asked: the others lie more than " +
                                   mm(k_zero_offset_span_m) + " from the first displacement)"
                             : std::string())});
        if (peak > 0.0 && std::abs(offset) > k_zero_offset_note * peak)
            t.notes.push_back("the force zero offset subtracted " + format_number(offset, 4) + " N, " +
                              format_number(100.0 * std::abs(offset) / peak, 3) +
                              " % of the peak: the first points may already carry shear resistance; check the "
                              "record's start, or set /preparation/zero_force_points to 0 (off)");
    }
    if (opt.displacement_origin) {
        const double x0 = t.displacement_m.front();
        for (double& x : t.displacement_m) x -= x0;
        std::string detail = "subtracted the first horizontal displacement " + mm(x0);
        if (t.has_vertical()) {
            const double v0 = t.vertical_displacement_m.front();
            for (double& v : t.vertical_displacement_m) v -= v0;
            detail += " and the first vertical displacement " + mm(v0);
        }
        t.preparation.push_back({"displacement_origin", detail});
    }
    if (opt.resample_step_m) {
        const double h = *opt.resample_step_m;
        const double x0 = t.displacement_m.front(), span = t.displacement_m.back() - x0;
        if (!(h > 0.0) || !std::isfinite(h)) fail("the resampling step must be finite and positive");
        if (h > span) fail("the resampling step " + mm(h) + " is longer than the record (" + mm(span) + ")");
        // 1e-9 of a step absorbs the rounding of a record that is a whole number of steps long.
        const std::size_t n = static_cast<std::size_t>(std::floor(span / h + 1e-9)) + 1;
        std::vector<double> xs(n), fs(n), vs(t.has_vertical() ? n : 0);
        for (std::size_t i = 0; i < n; ++i) {
            xs[i] = std::min(x0 + static_cast<double>(i) * h, t.displacement_m.back());
            fs[i] = interpolate_linear(t.displacement_m, t.shear_force_N, xs[i]);
            if (t.has_vertical()) vs[i] = interpolate_linear(t.displacement_m, t.vertical_displacement_m, xs[i]);
        }
        t.preparation.push_back({"resample", "linear interpolation from " + std::to_string(t.size()) + " points onto " +
                                                 std::to_string(n) + " with step " + mm(h) + " from " + mm(x0) +
                                                 " to " + mm(xs.back())});
        t.displacement_m = std::move(xs);
        t.shear_force_N = std::move(fs);
        t.vertical_displacement_m = std::move(vs);
    }
    if (opt.stresses) {
        if (!t.specimen_width_m) fail("stresses need the specimen width");
        const double w = *t.specimen_width_m;
        const double a0 = shear_plane_area(t.box_shape, w, 0.0);
        double load = 0.0;
        if (t.normal_load_N) {
            load = *t.normal_load_N;
        } else if (t.normal_stress_Pa) {
            load = *t.normal_stress_Pa * a0;
        } else {
            fail("stresses need the normal load or the normal stress");
        }
        if (t.displacement_m.front() < 0.0 || t.displacement_m.back() >= w)
            fail("the displacement runs from " + mm(t.displacement_m.front()) + " to " + mm(t.displacement_m.back()) +
                 ", outside [0, " + mm(w) + ") of the shearing plane");
        t.area_m2.resize(t.size());
        t.shear_stress_Pa.resize(t.size());
        t.normal_stress_series_Pa.resize(t.size());
        for (std::size_t i = 0; i < t.size(); ++i) {
            t.area_m2[i] = opt.area_correction ? shear_plane_area(t.box_shape, w, t.displacement_m[i]) : a0;
            t.shear_stress_Pa[i] = t.shear_force_N[i] / t.area_m2[i];
            t.normal_stress_series_Pa[i] = load / t.area_m2[i];
        }
        const std::string formula = !opt.area_correction                ? "A = A0 (no area correction)"
                                    : t.box_shape == BoxShape::square ? "A(x) = W (W - x)"
                                                                        : "A(x) = D^2/2 (acos(x/D) - x/D sqrt(1 - (x/D)^2))";
        t.preparation.push_back({"stresses", std::string(to_string(t.box_shape)) + " box of width " + mm(w) + ", " +
                                                 formula + " from " + format_number(t.area_m2.front() * 1e6, 6) +
                                                 " to " + format_number(t.area_m2.back() * 1e6, 6) +
                                                 " mm^2, normal load " + format_number(load, 6) + " N"});
    }
    return t;
}

}  // namespace shearlab
