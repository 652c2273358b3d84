// FFTW helpers shared by the curve metrics and the residual analysis: one
// lock for the planner (plan creation and destruction are not thread-safe,
// fftw_execute on a plan is, and several shear cases or loops may be analysed
// at once), and a deleter for FFTW's aligned buffers.
#pragma once

#include <mutex>

#include <fftw3.h>

namespace shearlab {

[[nodiscard]] std::mutex& fftw_planner_mutex();

struct FftwFree {
    void operator()(void* p) const { fftw_free(p); }
};

}  // namespace shearlab
