// Runs a study (study/io/study_definition.hpp) as a batch and turns the finished cases
// into tables and fits.
//
// Output directory:
//   study.json          the resolved study (base case embedded) and its cases
//   cases/<id>.json     one per finished case: status ok|failed, the error,
//                       parameters, seed, metrics, the run's summary
//   curves/<id>.csv     the raw curve plus the smoothed shear force
//   results.csv         one row per case: parameters, seed, metrics
//   sensitivity.csv     per parameter and metric: change over the range vs the
//                       seed-to-seed scatter, ANOVA p-value, verdict
//   fits.json           polynomial fits (coefficients, standard errors, R^2)
//                       and the Mohr-Coulomb fit when the study asks for it
//
// Robustness: cases/<id>.json is written atomically after its curve, so a case
// is either finished or absent; a rerun (or `collect`) skips every case whose
// result is present and was made from the same case input, and retries
// failed ones. A failed case never stops the others. SIGINT/SIGTERM stop the
// dispatch of new cases; the running ones finish and are kept.
//
// Parallelism: `jobs` cases run side by side, each with `threads` OpenMP
// threads. Distinct packings are settled first (once each, in parallel), so
// the cases that share a packing never settle it twice.
#pragma once

#include <cstddef>
#include <functional>
#include <string>
#include <vector>

#include "study/io/study_definition.hpp"

namespace shearlab {

struct StudyRunOptions {
    std::string out_dir;
    std::string cache_dir;   // packing cache; empty: every case settles its own packing
    int jobs = 1;            // cases side by side
    int threads = 1;         // OpenMP threads inside a case
    int shard = 0;           // this share, 0-based ...
    int shards = 1;          // ... of this many: the cases i with i % shards == shard
    bool quiet = false;
    double progress_interval_s = 10.0;
    // Called once per finished case (ok or failed), after its result is
    // written, with its id; from the worker thread, one call at a time.
    std::function<void(const std::string& case_id)> on_case_finished;
};

struct StudyRunReport {
    std::size_t total = 0;        // cases in the study
    std::size_t selected = 0;     // in this shard
    std::size_t already_done = 0; // found finished in the output directory
    std::size_t other_build = 0;  // of those, made by another build (same shear revision)
    std::size_t ran = 0;          // finished by this run (ok or failed)
    std::size_t failed = 0;       // of the selected, failed
    bool interrupted = false;
    bool aggregated = false;      // the tables were written (every case had a result)
};

struct CollectReport {
    std::size_t ok = 0, failed = 0, missing = 0;
    std::size_t other_revision = 0;  // of the ok, made by another shear revision (tabulated as they are)
    std::vector<std::string> missing_ids;
};

[[nodiscard]] StudyRunReport run_study(const Study& s, const StudyRunOptions& o);

// Reads DIR/study.json, merges the case results of `shard_dirs` (other output
// directories of the same study) into DIR, and writes results.csv,
// sensitivity.csv and fits.json from whatever cases are finished.
CollectReport collect_study(const std::string& out_dir, const std::vector<std::string>& shard_dirs = {},
                            bool quiet = false);

// An output directory that holds another study than the one asked for.
// Whether a case record was made by a shear run of this revision
// (k_shear_revision); a record of another revision, or one that names none,
// is run again by a study and read as it is by a replay.
[[nodiscard]] bool record_of_this_revision(const nlohmann::json& record);

class StudyDirectoryMismatch : public std::runtime_error {
public:
    using std::runtime_error::runtime_error;
};

// Creates DIR with its study.json, or checks that DIR holds this study
// (throws StudyDirectoryMismatch naming DIR/study.json when it holds another).
void prepare_study_dir(const Study& s, const std::string& dir);

// The study whose output directory DIR is (from DIR/study.json): what
// `shearlab study --out DIR` without a study file resumes.
[[nodiscard]] Study load_study_dir(const std::string& dir);

// The cases of `s` (indices) without a current finished (ok) result in DIR.
[[nodiscard]] std::vector<std::size_t> unfinished_cases(const Study& s, const std::string& dir);

// Asks a running study to stop dispatching new cases (signal-safe).
void request_study_stop();
// Whether request_study_stop() was called since the last run_study began.
[[nodiscard]] bool study_stop_requested();
// Forgets a requested stop (for a process that goes on to other work, as a
// test binary does).
void clear_study_stop();

}  // namespace shearlab
