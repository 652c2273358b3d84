#include "core/exec/team.hpp"

#include <omp.h>

#include <stdexcept>

namespace shearlab {

int thread_count() { return omp_get_max_threads(); }

void set_thread_count(int n) {
    if (n < 1) throw std::invalid_argument("thread count must be >= 1");
    omp_set_num_threads(n);
}

namespace {
thread_local int t_serial_scopes = 0;
}
SerialScope::SerialScope() : saved_(t_serial_scopes) { ++t_serial_scopes; }
SerialScope::~SerialScope() { t_serial_scopes = saved_; }

int team_size() { return t_serial_scopes > 0 ? 1 : omp_get_num_threads(); }
int team_index() { return t_serial_scopes > 0 ? 0 : omp_get_thread_num(); }
double thread_clock() { return omp_get_wtime(); }

}  // namespace shearlab
