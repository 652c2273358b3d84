// How a batch of shear runs is run: the one place that knows the ways, used
// by `shearlab study`, by every batch of a calibration (`shearlab calibrate`)
// and by the effect loop (`shearlab explain`) alike.
//
// A batch is a study (study/io/study_definition.hpp) in one output directory,
// the case store of study_runner.hpp: a case is finished when its result
// record DIR/cases/<id>.json is there (written atomically, after its curve).
// The ways to run it (BatchMode):
//   local  every case in this process, `jobs` side by side (run_pool)
//   shard  this process's share K/N (the cases i with i % N == K-1); the other
//          shares are other processes on the same DIR (a job array on a
//          shared file system). With wait_for_all, returns only when every
//          case of the batch has its record (the calibration's shares), or
//          throws after wait_s naming the cases still missing.
//   slurm  the batch goes out as one `sbatch --array=1-N` whose task K runs
//          `shearlab study --out DIR --shard K/N`; this process waits for the
//          job to end (squeue), resubmits when a task ended without finishing
//          its share (time limit, cancelled, node lost: finished cases are not
//          run again), and gives up after `resubmits` resubmissions or wait_s
//          with an error naming the missing cases and the logs. The job id is
//          kept in DIR/slurm_job.json: a driver started again while its job
//          still runs waits for that job instead of submitting a second one.
//
// Whatever the way, the case records, and so the tables and everything a
// calibration computes from them, are the same for the same inputs.
#pragma once

#include <cstddef>
#include <functional>
#include <string>
#include <vector>

#include "study/io/study_definition.hpp"
#include "study/protocol/study_runner.hpp"

namespace shearlab {

enum class BatchMode { local, shard, slurm };

// What `--slurm N` submits. The environment of the submitting process is
// passed on to the tasks (sbatch's default), so SLURM_CONF, OMP_* and PATH
// reach them.
// Each task runs `jobs` cases side by side with `threads` threads each
// (BatchExecution) and asks for --cpus-per-task=jobs x threads.
struct SlurmSubmit {
    int array = 1;               // tasks of the job array (at most one per case)
    std::string binary;          // shearlab for the tasks; empty: this executable (or $SHEARLAB)
    std::vector<std::string> sbatch_args;  // more sbatch options ($SHEARLAB_SBATCH_ARGS: --time, --mem, -p)
    int resubmits = 2;           // resubmissions of a job that ended with cases missing
    std::string sbatch = "sbatch", squeue = "squeue";  // the commands (tests may wrap them)
};

struct BatchExecution {
    BatchMode mode = BatchMode::local;
    std::string cache_dir;  // packing cache; empty: every case settles its own packing
    int jobs = 1;           // cases side by side in this process
    int threads = 1;        // OpenMP threads inside a case
    int shard = 0, shards = 1;  // shard mode: this share (0-based) of this many
    bool wait_for_all = false;  // shard mode: return when every case has its record
    double wait_s = 6.0 * 3600.0;  // shard and slurm: the longest wait for the others
    double poll_s = 2.0;
    bool quiet = false;
    double progress_interval_s = 10.0;
    SlurmSubmit slurm;
    // read a finished batch, run and write nothing: DIR must hold this study
    // (StudyDirectoryMismatch otherwise) with a record for every case
    // (std::runtime_error naming the first missing one otherwise)
    bool read_only = false;
};

struct BatchReport {
    StudyRunReport run;          // this process's own run (local, shard), or the cases found (slurm)
    bool complete = false;       // every case of the batch has its record
    bool interrupted = false;    // a stop was requested before that
    std::size_t submissions = 0; // slurm: jobs submitted by this call
};

// Runs the batch `s` in `dir` as `e` says; the tables are written from the
// finished cases when the batch ends (complete or not).
[[nodiscard]] BatchReport run_batch(const Study& s, const std::string& dir, const BatchExecution& e);

// `work(i)` for i in [0, n) on `jobs` threads; the calling thread calls `tick`
// every `interval` seconds and once at the end. Items not yet started when a
// stop is requested (request_study_stop) are skipped. This is process-level
// parallelism, whole runs side by side, not engine threading: the threads
// inside each run are core/exec's.
void run_pool(std::size_t n, int jobs, const std::function<void(std::size_t)>& work,
              const std::function<void()>& tick, double interval);

// The ids of the cases of `s` that have no result record in `dir`.
[[nodiscard]] std::vector<std::string> cases_without_record(const Study& s, const std::string& dir);

}  // namespace shearlab
