// `shearlab verify` runs the whole suite, exits 0 when all rows pass, and
// writes the CSV table with unit-carrying columns.
#include <gtest/gtest.h>

#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <string>

namespace shearlab {
namespace {

TEST(VerifyCliFull, RunsAllCasesAndWritesCsv) {
    const std::string csv = ::testing::TempDir() + "shearlab_verify_full_test.csv";
    const std::string cmd = std::string(SHEARLAB_BINARY) + " verify --quiet --csv " + csv + " > /dev/null";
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
    EXPECT_GT(rows, 100u);
    EXPECT_EQ(fails, 0u);
    std::remove(csv.c_str());
}

}  // namespace
}  // namespace shearlab
