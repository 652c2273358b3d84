// Helpers for the physics tests of the verification cases (study/verify/).
//
// The cases return rows {computed, analytic, tolerance} for `shearlab verify`;
// the tests do not trust the row's tolerance or its error: each test states its
// own bound for every quantity (RowBound, with the reason for the number beside
// it) and computes the error here from the computed and the analytic values.
// Loosening a row in study/verify/ therefore loosens nothing here, and a row
// that appears there without a bound in the test, or a bound whose row
// disappeared, fails the test.
#pragma once

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <string>
#include <utility>
#include <vector>

#include "core/exec/parallel.hpp"
#include "study/verify/verify.hpp"

namespace shearlab::testing_util {

// The cases have 1-6 particles: OpenMP fork/join per loop costs more than the
// work (and much more on a loaded machine), so they run on one thread; the
// thread count is restored afterwards.
class OneThread : public ::testing::Test {
protected:
    void SetUp() override {
        saved_ = thread_count();
        set_thread_count(1);
    }
    void TearDown() override { set_thread_count(saved_); }

private:
    int saved_ = 1;
};

// The bound a test states for the rows whose quantity begins with `quantity`
// (and, when `case_part` is not empty, whose case name contains it):
//   |computed - analytic| / ref <= tolerance,  ref = scale if scale > 0, else |analytic|.
struct RowBound {
    RowBound(std::string q, double tol, double sc = 0.0, std::string part = {})
        : quantity(std::move(q)), tolerance(tol), scale(sc), case_part(std::move(part)) {}
    std::string quantity;
    double tolerance = 0.0;
    double scale = 0.0;
    std::string case_part;
};

// The error of a row against the test's own reference; +inf when the
// reference is undefined or the computed value is not finite.
[[nodiscard]] inline double row_error(const VerifyRow& r, double scale) {
    const double ref = scale > 0.0 ? scale : std::abs(r.analytic);
    if (!(ref > 0.0) || !std::isfinite(r.computed) || !std::isfinite(r.analytic)) return INFINITY;
    return std::abs(r.computed - r.analytic) / ref;
}

// Every row must match a bound (the first that matches) and be within it;
// there must be `expected_rows` rows and every bound must match one.
inline void expect_rows_within(const std::vector<VerifyRow>& rows, const std::vector<RowBound>& bounds,
                               std::size_t expected_rows) {
    EXPECT_EQ(rows.size(), expected_rows) << "rows of the case (a row added or dropped in study/verify/)";
    std::vector<int> used(bounds.size(), 0);
    for (const VerifyRow& r : rows) {
        std::size_t k = 0;
        while (k < bounds.size() &&
               !(r.quantity.rfind(bounds[k].quantity, 0) == 0 &&
                 (bounds[k].case_part.empty() || r.case_name.find(bounds[k].case_part) != std::string::npos)))
            ++k;
        if (k == bounds.size()) {
            ADD_FAILURE() << r.case_name << ": " << r.quantity << ": no bound in the test for this row";
            continue;
        }
        ++used[k];
        const double err = row_error(r, bounds[k].scale);
        EXPECT_LE(err, bounds[k].tolerance)
            << r.case_name << ": " << r.quantity << ": computed " << r.computed << " " << r.unit << ", analytic "
            << r.analytic << ", error " << err << " > the test's bound " << bounds[k].tolerance;
    }
    for (std::size_t k = 0; k < bounds.size(); ++k)
        EXPECT_GT(used[k], 0) << "bound '" << bounds[k].quantity << "' (" << bounds[k].case_part
                              << ") matched no row";
}

inline std::string format_g(const char* fmt, double x) {
    char buf[64];
    std::snprintf(buf, sizeof buf, fmt, x);
    return buf;
}

}  // namespace shearlab::testing_util
