// `shearlab verify --case NAME` runs one case, exits 0 when its rows pass,
// and writes the CSV table (the whole suite runs in tests/slow/).
#include <gtest/gtest.h>

#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <string>

#include <sys/wait.h>

namespace shearlab {
namespace {

TEST(VerifyCli, RunsOneCaseAndWritesCsv) {
    const std::string csv = ::testing::TempDir() + "shearlab_verify_case_test.csv";
    const std::string cmd = std::string(SHEARLAB_BINARY) + " verify --quiet --case test1_glass --csv " + csv + " > /dev/null";
    const int rc = std::system(cmd.c_str());
    ASSERT_EQ(rc, 0) << cmd;
    std::ifstream in(csv);
    ASSERT_TRUE(in.good()) << csv;
    std::string header;
    std::getline(in, header);
    EXPECT_EQ(header, "case,quantity,computed,analytic,unit,error_percent,tolerance_percent,result");
    std::size_t rows = 0, fails = 0;
    for (std::string line; std::getline(in, line);) {
        ++rows;
        if (line.size() >= 4 && line.substr(line.size() - 4) == "FAIL") ++fails;
    }
    EXPECT_EQ(rows, 4u);
    EXPECT_EQ(fails, 0u);
    std::remove(csv.c_str());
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
