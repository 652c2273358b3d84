#include "study/io/json_reader.hpp"

#include <algorithm>
#include <cmath>
#include <cctype>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <set>
#include <sstream>
#include <utility>
#include <vector>

namespace shearlab {

namespace {


std::string unit_suffix(std::string_view unit) {
    if (unit.empty()) return "";
    return " (" + std::string(unit) + ")";
}

std::string number_expectation(const Range& r, std::string_view unit) {
    const std::string d = r.describe();
    return "a number" + (d.empty() ? std::string() : " " + d) + unit_suffix(unit);
}

// Edit distance with adjacent transpositions (optimal string alignment), for
// "did you mean" suggestions on unknown keys: "materail" is 2 from "materials".
std::size_t edit_distance(std::string_view a, std::string_view b) {
    const std::size_t n = a.size(), m = b.size();
    std::vector<std::vector<std::size_t>> d(n + 1, std::vector<std::size_t>(m + 1, 0));
    for (std::size_t i = 0; i <= n; ++i) d[i][0] = i;
    for (std::size_t j = 0; j <= m; ++j) d[0][j] = j;
    for (std::size_t i = 1; i <= n; ++i)
        for (std::size_t j = 1; j <= m; ++j) {
            const std::size_t cost = a[i - 1] == b[j - 1] ? 0 : 1;
            d[i][j] = std::min({d[i - 1][j] + 1, d[i][j - 1] + 1, d[i - 1][j - 1] + cost});
            if (i > 1 && j > 1 && a[i - 1] == b[j - 2] && a[i - 2] == b[j - 1])
                d[i][j] = std::min(d[i][j], d[i - 2][j - 2] + 1);
        }
    return d[n][m];
}

std::string join(const std::vector<std::string>& v) {
    std::string s;
    for (std::size_t i = 0; i < v.size(); ++i) s += (i ? ", " : "") + v[i];
    return s;
}

}  // namespace

SpecError::SpecError(const std::string& file, const std::string& path, const std::string& what)
    : std::runtime_error(file + ": " + (path.empty() ? std::string("/") : path) + ": " + what), file_(file),
      path_(path) {}

bool Range::contains(double x) const {
    if (!std::isfinite(x)) return false;
    if (lo_open ? !(x > lo) : !(x >= lo)) return false;
    if (hi_open ? !(x < hi) : !(x <= hi)) return false;
    return true;
}

std::string Range::describe() const {
    const bool has_lo = std::isfinite(lo), has_hi = std::isfinite(hi);
    if (!has_lo && !has_hi) return "";
    if (has_lo && !has_hi) return (lo_open ? "> " : ">= ") + format_number(lo);
    if (!has_lo) return (hi_open ? "< " : "<= ") + format_number(hi);
    return std::string("in ") + (lo_open ? "(" : "[") + format_number(lo) + ", " + format_number(hi) + (hi_open ? ")" : "]");
}

std::string format_number(double x, int precision) {
    std::ostringstream os;
    os.precision(precision);
    os << x;
    return os.str();
}

std::string describe_json(const nlohmann::json& j) {
    switch (j.type()) {
        case nlohmann::json::value_t::null: return "null";
        case nlohmann::json::value_t::boolean: return std::string("boolean ") + (j.get<bool>() ? "true" : "false");
        case nlohmann::json::value_t::string: {
            std::string s = j.get<std::string>();
            if (s.size() > 40) s = s.substr(0, 37) + "...";
            return "string \"" + s + "\"";
        }
        case nlohmann::json::value_t::number_integer:
        case nlohmann::json::value_t::number_unsigned: return j.dump();
        case nlohmann::json::value_t::number_float: return format_number(j.get<double>());
        case nlohmann::json::value_t::object: return "an object";
        case nlohmann::json::value_t::array: return "an array of " + std::to_string(j.size());
        default: return "a value of unsupported type";
    }
}

std::string pointer_escape(std::string_view key) {
    std::string out;
    for (char c : key) {
        if (c == '~') out += "~0";
        else if (c == '/') out += "~1";
        else out += c;
    }
    return out;
}

bool pointer_within(const std::string& path, const std::string& pointer) {
    return path == pointer || path.rfind(pointer + "/", 0) == 0;
}

std::vector<std::string> differing_keys(const nlohmann::json& a, const nlohmann::json& b) {
    if (!a.is_object() || !b.is_object()) return {};
    std::set<std::string> keys;
    for (const auto& [k, v] : a.items()) keys.insert(k);
    for (const auto& [k, v] : b.items()) keys.insert(k);
    std::vector<std::string> out;
    for (const std::string& k : keys)
        if (a.value(k, nlohmann::json()) != b.value(k, nlohmann::json())) out.push_back(k);
    return out;
}

namespace {

// "line L, column C" of byte offset `end` of text.
std::string line_column(const std::string& text, std::size_t end) {
    std::size_t line = 1, col = 1;
    end = std::min(end, text.size());
    for (std::size_t i = 0; i < end; ++i) {
        if (text[i] == '\n') {
            ++line;
            col = 1;
        } else {
            ++col;
        }
    }
    return "line " + std::to_string(line) + ", column " + std::to_string(col);
}

// The first number literal outside strings whose value is not a finite
// double (1e400): its offset and text; npos when there is none.
std::pair<std::size_t, std::string> first_overflowing_number(const std::string& text) {
    bool in_string = false;
    for (std::size_t i = 0; i < text.size(); ++i) {
        const char c = text[i];
        if (in_string) {
            if (c == '\\') ++i;
            else if (c == '"') in_string = false;
            continue;
        }
        if (c == '"') {
            in_string = true;
            continue;
        }
        if (c == '-' || (c >= '0' && c <= '9')) {
            std::size_t j = i;
            while (j < text.size() && (std::isdigit(static_cast<unsigned char>(text[j])) || text[j] == '-' ||
                                       text[j] == '+' || text[j] == '.' || text[j] == 'e' || text[j] == 'E'))
                ++j;
            const std::string token = text.substr(i, j - i);
            if (!std::isfinite(std::strtod(token.c_str(), nullptr))) return {i, token};
            i = j - 1;
        }
    }
    return {std::string::npos, ""};
}

// The JSON path ("/tests/0/name") of the frames of the duplicate-key check.
struct KeyFrame {
    bool array = false;
    std::size_t index = 0;
    std::string key;
    std::vector<std::string> keys;
};

std::string path_of(const std::vector<KeyFrame>& frames, const std::string& last) {
    std::string p;
    for (std::size_t k = 0; k + 1 < frames.size(); ++k)
        p += "/" + (frames[k].array ? std::to_string(frames[k].index) : frames[k].key);
    return p + "/" + last;
}

}  // namespace

nlohmann::json load_json_file(const std::string& path) {
    std::error_code ec;
    if (std::filesystem::is_directory(path, ec))
        throw SpecError(path, "", "expected a JSON file, got a directory");
    std::ifstream in(path, std::ios::binary);
    if (!in) throw SpecError(path, "", "expected a readable JSON file, got no such file (or it cannot be opened)");
    std::stringstream ss;
    ss << in.rdbuf();
    const std::string text = ss.str();
    // A key given twice in one object would be read as its last value, the
    // first silently dropped: refused, with its JSON path.
    std::vector<KeyFrame> frames;
    const auto after_value = [&frames] {
        if (!frames.empty() && frames.back().array) ++frames.back().index;
    };
    const nlohmann::json::parser_callback_t check = [&](int, nlohmann::json::parse_event_t event,
                                                        nlohmann::json& parsed) {
        using E = nlohmann::json::parse_event_t;
        switch (event) {
            case E::object_start: frames.push_back({}); break;
            case E::array_start: frames.push_back({true, 0, "", {}}); break;
            case E::object_end:
            case E::array_end:
                if (!frames.empty()) frames.pop_back();
                after_value();
                break;
            case E::key: {
                KeyFrame& f = frames.back();
                const std::string k = parsed.get<std::string>();
                if (std::find(f.keys.begin(), f.keys.end(), k) != f.keys.end())
                    throw SpecError(path, path_of(frames, k),
                                    "expected every key once in its object, got \"" + k +
                                        "\" twice (the first value would be dropped)");
                f.keys.push_back(k);
                f.key = k;
                break;
            }
            case E::value: after_value(); break;
        }
        return true;
    };
    try {
        return nlohmann::json::parse(text, check);
    } catch (const nlohmann::json::parse_error& e) {
        throw SpecError(path, "", "expected valid JSON, got a syntax error at " +
                                      line_column(text, e.byte > 0 ? e.byte - 1 : 0) + " (" + e.what() + ")");
    } catch (const nlohmann::json::out_of_range& e) {
        const auto [at, token] = first_overflowing_number(text);
        if (at == std::string::npos) throw SpecError(path, "", std::string("expected valid JSON, got ") + e.what());
        throw SpecError(path, "", "expected numbers within the range of a double (about 1.8e308), got " + token +
                                      " at " + line_column(text, at));
    }
}

JsonReader::JsonReader(const nlohmann::json& value, std::string file, std::string path)
    : value_(&value), file_(std::move(file)), path_(std::move(path)) {}

void JsonReader::fail(const std::string& message) const { throw SpecError(file_, path_, message); }

void JsonReader::fail(std::string_view key, const std::string& message) const {
    throw SpecError(file_, path_of(key), message);
}

void JsonReader::fail_expected(const std::string& expected) const {
    fail("expected " + expected + ", got " + describe_json(*value_));
}

void JsonReader::require_object() const {
    if (!value_->is_object()) fail_expected("an object");
}

void JsonReader::only_keys(std::initializer_list<std::string_view> allowed) const {
    only_keys(std::vector<std::string>(allowed.begin(), allowed.end()));
}

void JsonReader::only_keys(const std::vector<std::string>& allowed) const {
    require_object();
    for (const auto& [key, val] : value_->items()) {
        if (std::find(allowed.begin(), allowed.end(), key) != allowed.end()) continue;
        std::string hint;
        std::size_t best = 3;  // suggest only close matches
        for (const auto& a : allowed) {
            const std::size_t d = edit_distance(key, a);
            if (d < best) {
                best = d;
                hint = " (did you mean '" + a + "'?)";
            }
        }
        fail(key, "expected one of the keys " + join(allowed) + hint + ", got unknown key '" + key + "'");
    }
}

bool JsonReader::has(std::string_view key) const {
    require_object();
    return value_->contains(std::string(key));
}

JsonReader JsonReader::at(std::string_view key) const {
    if (!has(key)) fail(key, "expected a value, got nothing (required key is missing)");
    return {(*value_)[std::string(key)], file_, path_of(key)};
}

std::optional<JsonReader> JsonReader::find(std::string_view key) const {
    if (!has(key)) return std::nullopt;
    return JsonReader((*value_)[std::string(key)], file_, path_of(key));
}

std::string JsonReader::one_of_keys(std::initializer_list<std::string_view> keys) const {
    std::vector<std::string> names(keys.begin(), keys.end());
    std::vector<std::string> present;
    for (const auto& k : names)
        if (has(k)) present.push_back(k);
    if (present.size() != 1)
        fail("expected exactly one of the keys " + join(names) + ", got " +
             (present.empty() ? std::string("none") : join(present)));
    return present.front();
}

double JsonReader::as_number(const Range& r, std::string_view unit) const {
    if (!value_->is_number()) fail_expected(number_expectation(r, unit));
    const double x = value_->get<double>();
    if (!r.contains(x)) fail_expected(number_expectation(r, unit));
    return x;
}

std::string JsonReader::as_string() const {
    if (!value_->is_string() || value_->get<std::string>().empty()) fail_expected("a non-empty string");
    return value_->get<std::string>();
}

bool JsonReader::as_boolean() const {
    if (!value_->is_boolean()) fail_expected("a boolean (true or false)");
    return value_->get<bool>();
}

Vec3 JsonReader::as_vec3(std::string_view unit, const Range& r) const {
    const std::string expect = "an array of 3 numbers" + (r.describe().empty() ? "" : " " + r.describe()) +
                               " [x, y, z]" + unit_suffix(unit);
    if (!value_->is_array() || value_->size() != 3) fail_expected(expect);
    Vec3 v;
    for (std::size_t a = 0; a < 3; ++a) {
        const JsonReader e((*value_)[a], file_, path_ + "/" + std::to_string(a));
        v[static_cast<Eigen::Index>(a)] = e.as_number(r, unit);
    }
    return v;
}

std::vector<JsonReader> JsonReader::elements(std::size_t min_size) const {
    if (!value_->is_array())
        fail_expected(min_size ? "an array of at least " + std::to_string(min_size) + " element(s)" : "an array");
    if (value_->size() < min_size)
        fail_expected("an array of at least " + std::to_string(min_size) + " element(s)");
    std::vector<JsonReader> out;
    out.reserve(value_->size());
    for (std::size_t i = 0; i < value_->size(); ++i)
        out.emplace_back((*value_)[i], file_, path_ + "/" + std::to_string(i));
    return out;
}

double JsonReader::number(std::string_view key, const Range& r, std::string_view unit) const {
    if (!has(key)) fail(key, "expected " + number_expectation(r, unit) + ", got nothing (required key is missing)");
    return at(key).as_number(r, unit);
}

double JsonReader::number_or(std::string_view key, double fallback, const Range& r, std::string_view unit) const {
    return has(key) ? at(key).as_number(r, unit) : fallback;
}

std::optional<double> JsonReader::optional_number(std::string_view key, const Range& r,
                                                  std::string_view unit) const {
    if (!has(key)) return std::nullopt;
    return at(key).as_number(r, unit);
}

std::int64_t JsonReader::integer(std::string_view key, std::int64_t lo, std::int64_t hi) const {
    const std::string expect = "an integer in [" + std::to_string(lo) + ", " + std::to_string(hi) + "]";
    if (!has(key)) fail(key, "expected " + expect + ", got nothing (required key is missing)");
    const JsonReader e = at(key);
    const nlohmann::json& j = e.json();
    if (!j.is_number()) e.fail_expected(expect);
    std::int64_t v = 0;
    if (j.is_number_unsigned()) {
        const auto u = j.get<std::uint64_t>();
        if (u > static_cast<std::uint64_t>(hi)) e.fail_expected(expect);
        v = static_cast<std::int64_t>(u);
    } else if (j.is_number_integer()) {
        v = j.get<std::int64_t>();
    } else {
        const double d = j.get<double>();
        if (!std::isfinite(d) || std::floor(d) != d || std::abs(d) > 9.0e15) e.fail_expected(expect);
        v = static_cast<std::int64_t>(d);
    }
    if (v < lo || v > hi) e.fail_expected(expect);
    return v;
}

std::int64_t JsonReader::integer_or(std::string_view key, std::int64_t fallback, std::int64_t lo,
                                    std::int64_t hi) const {
    return has(key) ? integer(key, lo, hi) : fallback;
}

bool JsonReader::boolean(std::string_view key) const {
    if (!has(key)) fail(key, "expected a boolean (true or false), got nothing (required key is missing)");
    return at(key).as_boolean();
}

bool JsonReader::boolean_or(std::string_view key, bool fallback) const {
    return has(key) ? at(key).as_boolean() : fallback;
}

std::string JsonReader::string(std::string_view key) const {
    if (!has(key)) fail(key, "expected a non-empty string, got nothing (required key is missing)");
    return at(key).as_string();
}

std::string JsonReader::string_or(std::string_view key, const std::string& fallback) const {
    return has(key) ? at(key).as_string() : fallback;
}

std::string JsonReader::choice(std::string_view key, std::initializer_list<std::string_view> choices) const {
    std::vector<std::string> names(choices.begin(), choices.end());
    const std::string expect = "one of " + join(names);
    if (!has(key)) fail(key, "expected " + expect + ", got nothing (required key is missing)");
    const JsonReader e = at(key);
    if (!e.json().is_string()) e.fail_expected(expect);
    const std::string s = e.json().get<std::string>();
    if (std::find(names.begin(), names.end(), s) == names.end()) e.fail_expected(expect);
    return s;
}

std::string JsonReader::choice_or(std::string_view key, const std::string& fallback,
                                  std::initializer_list<std::string_view> choices) const {
    return has(key) ? choice(key, choices) : fallback;
}

Vec3 JsonReader::vec3(std::string_view key, std::string_view unit, const Range& r) const {
    if (!has(key))
        fail(key, "expected an array of 3 numbers [x, y, z]" + unit_suffix(unit) + ", got nothing (required key is missing)");
    return at(key).as_vec3(unit, r);
}

Vec3 JsonReader::vec3_or(std::string_view key, const Vec3& fallback, std::string_view unit, const Range& r) const {
    return has(key) ? at(key).as_vec3(unit, r) : fallback;
}

std::vector<JsonReader> JsonReader::array(std::string_view key, std::size_t min_size) const {
    if (!has(key)) fail(key, "expected an array, got nothing (required key is missing)");
    return at(key).elements(min_size);
}

std::vector<JsonReader> JsonReader::array_or_empty(std::string_view key) const {
    return has(key) ? at(key).elements() : std::vector<JsonReader>{};
}

}  // namespace shearlab
