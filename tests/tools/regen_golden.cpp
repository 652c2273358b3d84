// Writes golden regression references (tests/regression/golden_case.hpp,
// golden_cases.hpp) into a directory, one file per case, <case>.json. The
// only writer of data/golden/*.json; run it through scripts/regen_golden.sh.
//   regen_golden OUT_DIR [CASE...]   (no CASE: every case)
//   regen_golden --list              the case names
#include <cstdio>
#include <fstream>
#include <string>
#include <vector>

#include "tests/regression/golden_case.hpp"
#include "tests/regression/golden_cases.hpp"

namespace {

std::vector<std::string> all_cases() {
    std::vector<std::string> n = {"settle_small"};
    for (const shearlab::golden::Case& c : shearlab::golden::cases()) n.push_back(c.name);
    return n;
}

int write(const std::string& path, const nlohmann::json& doc) {
    std::ofstream out(path);
    out << doc.dump(1) << '\n';
    out.close();
    if (!out) {
        std::fprintf(stderr, "regen_golden: cannot write %s\n", path.c_str());
        return 1;
    }
    return 0;
}

}  // namespace

int main(int argc, char** argv) {
    if (argc == 2 && std::string(argv[1]) == "--list") {
        for (const std::string& n : all_cases()) std::printf("%s\n", n.c_str());
        return 0;
    }
    if (argc < 2 || argv[1][0] == '-') {
        std::fprintf(stderr, "usage: regen_golden OUT_DIR [CASE...] | regen_golden --list\n");
        return 2;
    }
    const std::string dir = argv[1];
    std::vector<std::string> names(argv + 2, argv + argc);
    if (names.empty()) names = all_cases();
    for (const std::string& n : names) {
        const std::string path = dir + "/" + n + ".json";
        if (n == "settle_small") {
            const nlohmann::json doc = shearlab::golden::golden_document();
            if (write(path, doc)) return 1;
            std::fprintf(stderr, "regen_golden: wrote %s (%zu contacts, %zu rebuilds)\n", path.c_str(),
                         doc.at("contacts_at_end").get<std::size_t>(), doc.at("rebuilds").get<std::size_t>());
            continue;
        }
        const shearlab::golden::Case* c = shearlab::golden::find_case(n);
        if (!c) {
            std::fprintf(stderr, "regen_golden: unknown case '%s' (regen_golden --list)\n", n.c_str());
            return 2;
        }
        const nlohmann::json doc = shearlab::golden::case_document(*c);
        if (write(path, doc)) return 1;
        std::fprintf(stderr, "regen_golden: wrote %s; exact %s; one ulp moved the tables by %s\n", path.c_str(),
                     doc.at("exact").dump().substr(0, 160).c_str(), doc.at("ulp_sensitivity").dump().c_str());
    }
    return 0;
}
