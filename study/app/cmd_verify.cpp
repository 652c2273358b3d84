#include <iostream>

#include "study/app/commands.hpp"

namespace shearlab::app {

int cmd_verify(const std::vector<std::string>&) {
    std::cerr << "shearlab verify: not implemented yet\n";
    return 1;
}

}  // namespace shearlab::app
