// Progress lines on stderr for long runs: stage, steps, simulated time, the
// stage's own measure (e.g. shear displacement) and an ETA from the fraction
// done. At most one line per `interval` seconds; silent when quiet.
#pragma once

#include <chrono>
#include <cstdio>
#include <string>

namespace shearlab {

class Progress {
public:
    explicit Progress(bool quiet, double interval_s = 1.0) : quiet_(quiet), interval_(interval_s) {}

    void start_stage(const std::string& name) {
        stage_ = name;
        stage_start_ = std::chrono::steady_clock::now();
        last_ = stage_start_ - std::chrono::hours(1);
        if (!quiet_) std::fprintf(stderr, "[%s] started\n", stage_.c_str());
    }
    // fraction in [0, 1] or < 0 when unknown; detail is free text.
    void update(unsigned long long steps, double sim_time, double fraction, const std::string& detail) {
        if (quiet_) return;
        const auto now = std::chrono::steady_clock::now();
        if (std::chrono::duration<double>(now - last_).count() < interval_) return;
        last_ = now;
        const double el = std::chrono::duration<double>(now - stage_start_).count();
        char eta[64] = "ETA ?";
        if (fraction > 1e-6 && fraction <= 1.0) std::snprintf(eta, sizeof eta, "ETA %.0f s", el * (1.0 - fraction) / fraction);
        std::fprintf(stderr, "[%s] step %llu  t = %.4f s  %s  %s\n", stage_.c_str(), steps, sim_time, detail.c_str(), eta);
    }
    void finish_stage(const std::string& summary) {
        if (quiet_) return;
        const double el =
            std::chrono::duration<double>(std::chrono::steady_clock::now() - stage_start_).count();
        std::fprintf(stderr, "[%s] done in %.1f s: %s\n", stage_.c_str(), el, summary.c_str());
    }
    [[nodiscard]] bool quiet() const { return quiet_; }

private:
    bool quiet_;
    double interval_;
    std::string stage_;
    std::chrono::steady_clock::time_point stage_start_{}, last_{};
};

}  // namespace shearlab
