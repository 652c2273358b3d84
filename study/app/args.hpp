// The command-line reader every sub-command shares: options with values,
// numbers checked in full ("--threads 2x" is an error, not 2), and usage
// errors as std::invalid_argument with a message naming the option.
//
//     ArgReader r(args);
//     while (r.next()) {
//         if (r.is("--out")) out = r.value();
//         else if (r.is("--threads")) threads = r.integer(1);
//         else if (r.is("--quiet")) quiet = true;
//         else positional.push_back(r.positional());  // throws on an unknown option
//     }
#pragma once

#include <charconv>
#include <cstdint>
#include <limits>
#include <stdexcept>
#include <string>
#include <vector>

namespace shearlab::app {

class ArgReader {
public:
    explicit ArgReader(const std::vector<std::string>& args) : args_(args) {}

    // Moves to the next argument; false when there is none.
    bool next() { return ++i_ < args_.size(); }
    [[nodiscard]] const std::string& current() const { return args_[i_]; }
    [[nodiscard]] bool is(const char* option) const { return current() == option; }

    // The value following the current option.
    const std::string& value() {
        if (i_ + 1 >= args_.size()) throw std::invalid_argument("option " + current() + " needs a value");
        return args_[++i_];
    }
    std::int64_t integer(std::int64_t lo, std::int64_t hi = std::numeric_limits<std::int64_t>::max()) {
        const std::string opt = current();
        const std::string& v = value();
        std::int64_t x = 0;
        const auto [p, ec] = std::from_chars(v.data(), v.data() + v.size(), x);
        if (ec != std::errc() || p != v.data() + v.size() || x < lo || x > hi)
            throw std::invalid_argument("option " + opt + " expects an integer >= " + std::to_string(lo) +
                                        (hi < std::numeric_limits<std::int64_t>::max() ? " and <= " + std::to_string(hi)
                                                                                        : std::string()) +
                                        ", got '" + v + "'");
        return x;
    }
    double number_positive() {
        const std::string opt = current();
        const std::string& v = value();
        double x = 0.0;
        const auto [p, ec] = std::from_chars(v.data(), v.data() + v.size(), x);
        if (ec != std::errc() || p != v.data() + v.size() || !(x > 0.0) || x == std::numeric_limits<double>::infinity())
            throw std::invalid_argument("option " + opt + " expects a number > 0, got '" + v + "'");
        return x;
    }
    // The current argument as a positional one; an unknown option is an error.
    const std::string& positional() const {
        if (!current().empty() && current()[0] == '-') throw std::invalid_argument("unknown option '" + current() + "'");
        return current();
    }

private:
    const std::vector<std::string>& args_;
    std::size_t i_ = static_cast<std::size_t>(-1);
};

// "K/N" of --shard (1 <= K <= N) into k = K and n = N; std::invalid_argument
// naming the option and the value otherwise.
inline void parse_shard(const std::string& s, int& k, int& n) {
    const auto slash = s.find('/');
    try {
        if (slash == std::string::npos) throw std::invalid_argument("");
        std::size_t a = 0, b = 0;
        k = std::stoi(s.substr(0, slash), &a);
        n = std::stoi(s.substr(slash + 1), &b);
        if (a != slash || b != s.size() - slash - 1) throw std::invalid_argument("");
    } catch (const std::exception&) {
        throw std::invalid_argument("--shard expects K/N with integers 1 <= K <= N, got '" + s + "'");
    }
    if (n < 1 || k < 1 || k > n)
        throw std::invalid_argument("--shard expects K/N with 1 <= K <= N, got '" + s + "'");
}

}  // namespace shearlab::app
