// Running the figure scripts of scripts/ from a command (shearlab shear --plot).
//
// The script is looked for in $SHEARLAB_SCRIPTS, then next to the executable
// (EXE_DIR/../scripts: the build folder inside the source tree), then in the
// source tree the executable was built from. The interpreter is
// $SHEARLAB_PYTHON, else the first of /usr/bin/python3 (Debian's, which has
// python3-matplotlib and python3-numpy from scripts/deps.sh) and python3 on
// PATH that imports matplotlib and numpy: the python3 first on PATH (a pyenv
// shim, say) may lack them. The child runs with argv as given (no shell).
#pragma once

#include <string>
#include <vector>

namespace shearlab::app {

// The path of scripts/NAME; throws std::runtime_error naming the places tried.
[[nodiscard]] std::string find_script(const std::string& name);
// An interpreter with matplotlib and numpy; throws std::runtime_error naming
// those tried and the Debian packages that provide them.
[[nodiscard]] std::string find_plot_python();
// Runs argv[0] with argv (PATH lookup) and waits; its exit status, or -1 when
// it could not start or died on a signal. Its stdout goes to stderr when
// stdout_to_stderr (a command's stdout stays its own result lines); silent
// discards both.
int run_program(const std::vector<std::string>& argv, bool stdout_to_stderr = true, bool silent = false);

}  // namespace shearlab::app
