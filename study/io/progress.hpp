// Progress lines on stderr (or any stream) for long runs, shared by the
// shear test, the scene runner and the study runner: stage, steps, simulated
// time, the stage's own measure (e.g. shear displacement) and an ETA from the
// fraction done. At most one line per `interval` seconds; silent when quiet.
#pragma once

#include <chrono>
#include <cstdio>
#include <iostream>
#include <string>

namespace shearlab {

// "42 s", "3.5 min", "1.2 h"
inline std::string duration_text(double s) {
    char buf[32];
    if (s < 120.0) std::snprintf(buf, sizeof buf, "%.0f s", s);
    else if (s < 7200.0) std::snprintf(buf, sizeof buf, "%.1f min", s / 60.0);
    else std::snprintf(buf, sizeof buf, "%.1f h", s / 3600.0);
    return buf;
}

class Progress {
public:
    // out == nullptr: quiet
    explicit Progress(std::ostream* out, double interval_s = 1.0) : out_(out), interval_(interval_s) {}
    explicit Progress(bool quiet, double interval_s = 1.0) : Progress(quiet ? nullptr : &std::cerr, interval_s) {}

    void start_stage(const std::string& name) {
        stage_ = name;
        stage_start_ = std::chrono::steady_clock::now();
        last_ = stage_start_ - std::chrono::hours(1);
        line("[" + stage_ + "] started");
    }
    // True when a progress line is due (cheap; call before building `detail`).
    [[nodiscard]] bool due() const {
        return out_ && std::chrono::duration<double>(std::chrono::steady_clock::now() - last_).count() >= interval_;
    }
    // fraction in [0, 1] or < 0 when unknown; detail is free text.
    void update(unsigned long long steps, double sim_time, double fraction, const std::string& detail) {
        if (!due()) return;
        const auto now = std::chrono::steady_clock::now();
        last_ = now;
        const double el = std::chrono::duration<double>(now - stage_start_).count();
        std::string eta = "ETA ?";
        if (fraction > 1e-6 && fraction <= 1.0) eta = "ETA " + duration_text(el * (1.0 - fraction) / fraction);
        char head[96];
        std::snprintf(head, sizeof head, "step %llu  t = %.4f s  ", steps, sim_time);
        line("[" + stage_ + "] " + head + detail + "  " + eta);
    }
    void finish_stage(const std::string& summary) {
        const double el =
            std::chrono::duration<double>(std::chrono::steady_clock::now() - stage_start_).count();
        char buf[48];
        std::snprintf(buf, sizeof buf, "] done in %.1f s: ", el);
        line("[" + stage_ + buf + summary);
    }
    [[nodiscard]] bool quiet() const { return out_ == nullptr; }

private:
    void line(const std::string& s) const {
        if (out_) *out_ << s << "\n" << std::flush;
    }
    std::ostream* out_;
    double interval_;
    std::string stage_;
    std::chrono::steady_clock::time_point stage_start_{}, last_{};
};

}  // namespace shearlab
