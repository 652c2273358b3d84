// `shearlab verify --case NAME` runs one case, exits 0 when its rows pass,
// and writes the CSV table (the whole suite runs in tests/slow/).
#include <gtest/gtest.h>

#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <string>

#include <sys/wait.h>

#include "verify_cli_util.hpp"

namespace shearlab {
namespace {

TEST(VerifyCli, RunsOneCaseAndWritesCsv) {
    const verifytest::VerifyTable t = verifytest::run_verify_cli("--case test1_glass", "shearlab_verify_case_test.csv");
    ASSERT_EQ(t.exit_code, 0);
    EXPECT_EQ(t.header, "case,quantity,computed,analytic,unit,error_percent,tolerance_percent,result");
    EXPECT_EQ(t.rows, 4u);
    EXPECT_EQ(t.fails, 0u);
}

TEST(VerifyCli, UnknownOptionIsUsageError) {
    const std::string cmd = std::string(SHEARLAB_BINARY) + " verify --bogus > /dev/null 2>&1";
    const int rc = std::system(cmd.c_str());
    ASSERT_TRUE(WIFEXITED(rc));
    EXPECT_EQ(WEXITSTATUS(rc), 2);
    const std::string bad_case = std::string(SHEARLAB_BINARY) + " verify --case no_such_case > /dev/null 2>&1";
    const int rc2 = std::system(bad_case.c_str());
    ASSERT_TRUE(WIFEXITED(rc2));
    EXPECT_EQ(WEXITSTATUS(rc2), 2);
}

}  // namespace
}  // namespace shearlab
