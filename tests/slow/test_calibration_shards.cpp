// `shearlab calibrate --shard K/N`: two shares of one calibration, started at
// once as two processes on one folder (a job array on a shared file system),
// split every batch's runs and wait for each other. Together they must finish
// the calibration: the same calibration run afterwards without --shard finds
// every run finished (it runs nothing: no case result is rewritten) and gives
// the same best parameters, bit for bit, as the shares wrote. A share alone,
// with a short wait, stops with an error naming the runs it waited for.
#include <gtest/gtest.h>

#include <fcntl.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <string>

#include <nlohmann/json.hpp>

#include "study/io/json_reader.hpp"
#include "tests/temp_dir.hpp"

#include "tests/slow/tiny_enschede.hpp"

namespace shearlab {
namespace {

namespace fs = std::filesystem;

nlohmann::json tiny_case() { return test::tiny_enschede_case(0.003); }

// id -> last write time of every case result under DIR/runs
std::map<std::string, fs::file_time_type> results(const fs::path& dir) {
    std::map<std::string, fs::file_time_type> m;
    for (const auto& e : fs::recursive_directory_iterator(dir / "runs"))
        if (e.path().parent_path().filename() == "cases") m[e.path().string()] = fs::last_write_time(e.path());
    return m;
}

TEST(CalibrationShards, TwoSharesFinishTheCalibrationTogether) {
    const test::TempDir dir("calshards");
    {
        std::ofstream f(dir / "tiny.json");
        f << tiny_case().dump(2);
        std::ofstream m(dir / "measured.csv");
        m << "horizontal_displacement_mm,shear_force_N\n";
        for (int i = 0; i <= 30; ++i) m << 0.1 * i << "," << 120.0 * (1.0 - std::exp(-0.1 * i / 0.5)) << "\n";
        const nlohmann::json cal = {
            {"base_case", "tiny.json"},
            {"tests", {{{"name", "lab"}, {"file", "measured.csv"}, {"format", "csv"}, {"normal_load", 300.0}}}},
            {"preparation", {{"zero_force_points", 0}, {"displacement_origin", false}}},
            {"parameters", {{{"name", "friction"}, {"path", "contact.friction"}, {"min", 0.3}, {"max", 0.9}}}},
            {"seeds", {{"first", 1}, {"pool", 2}}},
            {"budget", {{"points", 9}, {"batch", 2}, {"replicates", 2}}}};
        std::ofstream c(dir / "cal.json");
        c << cal.dump(2);
    }
    const std::string out = (dir / "out").string(), cache = (dir / "cache").string(), cal = (dir / "cal.json").string();
    pid_t pids[2];
    for (int k = 0; k < 2; ++k) {
        const std::string share = std::to_string(k + 1) + "/2";
        pids[k] = fork();
        ASSERT_GE(pids[k], 0);
        if (pids[k] == 0) {
            const int null = ::open("/dev/null", O_WRONLY);
            if (null >= 0) {
                ::dup2(null, 1);
                ::dup2(null, 2);
            }
            execl(SHEARLAB_BINARY, SHEARLAB_BINARY, "calibrate", cal.c_str(), "--out", out.c_str(), "--cache",
                  cache.c_str(), "--shard", share.c_str(), "--quiet", static_cast<char*>(nullptr));
            _exit(127);
        }
    }
    for (pid_t p : pids) {
        int status = 0;
        ASSERT_EQ(waitpid(p, &status, 0), p);
        ASSERT_TRUE(WIFEXITED(status));
        EXPECT_EQ(WEXITSTATUS(status), 0);
    }
    const nlohmann::json shared = load_json_file(out + "/calibration.json");
    const auto before = results(dir / "out");
    // every point used (one test each) has its result, and the best point's replicates
    ASSERT_GE(before.size(), shared.at("points_used").get<std::size_t>() + 2);
    const std::string cmd = std::string(SHEARLAB_BINARY) + " calibrate " + cal + " --out " + out + " --cache " + cache +
                            " --quiet > /dev/null 2>&1";
    ASSERT_EQ(std::system(cmd.c_str()), 0) << cmd;
    EXPECT_EQ(results(dir / "out"), before) << "the calibration without --shard ran again what the shares had run";
    const nlohmann::json whole = load_json_file(out + "/calibration.json");
    EXPECT_EQ(whole.at("parameters"), shared.at("parameters"));
    EXPECT_EQ(whole.at("points_used"), shared.at("points_used"));

    // one share alone, in a fresh folder, gives up waiting for the other
    const std::string lone = (dir / "lone").string();
    const std::string one = std::string(SHEARLAB_BINARY) + " calibrate " + cal +
                            " --out " + lone + " --cache " + cache + " --shard 1/2 --shard-wait 1 --quiet > " +
                            (dir / "lone.txt").string() + " 2>&1";
    EXPECT_NE(std::system(one.c_str()), 0);
    std::ifstream in(dir / "lone.txt");
    const std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    EXPECT_NE(text.find("share 1/2 waited"), std::string::npos) << text;
    EXPECT_NE(text.find("run the missing shares"), std::string::npos) << text;
}

}  // namespace
}  // namespace shearlab
