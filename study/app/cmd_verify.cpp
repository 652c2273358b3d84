// shearlab verify [--quiet] [--csv FILE] [--case NAME] [--threads T]
// Runs the verification cases (study/verify/verify.hpp) and prints, for every check,
// the computed and analytic values with the error and the tolerance. Exit code
// 0 when every row passes, 1 when any fails (or on a run-time error), 2 on a
// usage error.
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <stdexcept>

#include "core/exec/parallel.hpp"
#include "study/app/args.hpp"
#include "study/app/commands.hpp"
#include "study/verify/verify.hpp"

namespace shearlab::app {

namespace {

void print_row(const VerifyRow& r, int w_case, int w_qty) {
    std::printf("%-*s  %-*s %14.6g %14.6g %-6s %9.4f %8.3g  %s\n", w_case, r.case_name.c_str(), w_qty,
                r.quantity.c_str(), r.computed, r.analytic, r.unit.c_str(), 100.0 * r.rel_error, 100.0 * r.tolerance,
                r.pass() ? "PASS" : "FAIL");
}

// CSV field: quoted, with embedded quotes doubled.
std::string csv_field(const std::string& s) {
    std::string out = "\"";
    for (char c : s) out += c == '"' ? std::string("\"\"") : std::string(1, c);
    return out + "\"";
}

}  // namespace

const char* const k_verify_usage = "usage: shearlab verify [--quiet] [--csv FILE] [--case NAME] [--threads T]\n";

int cmd_verify(const std::vector<std::string>& args) {
    if (wants_help(args)) {
        std::cout << k_verify_usage;
        return 0;
    }
    bool quiet = false;
    std::string csv_path;
    std::string only;
    int threads = 1;  // the cases have 1-6 particles: threads only add overhead
    try {
        ArgReader r(args);
        while (r.next()) {
            if (r.is("--quiet")) quiet = true;
            else if (r.is("--csv")) csv_path = r.value();
            else if (r.is("--case")) only = r.value();
            else if (r.is("--threads")) threads = static_cast<int>(r.integer(1, 4096));
            else r.reject();
        }
    } catch (const std::invalid_argument& e) {
        std::cerr << "shearlab verify: " << e.what() << "\n" << k_verify_usage;
        return 2;
    }
    bool known = only.empty();
    for (const VerifyCase& c : verification_cases()) known = known || c.name == only;
    if (!known) {
        std::cerr << "shearlab verify: unknown case '" << only << "'; cases are:";
        for (const VerifyCase& c : verification_cases()) std::cerr << ' ' << c.name;
        std::cerr << '\n';
        return 2;
    }
    std::ofstream csv;
    if (!csv_path.empty()) {
        csv.open(csv_path);
        if (!csv) {
            std::cerr << "shearlab verify: " << csv_path << ": cannot open for writing\n";
            return 1;
        }
        csv << "case,quantity,computed,analytic,unit,error_percent,tolerance_percent,result\n";
        csv.precision(10);
    }
    try {
        set_thread_count(threads);
        int n_rows = 0, n_fail = 0;
        const auto t0 = std::chrono::steady_clock::now();
        std::vector<VerifyRow> rows;
        for (const VerifyCase& c : verification_cases()) {
            if (!only.empty() && c.name != only) continue;
            for (VerifyRow& r : c.run()) rows.push_back(std::move(r));
        }
        int w_case = 4, w_qty = 8;
        for (const VerifyRow& r : rows) {
            w_case = std::max(w_case, static_cast<int>(r.case_name.size()));
            w_qty = std::max(w_qty, static_cast<int>(r.quantity.size()));
        }
        if (!quiet && !rows.empty())
            std::printf("%-*s  %-*s %14s %14s %-6s %9s %8s  %s\n", w_case, "case", w_qty, "quantity", "computed",
                        "analytic", "unit", "error_%", "tol_%", "result");
        for (const VerifyRow& r : rows) {
            ++n_rows;
            if (!r.pass()) ++n_fail;
            if (!quiet || !r.pass()) print_row(r, w_case, w_qty);
            if (csv.is_open())
                csv << csv_field(r.case_name) << ',' << csv_field(r.quantity) << ',' << r.computed << ','
                    << r.analytic << ',' << csv_field(r.unit) << ',' << 100.0 * r.rel_error << ','
                    << 100.0 * r.tolerance << ',' << (r.pass() ? "PASS" : "FAIL") << '\n';
        }
        const double secs = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
        std::printf("verification: %d checks, %d failed, %.1f s%s\n", n_rows, n_fail, secs,
                    csv_path.empty() ? "" : (", table written to " + csv_path).c_str());
        return n_fail == 0 ? 0 : 1;
    } catch (const std::exception& e) {
        std::cerr << "shearlab verify: " << e.what() << "\n";
        return 1;
    }
}

}  // namespace shearlab::app
