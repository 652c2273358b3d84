#include "study/io/output_lock.hpp"

#include <fcntl.h>
#include <sys/file.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <stdexcept>
#include <string>
#include <system_error>

namespace shearlab {

namespace {

// Opens `path` and takes a flock of `how` (LOCK_EX or LOCK_SH); returns the
// descriptor, or -1 when the file system has no locks (after a warning).
// `who` names the other writer in the error ("another run").
int take(const std::string& dir, const std::string& path, int how, const std::string& who) {
    const int fd = ::open(path.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0644);
    if (fd < 0)
        throw std::runtime_error("cannot write into the output directory '" + dir + "' (" + path +
                                 "): " + std::strerror(errno));
    if (::flock(fd, how | LOCK_NB) == 0) return fd;
    const int err = errno;
    char buf[32] = {0};
    const ssize_t n = ::pread(fd, buf, sizeof buf - 1, 0);
    ::close(fd);
    if (err == ENOLCK || err == EOPNOTSUPP || err == ENOSYS) {
        std::fprintf(stderr, "warning: the file system of '%s' has no locks (%s): not guarding it against a second run\n",
                     dir.c_str(), std::strerror(err));
        return -1;
    }
    std::string holder = n > 0 ? std::string(buf, static_cast<std::size_t>(n)) : std::string();
    while (!holder.empty() && (holder.back() == '\n' || holder.back() == ' ')) holder.pop_back();
    if (err != EWOULDBLOCK) throw std::runtime_error("cannot lock the output directory '" + dir + "': " + std::strerror(err));
    std::string m = who;
    if (!holder.empty()) m += " (pid " + holder + ")";
    m += " is writing into the output directory '";
    m += dir;
    m += "'; wait for it to finish or choose another --out";
    throw std::runtime_error(m);
}

void write_pid(int fd) {
    if (fd < 0) return;
    const std::string pid = std::to_string(static_cast<long>(::getpid())) + "\n";
    if (::ftruncate(fd, 0) != 0 || ::pwrite(fd, pid.data(), pid.size(), 0) != static_cast<ssize_t>(pid.size())) {
        // a full disk: the lock holds all the same; the pid is only for messages
    }
}

}  // namespace

OutputLock::OutputLock(const std::string& dir, const std::string& role) {
    namespace fs = std::filesystem;
    std::error_code ec;
    fs::create_directories(dir, ec);
    if (ec || !fs::is_directory(dir))
        throw std::runtime_error("cannot create the output directory '" + dir + "'" + (ec ? ": " + ec.message() : ""));
    const std::string main = (fs::path(dir) / ".shearlab.lock").string();
    if (role.empty()) {
        fd_ = take(dir, main, LOCK_EX, "another run");
        write_pid(fd_);
        return;
    }
    // the role first: a second process in the same role is named as such
    role_fd_ = take(dir, (fs::path(dir) / (".shearlab." + role + ".lock")).string(), LOCK_EX,
                    "another process in the role '" + role + "'");
    try {
        fd_ = take(dir, main, LOCK_SH, "a run that is not a share of this batch");
    } catch (...) {
        if (role_fd_ >= 0) ::close(role_fd_);
        throw;
    }
    write_pid(role_fd_);
    write_pid(fd_);  // for the message a sole writer gets (one of the holders)
}

OutputLock::~OutputLock() {
    if (role_fd_ >= 0) ::close(role_fd_);  // releases the locks
    if (fd_ >= 0) ::close(fd_);
}

}  // namespace shearlab
