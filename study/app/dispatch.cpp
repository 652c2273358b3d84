#include <iostream>

#include "study/app/commands.hpp"

namespace shearlab::app {

namespace {
void usage(std::ostream& os) {
    os << "usage: shearlab <command> [options]\n"
          "commands:\n"
          "  shear CASE.json --out DIR [--set KEY=VALUE]... [--threads T] [--quiet] [--cache DIR|--no-cache] [--vtk]\n"
          "                                                    the direct shear test\n"
          "  study STUDY.json --out DIR [--jobs N] [--threads T] [--shard K/N] [--cache DIR|--no-cache] [--quiet]\n"
          "                                                    a sensitivity study (batch of shear tests)\n"
          "  study collect DIR [SHARD_DIR...]                  merge shards, write the study tables\n"
          "  calibrate CALIBRATION.json --out DIR [--jobs N] [--threads T] [--shard K/N] [--cache DIR|--no-cache] [--quiet]\n"
          "                                                    fit case parameters to measured curves\n"
          "  explain LOOP.json --out DIR [--from CALIBRATION_DIR] [--jobs N] [--threads T] [--cache DIR|--no-cache]\n"
          "          [--quiet]                                  residual -> the effect the model lacks, error before/after\n"
          "  run SCENE.json --out DIR [--threads T] [--quiet]   run a scene file\n"
          "  verify [--quiet] [--csv FILE] [--case NAME] [--threads T]\n"
          "                                                    verification suite: computed vs analytic\n"
          "  bench --case small|20k|100k --packing FILE [--steps N] [--threads T] [--parallel-threshold N] [--json]\n"
          "  --version\n";
}
}  // namespace

int dispatch(const std::vector<std::string>& args) {
    if (args.empty() || args[0] == "-h" || args[0] == "--help") {
        usage(args.empty() ? std::cerr : std::cout);
        return args.empty() ? 2 : 0;
    }
    const std::string cmd = args[0];
    const std::vector<std::string> rest(args.begin() + 1, args.end());
    if (cmd == "--version") {
        std::cout << "shearlab " << SHEARLAB_VERSION << "\n";
        return 0;
    }
    if (cmd == "bench") return cmd_bench(rest);
    if (cmd == "run") return cmd_run(rest);
    if (cmd == "shear") return cmd_shear(rest);
    if (cmd == "verify") return cmd_verify(rest);
    if (cmd == "study") return cmd_study(rest);
    if (cmd == "calibrate") return cmd_calibrate(rest);
    if (cmd == "explain") return cmd_explain(rest);
    std::cerr << "shearlab: unknown command '" << cmd << "'\n";
    usage(std::cerr);
    return 2;
}

}  // namespace shearlab::app
