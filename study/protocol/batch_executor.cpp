#include "study/protocol/batch_executor.hpp"

#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <mutex>
#include <stdexcept>
#include <thread>

#include "study/io/json_reader.hpp"
#include "study/io/output.hpp"
#include "study/io/progress.hpp"

namespace shearlab {

namespace fs = std::filesystem;

namespace {

using Clock = std::chrono::steady_clock;

double seconds_since(Clock::time_point t0) { return std::chrono::duration<double>(Clock::now() - t0).count(); }

void say(const BatchExecution& e, const std::string& line) {
    if (!e.quiet) std::fprintf(stderr, "[batch] %s\n", line.c_str());
}

StudyRunOptions study_options(const std::string& dir, const BatchExecution& e) {
    StudyRunOptions so;
    so.out_dir = dir;
    so.cache_dir = e.cache_dir;
    so.jobs = e.jobs;
    so.threads = e.threads;
    so.quiet = e.quiet;
    so.progress_interval_s = e.progress_interval_s;
    if (e.mode == BatchMode::shard) {
        so.shard = e.shard;
        so.shards = e.shards;
    }
    return so;
}

std::string id_list(const std::vector<std::string>& ids) {
    std::string s;
    for (std::size_t i = 0; i < ids.size() && i < 8; ++i) {
        if (i) s += ", ";
        s += ids[i];
    }
    if (ids.size() > 8) s += ", ...";
    return s;
}

// Waits until every case of the batch has its record (the other shares write
// theirs in DIR); false when a stop was requested meanwhile. Throws after
// wait_s, naming the cases still missing.
bool wait_for_shares(const Study& s, const std::string& dir, const BatchExecution& e) {
    const auto t0 = Clock::now();
    auto last_report = t0;
    for (;;) {
        const std::vector<std::string> missing = cases_without_record(s, dir);
        if (missing.empty()) return true;
        if (study_stop_requested()) return false;
        const double waited = seconds_since(t0);
        if (waited > e.wait_s)
            throw std::runtime_error(dir + ": share " + std::to_string(e.shard + 1) + "/" + std::to_string(e.shards) +
                                     " waited " + format_number(waited, 4) + " s for " +
                                     std::to_string(missing.size()) + " run(s) of the other shares (" +
                                     id_list(missing) +
                                     "); run the missing shares (or the same command without --shard) to finish them");
        if (seconds_since(last_report) >= e.progress_interval_s) {
            last_report = Clock::now();
            say(e, "share " + std::to_string(e.shard + 1) + "/" + std::to_string(e.shards) + ": waiting for " +
                       std::to_string(missing.size()) + " run(s) of the other shares in " + dir + ", " +
                       duration_text(waited));
        }
        std::this_thread::sleep_for(std::chrono::duration<double>(e.poll_s));
    }
}

// Runs argv (no shell), returns its exit status (-1: could not start) with
// stdout and stderr in `out`.
int run_capture(const std::vector<std::string>& argv, std::string& out) {
    out.clear();
    int fd[2];
    if (::pipe(fd) != 0) return -1;
    const pid_t pid = ::fork();
    if (pid < 0) {
        ::close(fd[0]);
        ::close(fd[1]);
        return -1;
    }
    if (pid == 0) {
        ::dup2(fd[1], 1);
        ::dup2(fd[1], 2);
        ::close(fd[0]);
        ::close(fd[1]);
        std::vector<char*> a;
        for (const std::string& s : argv) a.push_back(const_cast<char*>(s.c_str()));
        a.push_back(nullptr);
        ::execvp(a[0], a.data());
        _exit(127);
    }
    ::close(fd[1]);
    char buf[4096];
    for (;;) {
        const ssize_t k = ::read(fd[0], buf, sizeof buf);
        if (k > 0) out.append(buf, static_cast<std::size_t>(k));
        else if (k == 0 || errno != EINTR) break;
    }
    ::close(fd[0]);
    int status = 0;
    while (::waitpid(pid, &status, 0) < 0)
        if (errno != EINTR) return -1;
    return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

// 'text' quoted for sh.
std::string sh_quote(const std::string& text) {
    std::string q = "'";
    for (char c : text) {
        if (c == '\'') q += "'\\''";
        else q += c;
    }
    q += '\'';
    return q;
}

std::string trimmed(std::string s) {
    while (!s.empty() && (s.back() == '\n' || s.back() == '\r' || s.back() == ' ')) s.pop_back();
    return s;
}

std::string worker_binary(const SlurmSubmit& sl) {
    if (!sl.binary.empty()) return sl.binary;
    if (const char* env = std::getenv("SHEARLAB"); env && *env) return fs::absolute(env).string();
    std::error_code ec;
    const fs::path self = fs::read_symlink("/proc/self/exe", ec);
    if (ec) throw std::runtime_error("cannot find this executable (/proc/self/exe) for the Slurm tasks; set SHEARLAB");
    return self.string();
}

// Submits the batch in `dir` (absolute) as an array of `tasks`; returns the job id.
std::string submit_array(const std::string& dir, int tasks, const BatchExecution& e) {
    const SlurmSubmit& sl = e.slurm;
    std::string script = "exec " + sh_quote(worker_binary(sl)) + " study --out " + sh_quote(dir) +
                         " --shard \"$SLURM_ARRAY_TASK_ID/" + std::to_string(tasks) + "\" --jobs " +
                         std::to_string(e.jobs) + " --threads " + std::to_string(e.threads) + " --quiet";
    if (e.cache_dir.empty()) script += " --no-cache";
    else {
        script += " --cache ";
        script += sh_quote(fs::absolute(e.cache_dir).string());
    }
    std::vector<std::string> argv = {sl.sbatch,
                                     "--parsable",
                                     "--array=1-" + std::to_string(tasks),
                                     "--job-name=shearlab-" + fs::path(dir).filename().string(),
                                     "--cpus-per-task=" + std::to_string(std::max(1, e.jobs) * std::max(1, e.threads)),
                                     "--output=" + (fs::path(dir) / "slurm" / "task_%A_%a.log").string()};
    argv.insert(argv.end(), sl.sbatch_args.begin(), sl.sbatch_args.end());
    argv.push_back("--wrap=" + script);
    std::string out;
    const int rc = run_capture(argv, out);
    out = trimmed(out);
    // --parsable prints "jobid" or "jobid;cluster"
    const std::string id = out.substr(0, out.find(';'));
    if (rc != 0 || id.empty() || id.find_first_not_of("0123456789") != std::string::npos)
        throw std::runtime_error(dir + ": sbatch failed (exit " + std::to_string(rc) + "): " +
                                 (out.empty() ? std::string("no output; is Slurm installed and SLURM_CONF set?") : out));
    write_text_atomic((fs::path(dir) / "slurm_job.json").string(),
                      nlohmann::json({{"job_id", id}, {"tasks", tasks}}).dump() + "\n");
    return id;
}

// 1: the job is pending or running; 0: it has ended; -1: squeue did not answer.
int job_active(const std::string& id, const SlurmSubmit& sl) {
    std::string out;
    const int rc = run_capture({sl.squeue, "--noheader", "--jobs=" + id, "--format=%T"}, out);
    if (rc == 0) return trimmed(out).empty() ? 0 : 1;
    if (out.find("Invalid job id") != std::string::npos) return 0;  // ended and purged
    return -1;
}

BatchReport run_slurm(const Study& s, const std::string& dir_in, const BatchExecution& e) {
    const std::string dir = fs::absolute(dir_in).lexically_normal().string();
    prepare_study_dir(s, dir);
    fs::create_directories(fs::path(dir) / "slurm");
    BatchReport rep;
    rep.run.total = rep.run.selected = s.cases.size();
    // at most one task per case: a task's share is the cases i with i % tasks == K-1
    const int tasks = static_cast<int>(
        std::max<std::size_t>(1, std::min<std::size_t>(s.cases.size(), static_cast<std::size_t>(std::max(1, e.slurm.array)))));
    std::string job;
    // a job of an earlier driver that is still there: wait for it
    if (const fs::path jf = fs::path(dir) / "slurm_job.json"; fs::exists(jf)) {
        try {
            const nlohmann::json j = load_json_file(jf.string());
            const std::string old = j.at("job_id").get<std::string>();
            if (job_active(old, e.slurm) != 0) {
                job = old;
                say(e, dir + ": waiting for Slurm job " + job + " submitted earlier");
            }
        } catch (const std::exception&) {
        }
    }
    if (job.empty()) {
        const std::vector<std::size_t> todo = unfinished_cases(s, dir);
        rep.run.already_done = s.cases.size() - todo.size();
        if (todo.empty()) {
            rep.complete = true;
            (void)collect_study(dir, {}, true);
            return rep;
        }
        job = submit_array(dir, tasks, e);
        ++rep.submissions;
        say(e, dir + ": submitted Slurm job " + job + " (" + std::to_string(tasks) + " task(s) for " +
                   std::to_string(todo.size()) + " case(s))");
    }
    const auto t0 = Clock::now();
    auto last_report = t0;
    for (;;) {
        if (study_stop_requested()) {
            rep.interrupted = true;
            say(e, "stopped waiting; Slurm job " + job + " goes on, and the same command waits for it again");
            break;
        }
        const int active = job_active(job, e.slurm);
        if (active == 0) {
            const std::vector<std::string> missing = cases_without_record(s, dir);
            if (missing.empty()) {
                rep.complete = true;
                break;
            }
            if (rep.submissions > static_cast<std::size_t>(e.slurm.resubmits))
                throw std::runtime_error(dir + ": Slurm job " + job + " ended with " + std::to_string(missing.size()) +
                                         " case(s) unfinished (" + id_list(missing) + ") after " +
                                         std::to_string(rep.submissions) + " submission(s); see " + dir +
                                         "/slurm/task_" + job + "_*.log; the same command resubmits them");
            say(e, "Slurm job " + job + " ended with " + std::to_string(missing.size()) +
                       " case(s) unfinished; resubmitting (finished cases are kept)");
            job = submit_array(dir, tasks, e);
            ++rep.submissions;
            continue;
        }
        if (seconds_since(t0) > e.wait_s)
            throw std::runtime_error(dir + ": waited " + format_number(seconds_since(t0), 4) + " s for Slurm job " +
                                     job + " (still " + (active > 0 ? "queued or running" : "unknown to squeue") +
                                     "); the same command waits for it again");
        if (seconds_since(last_report) >= e.progress_interval_s) {
            last_report = Clock::now();
            const std::size_t left = cases_without_record(s, dir).size();
            say(e, "Slurm job " + job + ": " + std::to_string(s.cases.size() - left) + "/" +
                       std::to_string(s.cases.size()) + " cases finished, elapsed " + duration_text(seconds_since(t0)));
        }
        std::this_thread::sleep_for(std::chrono::duration<double>(e.poll_s));
    }
    const CollectReport col = collect_study(dir, {}, true);
    rep.run.failed = col.failed;
    return rep;
}

}  // namespace

std::vector<std::string> cases_without_record(const Study& s, const std::string& dir) {
    std::vector<std::string> missing;
    for (const StudyCase& c : s.cases)
        if (!fs::exists(fs::path(dir) / "cases" / (c.id + ".json"))) missing.push_back(c.id);
    return missing;
}

BatchReport run_batch(const Study& s, const std::string& dir, const BatchExecution& e) {
    BatchReport rep;
    if (e.read_only) {
        if (!fs::exists(fs::path(dir) / "study.json"))
            throw std::runtime_error(dir + ": no study.json: not a batch of a finished calibration");
        prepare_study_dir(s, dir);  // only checks: the study.json is there
        const std::vector<std::string> missing = cases_without_record(s, dir);
        if (!missing.empty())
            throw std::runtime_error(dir + ": " + std::to_string(missing.size()) + " run(s) without a result (the first " +
                                     missing.front() +
                                     "): the calibration there is not finished; resume it with shearlab calibrate");
        rep.run.total = rep.run.selected = rep.run.already_done = s.cases.size();
        rep.run.aggregated = rep.complete = true;
        return rep;
    }
    if (e.mode == BatchMode::slurm) return run_slurm(s, dir, e);
    rep.run = run_study(s, study_options(dir, e));
    rep.interrupted = rep.run.interrupted;
    rep.complete = rep.run.aggregated;
    if (e.mode == BatchMode::shard && e.shards > 1 && e.wait_for_all && !rep.complete && !rep.interrupted) {
        rep.interrupted = !wait_for_shares(s, dir, e);
        rep.complete = !rep.interrupted;
        if (rep.complete) (void)collect_study(dir, {}, true);
    }
    return rep;
}

void run_pool(std::size_t n, int jobs, const std::function<void(std::size_t)>& work, const std::function<void()>& tick,
              double interval) {
    std::atomic<std::size_t> next{0};
    std::atomic<int> alive{0};
    std::mutex m;
    std::condition_variable cv;
    const int nt = std::max(1, std::min<int>(jobs, static_cast<int>(std::max<std::size_t>(n, 1))));
    std::vector<std::thread> pool;
    alive = nt;
    for (int t = 0; t < nt; ++t)
        pool.emplace_back([&] {
            for (;;) {
                if (study_stop_requested()) break;
                const std::size_t i = next.fetch_add(1);
                if (i >= n) break;
                work(i);
            }
            std::lock_guard<std::mutex> lk(m);
            --alive;
            cv.notify_all();
        });
    {
        std::unique_lock<std::mutex> lk(m);
        while (alive > 0) {
            cv.wait_for(lk, std::chrono::duration<double>(interval));
            if (alive > 0) {
                lk.unlock();
                tick();
                lk.lock();
            }
        }
    }
    for (auto& t : pool) t.join();
    tick();
}

}  // namespace shearlab
