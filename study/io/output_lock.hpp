// One writer per output directory: a run holds an exclusive flock(2) on
// DIR/.shearlab.lock for as long as it writes there, so a second run started
// into the same directory stops at once with a clear error, before it writes
// anything, instead of interleaving its files with the first run's. The lock
// dies with the process (a killed run leaves nothing to clean up); the lock
// file itself stays, empty but for the holder's pid.
#pragma once

#include <string>

namespace shearlab {

class OutputLock {
public:
    // Creates `dir` if needed and takes the lock; throws std::runtime_error
    // naming the directory (and the holder's pid when known) if another run
    // holds it, or the reason if the directory cannot be created or written.
    explicit OutputLock(const std::string& dir);
    OutputLock(const OutputLock&) = delete;
    OutputLock& operator=(const OutputLock&) = delete;
    ~OutputLock();

private:
    int fd_ = -1;
};

}  // namespace shearlab
