#include <iostream>

#include "study/app/commands.hpp"

namespace shearlab::app {

int cmd_run(const std::vector<std::string>&) {
    std::cerr << "shearlab run: not implemented yet\n";
    return 1;
}

}  // namespace shearlab::app
