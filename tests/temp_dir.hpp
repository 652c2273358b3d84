// A scratch directory for one test: under the system temporary directory
// (TMPDIR), named after the tag, the process id and 64 random bits, so two test
// runs on one machine (two build trees, ctest -j) never share or delete each
// other's files; removed with everything in it when the object goes away.
#pragma once

#include <unistd.h>

#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <random>
#include <string>
#include <system_error>

namespace shearlab::test {

class TempDir {
public:
    explicit TempDir(const std::string& tag) {
        std::random_device rd;
        const std::uint64_t r = (static_cast<std::uint64_t>(rd()) << 32) ^ rd();
        char hex[17];
        std::snprintf(hex, sizeof hex, "%016llx", static_cast<unsigned long long>(r));
        path_ = std::filesystem::temp_directory_path() /
                ("shearlab_" + tag + "_" + std::to_string(static_cast<long>(::getpid())) + "_" + hex);
        std::filesystem::create_directories(path_);
    }
    TempDir(const TempDir&) = delete;
    TempDir& operator=(const TempDir&) = delete;
    ~TempDir() {
        std::error_code ec;
        std::filesystem::remove_all(path_, ec);
    }
    [[nodiscard]] const std::filesystem::path& path() const { return path_; }
    // A path inside the directory (not created).
    [[nodiscard]] std::filesystem::path operator/(const std::string& name) const { return path_ / name; }

private:
    std::filesystem::path path_;
};

}  // namespace shearlab::test
