#include <cstdlib>
#include <iostream>
#include <string>
#include <vector>

#include "study/app/commands.hpp"

int main(int argc, char** argv) {
    std::vector<std::string> args(argv + 1, argv + argc);
    return shearlab::app::dispatch(args);
}
