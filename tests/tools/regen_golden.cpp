// Writes the golden regression reference (tests/regression/golden_case.hpp)
// to the file named on the command line. The only writer of
// data/golden/settle_small.json; run it through scripts/regen_golden.sh.
#include <cstdio>
#include <fstream>

#include "tests/regression/golden_case.hpp"

int main(int argc, char** argv) {
    if (argc != 2) {
        std::fprintf(stderr, "usage: regen_golden OUT.json\n");
        return 2;
    }
    const nlohmann::json doc = shearlab::golden::golden_document();
    std::ofstream out(argv[1]);
    out << doc.dump(1) << '\n';
    out.close();
    if (!out) {
        std::fprintf(stderr, "regen_golden: cannot write %s\n", argv[1]);
        return 1;
    }
    std::fprintf(stderr, "regen_golden: wrote %s (%zu contacts, %zu rebuilds)\n", argv[1],
                 doc.at("contacts_at_end").get<std::size_t>(), doc.at("rebuilds").get<std::size_t>());
    return 0;
}
