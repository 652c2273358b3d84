// The batch commands (study, calibrate, explain) against a busy, read-only or
// full output directory, through the shearlab binary on a study of three
// small cases (3-3.5 mm spheres in a 30 mm box, 0.5 mm of shear; about 0.2 s
// a case):
//   - a second writer into a directory another holds stops at once (exit 1,
//     "another run"), and the files there are untouched; the shares of one
//     batch (--shard K/N) run side by side, two copies of one share do not;
//     a lock whose holder was killed is gone, and the study resumes;
//   - a read-only output directory (a tmpfs remounted read-only, so that
//     root meets it too): exit 1 naming the file system's error, the
//     finished cases untouched, and the resume after it is made writable
//     again runs only the missing cases;
//   - a full disk (a tmpfs of 20 kB, or where mounting is not allowed a file
//     size limit, RLIMIT_FSIZE, of 4 kB): exit 1 with "disk full", no case
//     record truncated, and the resume after the space is given back runs
//     only the missing cases, with the curves of an undisturbed run.
#include <gtest/gtest.h>

#include <signal.h>
#include <sys/mount.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include <nlohmann/json.hpp>

#include "study/io/output_lock.hpp"
#include "tests/temp_dir.hpp"

namespace shearlab {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

const std::string k_data = SHEARLAB_DATA_DIR;

std::string slurp(const fs::path& p) {
    std::ifstream in(p, std::ios::binary);
    std::stringstream ss;
    ss << in.rdbuf();
    return ss.str();
}

// Three cases of the tiny study's sample, smaller still.
fs::path write_study(const fs::path& dir) {
    std::ifstream in(k_data + "/studies/tiny.json");
    json s = json::parse(in);
    s["base_case"] = k_data + "/cases/calibrated.json";
    s["set"]["sample.radius"] = {{"distribution", "uniform"}, {"min", 3e-3}, {"max", 3.5e-3}};
    s["set"]["sample.height"] = 0.014;
    s["set"]["box.width"] = 0.03;
    s["set"]["box.ring_height"] = 0.006;
    s["set"]["box.upper_ring_height"] = 0.015;
    s["set"]["protocol.max_displacement"] = 0.0005;
    s["set"]["protocol.reequilibrate_time"] = 0.002;
    s["parameters"] = json::array({json{{"name", "shear_modulus"}, {"path", "material.shear_modulus"},
                                        {"values", {1e7, 2e7, 3e7}}}});
    s["metrics"] = {{"force_at", {0.0004}}, {"residual_window", 2e-4}};
    const fs::path p = dir / "mini_study.json";
    std::ofstream(p) << s.dump(2);
    return p;
}

struct Cli {
    int rc = -1;
    std::string out, err;
};

// Runs `shearlab ARGS` (a shell fragment); `prefix` goes before it in the
// same shell (ulimit, trap).
Cli shearlab(const fs::path& tmp, const std::string& args, const std::string& prefix = "") {
    const std::string o = (tmp / "cli.out").string(), e = (tmp / "cli.err").string();
    const std::string cmd = "(" + prefix + " exec " + std::string(SHEARLAB_BINARY) + " " + args + " --no-cache " +
                            "--jobs 1 --threads 1 --quiet >" + o + " 2>" + e + ")";
    const int st = std::system(cmd.c_str());
    Cli c;
    c.rc = WIFEXITED(st) ? WEXITSTATUS(st) : -1;
    c.out = slurp(o);
    c.err = slurp(e);
    return c;
}

// Every file under `dir` (relative path -> bytes and modification time).
struct Snapshot {
    std::map<std::string, std::string> bytes;
    std::map<std::string, fs::file_time_type> mtime;
};
Snapshot snapshot(const fs::path& dir, const std::string& under = "") {
    Snapshot s;
    const fs::path root = under.empty() ? dir : dir / under;
    if (!fs::exists(root)) return s;
    for (const auto& f : fs::recursive_directory_iterator(root))
        if (f.is_regular_file() && f.path().filename().string().rfind(".shearlab.", 0) != 0) {  // not the locks
            const std::string rel = fs::relative(f.path(), dir).string();
            s.bytes[rel] = slurp(f.path());
            s.mtime[rel] = f.last_write_time();
        }
    return s;
}

bool has_tmp_files(const fs::path& dir) {
    for (const auto& f : fs::recursive_directory_iterator(dir))
        if (f.path().filename().string().find(".tmp.") != std::string::npos) return true;
    return false;
}

// A tmpfs mounted on `dir` for the life of the object (ok() false where
// mounting is not allowed).
class Tmpfs {
public:
    Tmpfs(const fs::path& dir, const std::string& size) : dir_(dir) {
        fs::create_directories(dir);
        ok_ = ::mount("tmpfs", dir.c_str(), "tmpfs", 0, ("size=" + size).c_str()) == 0;
    }
    Tmpfs(const Tmpfs&) = delete;
    Tmpfs& operator=(const Tmpfs&) = delete;
    ~Tmpfs() {
        if (ok_) ::umount2(dir_.c_str(), MNT_DETACH);
    }
    [[nodiscard]] bool ok() const { return ok_; }
    bool remount(const std::string& size, bool read_only) {
        unsigned long flags = MS_REMOUNT;
        if (read_only) flags |= MS_RDONLY;
        return ::mount("tmpfs", dir_.c_str(), "tmpfs", flags, ("size=" + size).c_str()) == 0;
    }

private:
    fs::path dir_;
    bool ok_ = false;
};

// A synthetic measured curve (CSV, mm and N) for the calibration and loop files.
std::string csv_curve() {
    std::ostringstream os;
    os << "horizontal_displacement_mm,shear_force_N\n";
    for (int i = 0; i < 40; ++i) os << 0.05 * i << "," << 100.0 * (1.0 - std::exp(-0.2 * i)) << "\n";
    return os.str();
}

// The calibration and loop files of data/calibrations on that curve.
void write_calibration_and_loop(const fs::path& dir) {
    std::ofstream(dir / "t1.csv") << csv_curve();
    const json tests = json::array({json{{"name", "t1"}, {"file", "t1.csv"}, {"format", "csv"}, {"normal_load", 180.0}}});
    std::ifstream c(k_data + "/calibrations/enschede_loose.json");
    json cal = json::parse(c);
    cal["base_case"] = k_data + "/cases/enschede_sand.json";
    cal["tests"] = tests;
    std::ofstream(dir / "cal.json") << cal.dump(2);
    std::ifstream l(k_data + "/calibrations/enschede_loose_loop.json");
    json loop = json::parse(l);
    loop["base_case"] = cal["base_case"];
    loop["tests"] = tests;
    std::ofstream(dir / "loop.json") << loop.dump(2);
}

TEST(StudyFaults, LocksOfSoleWritersSharesAndDrivers) {
    const test::TempDir tmp("study_faults_roles");
    const std::string d = (tmp.path() / "out").string();
    auto refused = [&](const std::string& role) {
        try {
            const OutputLock l(d, role);
        } catch (const std::runtime_error& e) {
            return std::string(e.what());
        }
        return std::string();
    };
    {
        const OutputLock sole(d);
        EXPECT_NE(refused("").find("another run"), std::string::npos);
        EXPECT_NE(refused("share-1-of-2").find("is writing into the output directory '" + d + "'"), std::string::npos);
        EXPECT_NE(refused("driver"), "");
    }
    {
        const OutputLock a(d, "share-1-of-2");
        const OutputLock driver(d, "driver");
        EXPECT_EQ(refused("share-2-of-2"), "");  // the other share: side by side
        EXPECT_NE(refused("share-1-of-2").find("another process in the role 'share-1-of-2'"), std::string::npos);
        EXPECT_NE(refused("driver"), "");
        EXPECT_NE(refused("").find("another run (pid " + std::to_string(::getpid()) + ")"), std::string::npos);
    }
    EXPECT_EQ(refused(""), "");  // all released
}

TEST(StudyFaults, ABusyOutputDirectoryIsRefusedByStudyCalibrateAndExplain) {
    const test::TempDir tmp("study_faults_lock");
    const fs::path study = write_study(tmp.path());
    write_calibration_and_loop(tmp.path());
    const fs::path out = tmp.path() / "out";
    ASSERT_EQ(shearlab(tmp.path(), "study " + study.string() + " --out " + out.string()).rc, 0);
    const Snapshot done = snapshot(out);
    ASSERT_EQ(done.bytes.count("cases/shear_modulus=2e7_s1.json"), 1u);
    {
        const OutputLock holder(out.string());
        for (const std::string& cmd : std::vector<std::string>{"study " + study.string(), "study", "study " + study.string() + " --shard 2/2",
              "calibrate " + (tmp.path() / "cal.json").string(), "explain " + (tmp.path() / "loop.json").string()}) {
            const Cli c = shearlab(tmp.path(), cmd + " --out " + out.string());
            EXPECT_EQ(c.rc, 1) << cmd << "\n" << c.err;
            EXPECT_NE(c.err.find("is writing into the output directory '" + out.string() + "'"), std::string::npos)
                << cmd << "\n" << c.err;
        }
    }
    EXPECT_EQ(snapshot(out).bytes, done.bytes);
    EXPECT_EQ(snapshot(out).mtime, done.mtime);
    {
        // a share of a batch: the other share runs beside it, the same share not
        const OutputLock share(out.string(), "share-1-of-2");
        const Cli other = shearlab(tmp.path(), "study --shard 2/2 --out " + out.string());
        EXPECT_EQ(other.rc, 0) << other.err;
        const Cli same = shearlab(tmp.path(), "study --shard 1/2 --out " + out.string());
        EXPECT_EQ(same.rc, 1);
        EXPECT_NE(same.err.find("another process in the role 'share-1-of-2'"), std::string::npos) << same.err;
        const Cli sole = shearlab(tmp.path(), "study --out " + out.string());
        EXPECT_EQ(sole.rc, 1);
    }
    for (const auto& [f, t] : snapshot(out, "cases").mtime) EXPECT_EQ(t, done.mtime.at(f)) << f;
}

// The holder of the lock is killed (SIGKILL): its lock is gone with it, and
// the study it held resumes (the two finished cases kept, the third run).
TEST(StudyFaults, AStaleLockDoesNotStopTheResume) {
    const test::TempDir tmp("study_faults_stale");
    const fs::path study = write_study(tmp.path());
    const fs::path out = tmp.path() / "out";
    ASSERT_EQ(shearlab(tmp.path(), "study " + study.string() + " --shard 1/2 --out " + out.string()).rc, 0);
    const Snapshot before = snapshot(out, "cases");
    ASSERT_EQ(before.bytes.size(), 2u);
    int ready[2];
    ASSERT_EQ(::pipe(ready), 0);
    const pid_t pid = ::fork();
    if (pid == 0) {
        const OutputLock held(out.string());
        const char x = 1;
        if (::write(ready[1], &x, 1) != 1) ::_exit(2);
        for (;;) ::pause();
    }
    char x = 0;
    ASSERT_EQ(::read(ready[0], &x, 1), 1);
    ::close(ready[0]);
    ::close(ready[1]);
    EXPECT_EQ(shearlab(tmp.path(), "study --out " + out.string()).rc, 1);  // held
    ::kill(pid, SIGKILL);
    int st = 0;
    ::waitpid(pid, &st, 0);
    EXPECT_NE(slurp(out / ".shearlab.lock"), "");  // the file (with the dead pid) stays
    const Cli c = shearlab(tmp.path(), "study --out " + out.string());
    EXPECT_EQ(c.rc, 0) << c.err;
    EXPECT_NE(c.out.find("(2 earlier, 1 now, 0 failed)"), std::string::npos) << c.out;
    const Snapshot after = snapshot(out, "cases");
    for (const auto& [f, t] : before.mtime) EXPECT_EQ(after.mtime.at(f), t) << f;
    EXPECT_EQ(after.bytes.size(), 3u);
}

TEST(StudyFaults, AReadOnlyOutputDirectoryStopsTheStudyAndTheResumeRunsOnlyTheRest) {
    const test::TempDir tmp("study_faults_ro");
    const fs::path study = write_study(tmp.path());
    Tmpfs mnt(tmp.path() / "mnt", "1m");
    if (!mnt.ok()) GTEST_SKIP() << "cannot mount a tmpfs here (not root, or no CAP_SYS_ADMIN)";
    const fs::path out = tmp.path() / "mnt" / "out";
    ASSERT_EQ(shearlab(tmp.path(), "study " + study.string() + " --shard 1/2 --out " + out.string()).rc, 0);
    const Snapshot before = snapshot(out, "cases");
    ASSERT_EQ(before.bytes.size(), 2u);
    ASSERT_TRUE(mnt.remount("1m", true));
    const Cli ro = shearlab(tmp.path(), "study --out " + out.string());
    EXPECT_EQ(ro.rc, 1);
    EXPECT_NE(ro.err.find("Read-only file system"), std::string::npos) << ro.err;
    EXPECT_NE(ro.err.find(out.string()), std::string::npos) << ro.err;
    ASSERT_TRUE(mnt.remount("1m", false));
    EXPECT_EQ(snapshot(out, "cases").bytes, before.bytes);
    const Cli c = shearlab(tmp.path(), "study --out " + out.string());
    EXPECT_EQ(c.rc, 0) << c.err;
    EXPECT_NE(c.out.find("(2 earlier, 1 now, 0 failed)"), std::string::npos) << c.out;
    const Snapshot after = snapshot(out, "cases");
    for (const auto& [f, t] : before.mtime) EXPECT_EQ(after.mtime.at(f), t) << f;
}

TEST(StudyFaults, AFullDiskStopsTheStudyAndTheResumeRunsOnlyTheRest) {
    const test::TempDir tmp("study_faults_full");
    const fs::path study = write_study(tmp.path());
    ASSERT_EQ(shearlab(tmp.path(), "study " + study.string() + " --out " + (tmp.path() / "ref").string()).rc, 0);
    const Snapshot ref = snapshot(tmp.path() / "ref", "curves");
    ASSERT_EQ(ref.bytes.size(), 3u);
    Tmpfs mnt(tmp.path() / "mnt", "20k");
    // without a tmpfs: every file limited to 4 kB, 8 of /bin/sh's 512-byte
    // blocks (a case record is ~6 kB)
    const std::string limit = mnt.ok() ? "" : "trap '' XFSZ; ulimit -f 8;";
    const fs::path out = mnt.ok() ? tmp.path() / "mnt" / "out" : tmp.path() / "out";
    const Cli full = shearlab(tmp.path(), "study " + study.string() + " --out " + out.string(), limit);
    EXPECT_EQ(full.rc, 1);
    EXPECT_NE(full.err.find("disk full"), std::string::npos) << full.err;
    EXPECT_FALSE(has_tmp_files(out));
    const Snapshot before = snapshot(out, "cases");
    // the records there are whole, their curves those of the undisturbed run
    for (const auto& [f, text] : before.bytes) {
        EXPECT_TRUE(json::accept(text)) << f;
        const std::string curve = "curves/" + fs::path(f).stem().string() + ".csv";
        EXPECT_EQ(slurp(out / curve), ref.bytes.at(curve)) << curve;
    }
    if (mnt.ok()) {
        EXPECT_GE(before.bytes.size(), 1u);  // the disk filled in the middle of the study
    }
    EXPECT_LT(before.bytes.size(), 3u);
    if (mnt.ok()) {
        ASSERT_TRUE(mnt.remount("1m", false));
    }
    const Cli c = shearlab(tmp.path(), "study --out " + out.string());
    EXPECT_EQ(c.rc, 0) << c.err;
    const std::size_t k = before.bytes.size();
    EXPECT_NE(c.out.find("(" + std::to_string(k) + " earlier, " + std::to_string(3 - k) + " now, 0 failed)"),
              std::string::npos)
        << c.out;
    const Snapshot after = snapshot(out, "cases");
    for (const auto& [f, t] : before.mtime) EXPECT_EQ(after.mtime.at(f), t) << f;
    EXPECT_EQ(snapshot(out, "curves").bytes, ref.bytes);
    EXPECT_TRUE(fs::exists(out / "results.csv"));
}

}  // namespace
}  // namespace shearlab
