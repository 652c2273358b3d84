// A small validating reader for JSON input files (scenes, bonds, shear boxes).
//
// Every value is read through a `JsonReader` that knows the file it came from
// and its JSON Pointer path (RFC 6901, e.g. `/materials/0/poisson_ratio`), so
// every error can say exactly where it is and what was expected:
//
//     scene.json: /materials/0/poisson_ratio: expected a number in (-1, 0.5) (-), got 0.7
//
// Usage pattern (one function per JSON object, mapping it to a plain struct):
//
//     Material read_material(const JsonReader& r) {
//         r.only_keys({"name", "shear_modulus", "poisson_ratio", "density"});  // rejects typos
//         Material m;
//         m.name = r.string("name");
//         m.shear_modulus = r.number("shear_modulus", Range::positive(), "Pa");
//         m.poisson_ratio = r.number("poisson_ratio", Range::open(-1.0, 0.5), "-");
//         m.density = r.number("density", Range::positive(), "kg/m^3");
//         return m;
//     }
//     for (const JsonReader& e : root.array("materials")) mats.push_back(read_material(e));
//
// Rules the reader enforces: the value has the requested JSON type (booleans
// are not numbers, 1.5 is not an integer), numbers are finite and inside their
// range, required keys are present, and `only_keys` rejects any key the parser
// does not know (with a "did you mean" suggestion). Errors are `SpecError`
// (a std::runtime_error) with the message `FILE: /json/path: expected ..., got ...`.
#pragma once

#include <cstdint>
#include <initializer_list>
#include <limits>
#include <optional>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

#include <nlohmann/json.hpp>

#include "core/vec.hpp"

namespace shearlab {

class SpecError : public std::runtime_error {
public:
    SpecError(const std::string& file, const std::string& path, const std::string& what);
    [[nodiscard]] const std::string& file() const { return file_; }
    [[nodiscard]] const std::string& path() const { return path_; }

private:
    std::string file_;
    std::string path_;
};

// An interval for a number: [lo, hi], either end open or unbounded.
struct Range {
    double lo = -std::numeric_limits<double>::infinity();
    double hi = std::numeric_limits<double>::infinity();
    bool lo_open = false;
    bool hi_open = false;

    [[nodiscard]] static Range any() { return {}; }
    [[nodiscard]] static Range positive() { return {0.0, std::numeric_limits<double>::infinity(), true, false}; }
    [[nodiscard]] static Range non_negative() { return {0.0, std::numeric_limits<double>::infinity(), false, false}; }
    [[nodiscard]] static Range at_least(double a) { return {a, std::numeric_limits<double>::infinity(), false, false}; }
    [[nodiscard]] static Range open(double a, double b) { return {a, b, true, true}; }          // (a, b)
    [[nodiscard]] static Range closed(double a, double b) { return {a, b, false, false}; }      // [a, b]
    [[nodiscard]] static Range open_closed(double a, double b) { return {a, b, true, false}; }  // (a, b]
    [[nodiscard]] bool contains(double x) const;
    [[nodiscard]] std::string describe() const;  // "> 0", "in (-1, 0.5)", "" for any
};

// A number for messages: shortest of `precision` significant digits (15 keeps
// input values recognisable, 6 suits measured quantities).
[[nodiscard]] std::string format_number(double x, int precision = 15);
// Short rendering of a JSON value for error messages ("string \"abc\"", "7", "an object").
[[nodiscard]] std::string describe_json(const nlohmann::json& j);
// Escapes a key for use in a JSON Pointer (~ -> ~0, / -> ~1).
[[nodiscard]] std::string pointer_escape(std::string_view key);
// Whether the JSON Pointer `path` is `pointer` or a path inside it.
[[nodiscard]] bool pointer_within(const std::string& path, const std::string& pointer);
// The keys of two objects whose values differ (a key one lacks counts as
// null), in key order; none when either is not an object.
[[nodiscard]] std::vector<std::string> differing_keys(const nlohmann::json& a, const nlohmann::json& b);

// Reads and parses a JSON file; a missing file or a syntax error is a SpecError
// naming the file (and the line and column of the syntax error).
[[nodiscard]] nlohmann::json load_json_file(const std::string& path);

class JsonReader {
public:
    // `value` must outlive the reader (readers are cheap views).
    JsonReader(const nlohmann::json& value, std::string file, std::string path = "");

