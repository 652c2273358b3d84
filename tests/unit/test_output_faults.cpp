// Output faults: a second run into a directory another run is writing into, a
// read-only output directory and a full disk (RLIMIT_FSIZE in a child
// process, SIGXFSZ ignored, so that writes fail with EFBIG as on a full file
// system). Each gives a clear error naming the directory or file; a finished
// result is never left truncated; a rerun after the fault gives the same
// bits as an undisturbed run.
#include <gtest/gtest.h>

#include <signal.h>
#include <sys/resource.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <array>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <functional>
#include <sstream>
#include <string>

#include <nlohmann/json.hpp>

#include "study/io/output_lock.hpp"
#include "study/io/scene.hpp"
#include "study/protocol/scene_runner.hpp"
#include "tests/temp_dir.hpp"

namespace shearlab {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

// Two spheres meeting: a time series of 401 rows (about 60 kB).
json scene() {
    return json::parse(R"({
      "materials": [{"name": "soil", "shear_modulus": 1.0e7, "poisson_ratio": 0.25, "density": 2000}],
      "interactions": [{"materials": ["soil", "soil"], "restitution": 0.5, "friction": 0.4}],
      "particles": [
        {"id": 1, "material": "soil", "radius": 0.001, "position": [0, 0, 0], "velocity": [0.5, 0, 0]},
        {"id": 2, "material": "soil", "radius": 0.001, "position": [0.0021, 0, 0], "velocity": [-0.5, 0, 0]}
      ],
      "time_step": {"rayleigh_fraction": 0.2},
      "stages": [{"steps": 400}],
      "outputs": {"time_series_every": 1, "vtk": false, "csv": true}
    })");
}

std::string run_into(const fs::path& dir) {
    try {
        Scene s = build_scene(parse_scene(scene(), "scene.json"));
        RunOptions o;
        o.out_dir = dir.string();
        (void)run_scene(s, o);
    } catch (const std::exception& e) {
        return e.what();
    }
    return "";
}

std::string slurp(const fs::path& p) {
    std::ifstream in(p, std::ios::binary);
    std::stringstream ss;
    ss << in.rdbuf();
    return ss.str();
}

// Runs `body` in a child process and returns what it wrote on the pipe (its
// error message) and its exit status through `status`.
std::string in_child(const std::function<std::string()>& body, int& status) {
    std::array<int, 2> fds{};
    if (::pipe(fds.data()) != 0) return "pipe failed";
    const pid_t pid = ::fork();
    if (pid == 0) {
        ::close(fds[0]);
        const std::string msg = body();
        const ssize_t w = ::write(fds[1], msg.data(), msg.size());
        ::_exit(w >= 0 && msg.empty() ? 0 : 1);
    }
    ::close(fds[1]);
    std::string out;
    char buf[512];
    for (ssize_t n; (n = ::read(fds[0], buf, sizeof buf)) > 0;) out.append(buf, static_cast<std::size_t>(n));
    ::close(fds[0]);
    ::waitpid(pid, &status, 0);
    return out;
}

TEST(OutputFaults, ASecondRunIntoTheSameDirectoryIsRefused) {
    const test::TempDir tmp("faults_lock");
    const fs::path dir = tmp.path() / "out";
    ASSERT_EQ(run_into(dir), "");
    const std::string finished = slurp(dir / "time_series.csv");
    {
        const OutputLock first(dir.string());
        try {
            const OutputLock second(dir.string());
            FAIL() << "the second lock was granted";
        } catch (const std::runtime_error& e) {
            const std::string m = e.what();
            EXPECT_NE(m.find("another run (pid " + std::to_string(::getpid()) + ") is writing into the output "
                             "directory '" + dir.string() + "'"),
                      std::string::npos)
                << m;
        }
        // the CLI refuses to start and leaves the finished files alone
        const fs::path scene_file = tmp.path() / "scene.json";
        std::ofstream(scene_file) << scene().dump();
        const std::string cmd = std::string(SHEARLAB_BINARY) + " run " + scene_file.string() + " --out " +
                                dir.string() + " --quiet 2>" + (tmp.path() / "err.txt").string();
        const int rc = std::system(cmd.c_str());
        EXPECT_TRUE(WIFEXITED(rc) && WEXITSTATUS(rc) == 1) << rc;
        EXPECT_NE(slurp(tmp.path() / "err.txt").find("another run"), std::string::npos);
        EXPECT_EQ(slurp(dir / "time_series.csv"), finished);
    }
    const OutputLock again(dir.string());  // released with the first
}

// A full disk in the middle of the time series: the error names the file,
// run.json (the mark of a finished run) is absent, FAILED says why, and a
// rerun without the limit writes the same time series as an undisturbed run.
TEST(OutputFaults, FullDiskGivesAClearErrorAndARerunRecovers) {
    const test::TempDir tmp("faults_full");
    ASSERT_EQ(run_into(tmp.path() / "ref"), "");
    const std::string ref = slurp(tmp.path() / "ref" / "time_series.csv");
    ASSERT_GT(ref.size(), 20000u);
    const fs::path dir = tmp.path() / "out";
    int status = 0;
    const std::string msg = in_child(
        [&] {
            ::signal(SIGXFSZ, SIG_IGN);
            const rlimit lim{16384, 16384};
            if (::setrlimit(RLIMIT_FSIZE, &lim) != 0) return std::string("setrlimit failed");
            return run_into(dir);
        },
        status);
    EXPECT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 1) << msg;
    EXPECT_NE(msg.find((dir / "time_series.csv").string()), std::string::npos) << msg;
    EXPECT_FALSE(fs::exists(dir / "run.json"));
    EXPECT_TRUE(fs::exists(dir / "FAILED"));
    ASSERT_EQ(run_into(dir), "");
    EXPECT_EQ(slurp(dir / "time_series.csv"), ref);
    EXPECT_TRUE(fs::exists(dir / "run.json"));
    EXPECT_FALSE(fs::exists(dir / "FAILED"));
}

// A read-only output directory (root ignores permissions: the child drops to
// the unprivileged uid 65534 first): the error names the directory.
TEST(OutputFaults, ReadOnlyOutputDirectoryIsNamed) {
    const test::TempDir tmp("faults_ro");
    const fs::path dir = tmp.path() / "ro";
    fs::create_directories(dir);
    fs::permissions(dir, fs::perms::owner_read | fs::perms::owner_exec | fs::perms::group_read |
                             fs::perms::group_exec | fs::perms::others_read | fs::perms::others_exec);
    fs::permissions(tmp.path(), fs::perms::all);  // the child must reach it
    int status = 0;
    const std::string msg = in_child(
        [&] {
            if (::geteuid() == 0 && (::setgid(65534) != 0 || ::setuid(65534) != 0))
                return std::string("SKIP: cannot drop root");
            return run_into(dir);
        },
        status);
    fs::permissions(dir, fs::perms::owner_all);
    if (msg.rfind("SKIP", 0) == 0) GTEST_SKIP() << msg;
    EXPECT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 1) << msg;
    EXPECT_NE(msg.find(dir.string()), std::string::npos) << msg;
    EXPECT_TRUE(fs::is_empty(dir));
}

}  // namespace
}  // namespace shearlab
