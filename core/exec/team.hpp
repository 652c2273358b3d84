// Teams of threads: the thread count, a region run by a team, and the
// calling thread's place in it. This and the other core/exec headers are the
// only code that opens an OpenMP region or sets the thread count
// (scripts/check_layout.py fails on any other).
#pragma once

namespace shearlab {

int thread_count();            // threads the parallel loops will use
void set_thread_count(int n);  // n >= 1
int team_size();               // threads in the current parallel region (1 outside, or in team_region(true, ...))
int team_index();              // the calling thread's index in it
double thread_clock();         // wall-clock seconds (omp_get_wtime), for load balancing

// While alive, team_size() is 1 and team_index() 0 on this thread, as in a
// team of one (team_region's serial path, also when called from inside
// another parallel region).
class SerialScope {
public:
    SerialScope();
    ~SerialScope();
    SerialScope(const SerialScope&) = delete;
    SerialScope& operator=(const SerialScope&) = delete;

private:
    int saved_;
};

// body() run by every thread of a team of `threads` (0: the default count),
// or by the calling thread alone, as a team of one, when `serial`. An OpenMP
// region with if(false) still builds a team of one, which costs ~1.5 us a
// region on the 2-vCPU machines here (measured: 1.45-1.53 us, against 3.4 us
// for a two-thread region) -- ~5 % of a step of a 1,000-particle bed on one
// thread, which runs three or more such regions a step.
template <class Body>
void team_region(bool serial, int threads, Body&& body) {
    if (serial) {
        const SerialScope one;
        body();
        return;
    }
    if (threads > 0) {
#pragma omp parallel num_threads(threads)
        body();
    } else {
#pragma omp parallel
        body();
    }
}

// body() run by a team of exactly `threads` (>= 1) threads, for work split
// beforehand into that many parts. Returns false, without running body, if
// the runtime gave a team of another size (OMP_DYNAMIC).
template <class Body>
[[nodiscard]] bool exact_team_region(int threads, Body&& body) {
    bool wrong = false;
#pragma omp parallel num_threads(threads)
    {
        if (team_size() != threads) {
            if (team_index() == 0) wrong = true;
        } else {
            body();
        }
    }
    return !wrong;
}

}  // namespace shearlab
