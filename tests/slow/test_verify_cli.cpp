// `shearlab verify` runs the whole suite, exits 0 when all rows pass, and
// writes the CSV table with unit-carrying columns.
#include <gtest/gtest.h>

#include "../physics/verify_cli_util.hpp"

namespace shearlab {
namespace {

TEST(VerifyCliFull, RunsAllCasesAndWritesCsv) {
    const verifytest::VerifyTable t = verifytest::run_verify_cli("", "shearlab_verify_full_test.csv");
    ASSERT_EQ(t.exit_code, 0);
    EXPECT_EQ(t.header, "case,quantity,computed,analytic,unit,error_percent,tolerance_percent,result");
    EXPECT_GT(t.rows, 100u);
    EXPECT_EQ(t.fails, 0u);
}

}  // namespace
}  // namespace shearlab