    [[nodiscard]] const nlohmann::json& json() const { return *value_; }
    [[nodiscard]] const std::string& file() const { return file_; }
    [[nodiscard]] const std::string& path() const { return path_; }  // "" is the root
    [[nodiscard]] std::string path_of(std::string_view key) const { return path_ + "/" + pointer_escape(key); }

    // Errors at this value or at one of its keys.
    [[noreturn]] void fail(const std::string& message) const;
    [[noreturn]] void fail(std::string_view key, const std::string& message) const;
    // "expected EXPECTED, got <description of the value>"
    [[noreturn]] void fail_expected(const std::string& expected) const;

    // --- this value as an object ------------------------------------------
    void require_object() const;
    // Throws on any key not in `allowed` (the allowed list is in the message).
    void only_keys(std::initializer_list<std::string_view> allowed) const;
    void only_keys(const std::vector<std::string>& allowed) const;
    [[nodiscard]] bool has(std::string_view key) const;  // present (null counts as present, and fails typed reads)
    [[nodiscard]] JsonReader at(std::string_view key) const;  // required key of any type
    [[nodiscard]] std::optional<JsonReader> find(std::string_view key) const;
    // Exactly one of `keys` must be present; returns it.
    [[nodiscard]] std::string one_of_keys(std::initializer_list<std::string_view> keys) const;

    // --- typed members (required unless an `_or` default is given) --------
    [[nodiscard]] double number(std::string_view key, const Range& r, std::string_view unit) const;
    [[nodiscard]] double number_or(std::string_view key, double fallback, const Range& r,
                                   std::string_view unit) const;
    [[nodiscard]] std::optional<double> optional_number(std::string_view key, const Range& r,
                                                        std::string_view unit) const;
    // Integers: JSON integers only (or numbers with no fractional part, e.g. 1e4).
    [[nodiscard]] std::int64_t integer(std::string_view key, std::int64_t lo, std::int64_t hi) const;
    [[nodiscard]] std::int64_t integer_or(std::string_view key, std::int64_t fallback, std::int64_t lo,
                                          std::int64_t hi) const;
    [[nodiscard]] bool boolean(std::string_view key) const;
    [[nodiscard]] bool boolean_or(std::string_view key, bool fallback) const;
    [[nodiscard]] std::string string(std::string_view key) const;  // non-empty
    [[nodiscard]] std::string string_or(std::string_view key, const std::string& fallback) const;
    // A string that must be one of `choices`.
    [[nodiscard]] std::string choice(std::string_view key, std::initializer_list<std::string_view> choices) const;
    [[nodiscard]] std::string choice_or(std::string_view key, const std::string& fallback,
                                        std::initializer_list<std::string_view> choices) const;
    // [x, y, z] of finite numbers, each in `r`.
    [[nodiscard]] Vec3 vec3(std::string_view key, std::string_view unit, const Range& r = Range::any()) const;
    [[nodiscard]] Vec3 vec3_or(std::string_view key, const Vec3& fallback, std::string_view unit,
                               const Range& r = Range::any()) const;
    // The elements of an array member, each with its path `/key/i`.
    [[nodiscard]] std::vector<JsonReader> array(std::string_view key, std::size_t min_size = 0) const;
    [[nodiscard]] std::vector<JsonReader> array_or_empty(std::string_view key) const;

    // --- this value itself -------------------------------------------------
    [[nodiscard]] double as_number(const Range& r, std::string_view unit) const;
    [[nodiscard]] std::string as_string() const;
    [[nodiscard]] bool as_boolean() const;
    [[nodiscard]] Vec3 as_vec3(std::string_view unit, const Range& r = Range::any()) const;
    [[nodiscard]] std::vector<JsonReader> elements(std::size_t min_size = 0) const;  // this value as an array

private:
    const nlohmann::json* value_;
    std::string file_;
    std::string path_;
};

}  // namespace shearlab
