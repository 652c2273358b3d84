// One writer per output directory: a run holds a flock(2) on
// DIR/.shearlab.lock for as long as it writes there, so a second run started
// into the same directory stops at once with a clear error, before it writes
// anything, instead of interleaving its files with the first run's. The lock
// dies with the process (a killed run leaves nothing to clean up: the next
// run resumes); the lock file itself stays, empty but for the holder's pid.
//
// Cooperating writers (the shares of `--shard K/N`, the driver of `--slurm N`
// and its array tasks) share a directory on purpose: each takes the main lock
// shared and an exclusive lock of its role, DIR/.shearlab.<role>.lock
// ("share-K-of-N", "driver"). So a sole writer and a cooperating one exclude
// each other, two processes in the same role exclude each other, and
// different shares of one batch (and a driver with its tasks) run side by
// side. A file system without locks (an NFS mount without a lock daemon:
// ENOLCK, EOPNOTSUPP) does not stop the run: the lock is skipped with a
// warning on stderr, as docs/cluster.md says.
#pragma once

#include <string>

namespace shearlab {

class OutputLock {
public:
    // Creates `dir` if needed and takes the lock; throws std::runtime_error
    // naming the directory (and the holder's pid when known) if another run
    // holds it, or the reason if the directory cannot be created or written.
    // `role` empty: the sole writer; otherwise one of several cooperating
    // writers in that role (see above).
    explicit OutputLock(const std::string& dir, const std::string& role = "");
    OutputLock(const OutputLock&) = delete;
    OutputLock& operator=(const OutputLock&) = delete;
    ~OutputLock();

private:
    int fd_ = -1;       // DIR/.shearlab.lock
    int role_fd_ = -1;  // DIR/.shearlab.<role>.lock
};

}  // namespace shearlab
