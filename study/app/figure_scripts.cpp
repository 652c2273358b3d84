#include "study/app/figure_scripts.hpp"

#include <cerrno>
#include <cstdlib>
#include <filesystem>
#include <stdexcept>
#include <system_error>

#include <fcntl.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

extern char** environ;

namespace shearlab::app {

namespace fs = std::filesystem;

std::string find_script(const std::string& name) {
    std::vector<fs::path> dirs;
    if (const char* s = std::getenv("SHEARLAB_SCRIPTS"); s && *s) dirs.emplace_back(s);
    std::error_code ec;
    const fs::path exe = fs::read_symlink("/proc/self/exe", ec);
    if (!ec) dirs.push_back(exe.parent_path().parent_path() / "scripts");
    dirs.push_back(fs::path(SHEARLAB_SOURCE_DIR) / "scripts");
    std::string tried;
    for (const fs::path& d : dirs) {
        const fs::path p = d / name;
        if (fs::is_regular_file(p, ec)) return p.string();
        tried += (tried.empty() ? "" : ", ") + p.string();
    }
    throw std::runtime_error("cannot find scripts/" + name + " (tried " + tried +
                             "; set SHEARLAB_SCRIPTS to the scripts folder of the source tree)");
}

int run_program(const std::vector<std::string>& argv, bool stdout_to_stderr, bool silent) {
    std::vector<char*> args;
    args.reserve(argv.size() + 1);
    for (const std::string& a : argv) args.push_back(const_cast<char*>(a.c_str()));
    args.push_back(nullptr);
    posix_spawn_file_actions_t fa;
    posix_spawn_file_actions_init(&fa);
    if (silent) {
        posix_spawn_file_actions_addopen(&fa, 1, "/dev/null", O_WRONLY, 0);
        posix_spawn_file_actions_addopen(&fa, 2, "/dev/null", O_WRONLY, 0);
    } else if (stdout_to_stderr) {
        posix_spawn_file_actions_adddup2(&fa, 2, 1);
    }
    pid_t pid = 0;
    const int rc = posix_spawnp(&pid, args[0], &fa, nullptr, args.data(), environ);
    posix_spawn_file_actions_destroy(&fa);
    if (rc != 0) return -1;
    int status = 0;
    while (::waitpid(pid, &status, 0) < 0)
        if (errno != EINTR) return -1;
    return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

std::string find_plot_python() {
    std::vector<std::string> candidates;
    if (const char* s = std::getenv("SHEARLAB_PYTHON"); s && *s) candidates.emplace_back(s);
    else candidates = {"/usr/bin/python3", "python3"};
    std::string tried;
    for (const std::string& py : candidates) {
        if (run_program({py, "-c", "import matplotlib, numpy"}, true, true) == 0) return py;
        tried += (tried.empty() ? "" : ", ") + py;
    }
    throw std::runtime_error("no Python 3 that imports matplotlib and numpy (tried " + tried +
                             "; Debian: apt-get install python3-matplotlib python3-numpy, as scripts/deps.sh does, "
                             "or set SHEARLAB_PYTHON)");
}

}  // namespace shearlab::app
