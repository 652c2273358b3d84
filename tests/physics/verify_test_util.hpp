// Helpers for the physics tests that assert the verification rows
// (study/verify/verify.hpp): every row must be within its stated tolerance.
#pragma once

#include <gtest/gtest.h>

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

inline void expect_rows_pass(const std::vector<VerifyRow>& rows) {
    ASSERT_FALSE(rows.empty());
    for (const VerifyRow& r : rows)
        EXPECT_LE(r.rel_error, r.tolerance)
            << r.case_name << ": " << r.quantity << ": computed " << r.computed << " " << r.unit << ", analytic "
            << r.analytic << ", error " << 100.0 * r.rel_error << " % > tolerance " << 100.0 * r.tolerance << " %";
}

}  // namespace shearlab::testing_util
