// Runs `shearlab verify ARGS --quiet --csv FILE` and reads its CSV table back
// (tests/physics/test_verify_cli.cpp, tests/slow/test_verify_cli.cpp).
#pragma once

#include <gtest/gtest.h>

#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <string>

#include "tests/temp_dir.hpp"

namespace shearlab::verifytest {

struct VerifyTable {
    int exit_code = -1;  // std::system's status
    std::string header;
    std::size_t rows = 0, fails = 0;
};

inline VerifyTable run_verify_cli(const std::string& args, const std::string& csv_name) {
    VerifyTable t;
    const test::TempDir tmp("verify_cli");  // a fixed /tmp name would be shared by two test runs
    const std::string csv = (tmp / csv_name).string();
    const std::string cmd = std::string(SHEARLAB_BINARY) + " verify --quiet " + args + " --csv " + csv + " > /dev/null";
    t.exit_code = std::system(cmd.c_str());
    std::ifstream in(csv);
    EXPECT_TRUE(in.good()) << csv;
    std::getline(in, t.header);
    for (std::string line; std::getline(in, line);) {
        ++t.rows;
        if (line.size() >= 4 && line.substr(line.size() - 4) == "FAIL") ++t.fails;
    }
    return t;
}

}  // namespace shearlab::verifytest
