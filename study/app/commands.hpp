// Sub-commands of the `shearlab` executable. Each returns the process exit
// code: 0 success, 1 run-time failure or bad input, 2 usage error.
#pragma once

#include <string>
#include <vector>

namespace shearlab::app {

int dispatch(const std::vector<std::string>& args);
int cmd_bench(const std::vector<std::string>& args);   // cmd_bench.cpp
int cmd_run(const std::vector<std::string>& args);     // cmd_run.cpp: shearlab run SCENE.json --out DIR
int cmd_verify(const std::vector<std::string>& args);  // cmd_verify.cpp: verification suite
int cmd_shear(const std::vector<std::string>& args);   // cmd_shear.cpp: the direct shear test
int cmd_study(const std::vector<std::string>& args);   // cmd_study.cpp: sensitivity studies
int cmd_calibrate(const std::vector<std::string>& args);  // cmd_calibrate.cpp: calibration against measured curves
int cmd_explain(const std::vector<std::string>& args);    // cmd_explain.cpp: the closing loop (residual -> effect)

// The packing cache: $SHEARLAB_CACHE, else $XDG_CACHE_HOME/shearlab/packings,
// else ~/.cache/shearlab/packings (cmd_shear.cpp).
[[nodiscard]] std::string default_cache_dir();

}  // namespace shearlab::app
