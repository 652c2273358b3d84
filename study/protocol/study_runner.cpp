#include "study/protocol/study_runner.hpp"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <functional>
#include <map>
#include <mutex>
#include <set>

#include "core/exec/team.hpp"
#include "study/analysis/curve_metrics.hpp"
#include "study/protocol/batch_executor.hpp"
#include "study/io/output.hpp"
#include "study/io/progress.hpp"
#include "study/protocol/direct_shear.hpp"
#include "study/io/json_reader.hpp"
#include "study/analysis/study_tables.hpp"

namespace shearlab {

bool record_of_this_revision(const nlohmann::json& r) {
    const auto e = r.find("engine");
    if (e == r.end() || !e->is_object()) return false;
    const auto v = e->find("shear_revision");
    return v != e->end() && v->is_number_integer() && v->get<int>() == k_shear_revision;
}

namespace fs = std::filesystem;

namespace {

std::atomic<bool> g_stop{false};

using Clock = std::chrono::steady_clock;

double seconds_since(Clock::time_point t0) { return std::chrono::duration<double>(Clock::now() - t0).count(); }

nlohmann::json read_json_or_null(const fs::path& p) {
    std::ifstream in(p);
    if (!in) return nullptr;
    try {
        return nlohmann::json::parse(in);
    } catch (const nlohmann::json::parse_error&) {
        return nullptr;  // never committed (atomic writes); treat as absent
    }
}

nlohmann::json parameters_json(const Study& s, const StudyCase& c) {
    nlohmann::json p = nlohmann::json::object();
    for (std::size_t i = 0; i < s.parameters.size(); ++i) p[s.parameters[i].name] = c.values[i];
    return p;
}

// Writes the curve (raw columns and the smoothed shear force; shear_force_N is
// ring + lid, the load cell, and each is also its own column) atomically.
void write_study_curve(const fs::path& path, const std::vector<CurvePoint>& curve, const std::vector<double>& smooth) {
    AtomicFile f(path.string());
    f.stream() << "shear_displacement_mm,shear_force_N,shear_force_smoothed_N,normal_force_N,"
                  "vertical_displacement_mm,bonds_intact,bonds_broken,time_s,particles_lost,ring_shear_force_N,"
                  "lid_shear_force_N\n";
    std::string line;
    for (std::size_t i = 0; i < curve.size(); ++i) {
        const CurvePoint& p = curve[i];
        line.clear();
        append_number(line, p.displacement * 1e3);
        line += ',';
        append_number(line, p.shear_force);
        line += ',';
        append_number(line, smooth[i]);
        line += ',';
        append_number(line, p.normal_force);
        line += ',';
        append_number(line, p.lid_displacement * 1e3);
        line += ',' + std::to_string(p.bonds_intact) + ',' + std::to_string(p.bonds_broken) + ',';
        append_number(line, p.time);
        line += ',' + std::to_string(p.lost) + ',';
        append_number(line, p.ring_shear_force);
        line += ',';
        append_number(line, p.lid_shear_force);
        line += '\n';
        f.stream() << line;
    }
    f.commit();
}

// What every result record of a case starts with, the engine that made it
// included: its version, its build and the revision of the shear run
// (k_shear_revision).
nlohmann::json record_head(const Study& s, const StudyCase& c) {
    return {{"id", c.id},
            {"seed", c.seed},
            {"parameters", parameters_json(s, c)},
            {"sweeps", c.sweeps},
            {"key", c.key},
            {"engine", {{"version", SHEARLAB_VERSION}, {"build", engine_build_id()}, {"shear_revision", k_shear_revision}}}};
}

ShearRunOptions case_options(const StudyRunOptions& o) {
    ShearRunOptions ro;
    ro.cache_dir = o.cache_dir;
    ro.threads = o.threads;
    ro.quiet = true;
    return ro;
}

// Runs one case; returns its result record (status ok or failed).
nlohmann::json run_case(const Study& s, const StudyCase& c, const StudyRunOptions& o, const fs::path& dir) {
    const auto t0 = Clock::now();
    nlohmann::json r = record_head(s, c);
    try {
        const ShearCase& sc = c.parsed;
        const ShearResult res = run_direct_shear(sc, case_options(o));
        if (res.curve.size() < 2) throw std::runtime_error("the shear stage recorded fewer than 2 points");
        std::vector<double> d, f, lid, broken;
        for (const CurvePoint& p : res.curve) {
            if (!std::isfinite(p.shear_force) || !std::isfinite(p.lid_displacement) || !std::isfinite(p.normal_force))
                throw std::runtime_error("non-finite force or displacement in the curve at " +
                                         format_number(p.displacement * 1e3, 6) + " mm (the run diverged)");
            d.push_back(p.displacement);
            f.push_back(p.shear_force);
            lid.push_back(p.lid_displacement);
            broken.push_back(static_cast<double>(p.bonds_broken));
        }
        const CurveMetrics m = curve_metrics(d, f, lid, broken, s.metrics);
        const double dx = (d.back() - d.front()) / static_cast<double>(d.size() - 1);
        write_study_curve(dir / "curves" / (c.id + ".csv"), res.curve,
                          spectral_lowpass(f, dx, s.metrics.cutoff_wavelength_m));
        nlohmann::json summary = to_json(res.summary);
        summary.erase("input");  // it is the key
        r["status"] = "ok";
        r["metrics"] = to_json(m);
        r["box_area_m2"] = sample_area(sc.box);
        r["summary"] = summary;
    } catch (const std::exception& e) {
        r["status"] = "failed";
        r["error"] = e.what();
    }
    r["wall_time_s"] = seconds_since(t0);
    return r;
}

// A finished record of this case input made by any shear revision: what the
// tables of a collect take (a run decides by result_is_current).
bool result_is_finished(const nlohmann::json& r, const StudyCase& c, const fs::path& dir) {
    return r.is_object() && r.value("status", "") == "ok" && r.contains("key") && r["key"] == c.key &&
           fs::exists(dir / "curves" / (c.id + ".csv"));
}

bool result_is_current(const nlohmann::json& r, const StudyCase& c, const fs::path& dir) {
    return result_is_finished(r, c, dir) && record_of_this_revision(r);
}

// A failed result of this case input (a rerun retries it; the tables report it).
bool result_is_failed(const nlohmann::json& r, const StudyCase& c) {
    return r.is_object() && r.value("status", "") == "failed" && r.contains("key") && r["key"] == c.key &&
           record_of_this_revision(r);
}

// The build that made a record ("" when it does not say).
std::string record_build(const nlohmann::json& r) {
    const auto e = r.find("engine");
    if (e == r.end() || !e->is_object()) return "";
    return e->value("build", std::string());
}

// A study output directory has its study.json; anything else is an error naming it.
void require_study_file(const fs::path& dir) {
    if (!fs::exists(dir / "study.json"))
        throw std::runtime_error((dir / "study.json").string() + ": not found (not a study output directory)");
}

nlohmann::json study_record(const Study& s) {
    nlohmann::json rec;
    rec["format"] = 1;
    rec["study"] = s.resolved();
    rec["design"] = s.design;
    nlohmann::json ps = nlohmann::json::array();
    for (const StudyParameter& p : s.parameters)
        ps.push_back({{"name", p.name}, {"column", p.column()}, {"unit", p.unit}, {"paths", p.paths},
                      {"values", p.values}, {"base", std::isfinite(p.base) ? nlohmann::json(p.base) : nlohmann::json()}});
    rec["parameters"] = ps;
    nlohmann::json cs = nlohmann::json::array();
    for (const StudyCase& c : s.cases)
        cs.push_back({{"id", c.id}, {"seed", c.seed}, {"values", c.values}, {"sweeps", c.sweeps}});
    rec["cases"] = cs;
    return rec;
}

// Two resolved studies that run the same cases: the description is a note
// to the reader (it may carry the study file's path as it was typed) and
// does not decide what runs, so it does not count.
bool same_study(const nlohmann::json& a, const nlohmann::json& b) {
    if (!a.is_object() || !b.is_object()) return a == b;
    nlohmann::json x = a, y = b;
    x.erase("description");
    y.erase("description");
    return x == y;
}

// Creates DIR and its study.json, or checks that DIR holds this study.
void prepare_dir(const Study& s, const fs::path& dir) {
    fs::create_directories(dir / "cases");
    fs::create_directories(dir / "curves");
    const nlohmann::json rec = study_record(s);
    const nlohmann::json old = read_json_or_null(dir / "study.json");
    if (!old.is_null()) {
        if (!old.contains("study") || !same_study(old["study"], rec["study"])) {
            // what differs: the study's keys
            std::string keys;
            for (const std::string& k : differing_keys(old.value("study", nlohmann::json()), rec["study"]))
                if (k != "description") keys += (keys.empty() ? "" : ", ") + ("/" + k);
            throw StudyDirectoryMismatch(
                (dir / "study.json").string() + ": this output directory holds a different study" +
                (keys.empty() ? std::string() : " (it differs in " + keys + ")") +
                "; resume only with the same study file (or choose another --out)");
        }
        return;
    }
    write_text_atomic((dir / "study.json").string(), rec.dump(2) + "\n");
}

}  // namespace

void request_study_stop() { g_stop.store(true); }
bool study_stop_requested() { return g_stop.load(); }
void clear_study_stop() { g_stop.store(false); }

void prepare_study_dir(const Study& s, const std::string& dir) { prepare_dir(s, fs::path(dir)); }

Study load_study_dir(const std::string& dir) {
    const fs::path d(dir);
    require_study_file(d);
    const nlohmann::json rec = read_json_or_null(d / "study.json");
    if (!rec.is_object() || !rec.contains("study"))
        throw std::runtime_error((d / "study.json").string() + ": not a shearlab study record");
    return study_from_resolved(rec["study"], (d / "study.json").string());
}

std::vector<std::size_t> unfinished_cases(const Study& s, const std::string& dir) {
    std::vector<std::size_t> todo;
    for (std::size_t i = 0; i < s.cases.size(); ++i) {
        const StudyCase& c = s.cases[i];
        if (!result_is_current(read_json_or_null(fs::path(dir) / "cases" / (c.id + ".json")), c, fs::path(dir)))
            todo.push_back(i);
    }
    return todo;
}

namespace {

// A progress line on stderr (none with quiet).
void say(const StudyRunOptions& o, const std::string& line) {
    if (!o.quiet) std::fprintf(stderr, "[study] %s\n", line.c_str());
}

// The cases of this shard that have no current result in DIR (indices into
// s.cases); counts the shard's cases and the finished ones in `rep`.
std::vector<std::size_t> cases_to_run(const Study& s, const StudyRunOptions& o, const fs::path& dir,
                                      StudyRunReport& rep) {
    std::vector<std::size_t> todo;
    for (std::size_t i = 0; i < s.cases.size(); ++i) {
        if (static_cast<int>(i % static_cast<std::size_t>(o.shards)) != o.shard) continue;
        ++rep.selected;
        const StudyCase& c = s.cases[i];
        const nlohmann::json r = read_json_or_null(dir / "cases" / (c.id + ".json"));
        if (result_is_current(r, c, dir)) {
            ++rep.already_done;
            if (record_build(r) != engine_build_id()) ++rep.other_build;
        } else {
            todo.push_back(i);
        }
    }
    return todo;
}

// Settles every distinct packing of the cases in `todo` once (only with a
// cache to share them), `jobs` at a time. A case whose packing cannot be
// settled gets a failed record with the settling's error and leaves `todo`.
void settle_packings(const Study& s, const StudyRunOptions& o, const fs::path& dir, std::vector<std::size_t>& todo,
                     StudyRunReport& rep, Clock::time_point t0) {
    if (o.cache_dir.empty() || todo.empty()) return;
    std::map<std::string, std::string> settle_error;  // packing hash -> error
    std::map<std::string, std::size_t> first;         // hash -> case index
    std::map<std::size_t, std::string> hash_of_case;
    for (std::size_t i : todo) {
        const std::string h = packing_hash(s.cases[i].parsed);
        first.emplace(h, i);
        hash_of_case[i] = h;
    }
    std::vector<std::pair<std::string, std::size_t>> groups(first.begin(), first.end());
    std::mutex m;
    std::size_t settled = 0;
    say(o, "settling " + std::to_string(groups.size()) + " distinct packing(s) (cached ones load at once)");
    run_pool(
        groups.size(), o.jobs,
        [&](std::size_t g) {
            const StudyCase& c = s.cases[groups[g].second];
            std::string err;
            try {
                // a pool thread starts with OpenMP's default team size (every
                // core), not the caller's: `jobs` settlings side by side
                // would each take every core
                set_thread_count(std::max(1, o.threads));
                nlohmann::json info;
                (void)settled_packing(c.parsed, o.cache_dir, true, info);
            } catch (const std::exception& e) {
                err = e.what();
            }
            std::lock_guard<std::mutex> lk(m);
            ++settled;
            if (!err.empty()) settle_error[groups[g].first] = err;
        },
        [&] {
            std::lock_guard<std::mutex> lk(m);
            say(o, "packings " + std::to_string(settled) + "/" + std::to_string(groups.size()) + ", elapsed " +
                       duration_text(seconds_since(t0)));
        },
        o.progress_interval_s);
    for (auto& [i, h] : hash_of_case)
        if (auto it = settle_error.find(h); it != settle_error.end()) {
            const StudyCase& c = s.cases[i];
            nlohmann::json r = record_head(s, c);
            r["status"] = "failed";
            r["error"] = "settling the packing failed: " + it->second;
            r["wall_time_s"] = 0.0;
            write_text_atomic((dir / "cases" / (c.id + ".json")).string(), r.dump(1) + "\n");
            ++rep.ran;
            ++rep.failed;
        }
    todo.erase(std::remove_if(todo.begin(), todo.end(),
                              [&](std::size_t i) { return settle_error.count(hash_of_case[i]) > 0; }),
               todo.end());
}

// Runs the cases in `todo`, `jobs` at a time, each result written atomically
// as it finishes; progress with an ETA every progress_interval_s. Stops
// taking new cases after request_study_stop().
void run_cases(const Study& s, const StudyRunOptions& o, const fs::path& dir, const std::vector<std::size_t>& todo,
               StudyRunReport& rep) {
    std::mutex m;
    std::size_t done = 0, failed = 0;
    double case_time = 0.0;
    std::set<std::string> running;
    const auto t1 = Clock::now();
    run_pool(
        todo.size(), o.jobs,
        [&](std::size_t k) {
            const StudyCase& c = s.cases[todo[k]];
            {
                std::lock_guard<std::mutex> lk(m);
                running.insert(c.id);
            }
            const nlohmann::json r = run_case(s, c, o, dir);
            std::string err;
            try {
                write_text_atomic((dir / "cases" / (c.id + ".json")).string(), r.dump(1) + "\n");
            } catch (const std::exception& e) {
                err = e.what();
            }
            std::lock_guard<std::mutex> lk(m);
            running.erase(c.id);
            ++done;
            if (o.on_case_finished) o.on_case_finished(c.id);
            case_time += r["wall_time_s"].get<double>();
            const bool ok = r["status"] == "ok" && err.empty();
            if (!ok) ++failed;
            if (ok) {
                const auto& mt = r["metrics"];
                say(o, "ok " + c.id + " (" + duration_text(r["wall_time_s"].get<double>()) + "): peak " +
                           format_number(mt["peak_shear_force_N"].get<double>(), 4) + " N at " +
                           format_number(mt["displacement_at_peak_mm"].get<double>(), 3) + " mm");
            } else {
                say(o, "FAILED " + c.id + ": " + (err.empty() ? r["error"].get<std::string>() : err));
            }
        },
        [&] {
            std::lock_guard<std::mutex> lk(m);
            const double el = seconds_since(t1);
            std::string line = std::to_string(rep.already_done + done) + "/" + std::to_string(rep.selected) +
                               " cases finished (" + std::to_string(failed) + " failed), " +
                               std::to_string(running.size()) + " running, elapsed " + duration_text(el);
            if (done > 0 && done < todo.size()) {
                const double per_case = case_time / static_cast<double>(done);
                const double left = static_cast<double>(todo.size() - done);
                line += ", ETA " + duration_text(per_case * left / static_cast<double>(std::max(1, o.jobs)));
            }
            say(o, line);
        },
        o.progress_interval_s);
    rep.ran += done;
    rep.failed += failed;
    rep.interrupted = g_stop.load() && done < todo.size();
    if (rep.interrupted)
        say(o, "interrupted: " + std::to_string(done) +
                   " case(s) finished and kept; run the same command again to resume");
}

}  // namespace

StudyRunReport run_study(const Study& s, const StudyRunOptions& o) {
    if (o.out_dir.empty()) throw std::invalid_argument("a study needs an output directory");
    if (o.shards < 1 || o.shard < 0 || o.shard >= o.shards) throw std::invalid_argument("bad shard");
    g_stop.store(false);
    const fs::path dir(o.out_dir);
    prepare_dir(s, dir);
    StudyRunReport rep;
    rep.total = s.cases.size();
    std::vector<std::size_t> todo = cases_to_run(s, o, dir, rep);
    say(o, std::to_string(rep.total) + " cases" +
               (o.shards > 1 ? ", share " + std::to_string(o.shard + 1) + "/" + std::to_string(o.shards) + ": " +
                                   std::to_string(rep.selected)
                             : std::string()) +
               "; " + std::to_string(rep.already_done) + " already finished in " + dir.string() + ", " +
               std::to_string(todo.size()) + " to run with " + std::to_string(o.jobs) + " job(s) x " +
               std::to_string(o.threads) + " thread(s)");
    if (rep.other_build > 0)
        say(o, "warning: " + std::to_string(rep.other_build) + " of the " + std::to_string(rep.already_done) +
                   " finished cases were made by another build of shearlab (the same shear revision " +
                   std::to_string(k_shear_revision) +
                   "); they are kept, and each case's record names its build; for one build throughout, choose "
                   "another --out");
    const auto t0 = Clock::now();
    settle_packings(s, o, dir, todo, rep, t0);  // 1. every distinct packing once
    run_cases(s, o, dir, todo, rep);            // 2. the cases
    // 3. tables from every finished case (all shards' when they share DIR)
    const CollectReport col = collect_study(dir.string(), {}, true);
    rep.aggregated = col.missing == 0;
    say(o, "tables written to " + dir.string() + " from " + std::to_string(col.ok) + " finished case(s)" +
               (col.missing ? "; " + std::to_string(col.missing) + " not finished yet" : std::string()) +
               (col.failed ? "; " + std::to_string(col.failed) + " failed" : std::string()) + ", total " +
               duration_text(seconds_since(t0)));
    return rep;
}

CollectReport collect_study(const std::string& out_dir, const std::vector<std::string>& shard_dirs, bool quiet) {
    const fs::path dir(out_dir);
    if (!fs::exists(dir / "study.json")) {
        require_study_file(shard_dirs.empty() ? dir : fs::path(shard_dirs.front()));
        fs::create_directories(dir);
        fs::copy_file(fs::path(shard_dirs.front()) / "study.json", dir / "study.json");
    }
    const nlohmann::json rec = read_json_or_null(dir / "study.json");
    if (!rec.is_object() || !rec.contains("study"))
        throw std::runtime_error((dir / "study.json").string() + ": not a shearlab study record");
    const Study s = study_from_resolved(rec["study"], (dir / "study.json").string());
    fs::create_directories(dir / "cases");
    fs::create_directories(dir / "curves");
    for (const std::string& sd : shard_dirs) {
        const fs::path sp(sd);
        require_study_file(sp);
        const nlohmann::json other = read_json_or_null(sp / "study.json");
        if (!other.is_object() || !same_study(other.value("study", nlohmann::json()), rec["study"]))
            throw std::runtime_error((sp / "study.json").string() + ": not a study record or a different study than " +
                                     (dir / "study.json").string());
        if (fs::equivalent(sp, dir)) continue;
        for (const StudyCase& c : s.cases) {
            // a finished case: ok (with its curve), or failed (with its error,
            // which the tables report), unless DIR has as much already
            const nlohmann::json r = read_json_or_null(sp / "cases" / (c.id + ".json"));
            const bool ok = result_is_current(r, c, sp);
            if (!ok && !result_is_failed(r, c)) continue;
            const nlohmann::json mine = read_json_or_null(dir / "cases" / (c.id + ".json"));
            if (result_is_current(mine, c, dir) || (!ok && result_is_failed(mine, c))) continue;
            if (ok) {
                std::ifstream in(sp / "curves" / (c.id + ".csv"), std::ios::binary);
                const std::string curve((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
                write_text_atomic((dir / "curves" / (c.id + ".csv")).string(), curve);
            }
            write_text_atomic((dir / "cases" / (c.id + ".json")).string(), r.dump(1) + "\n");
        }
    }
    CollectReport rep;
    std::vector<nlohmann::json> results(s.cases.size());
    for (std::size_t i = 0; i < s.cases.size(); ++i) {
        const StudyCase& c = s.cases[i];
        nlohmann::json r = read_json_or_null(dir / "cases" / (c.id + ".json"));
        if (result_is_current(r, c, dir)) {
            ++rep.ok;
            results[i] = std::move(r);
        } else if (result_is_finished(r, c, dir)) {
            // made by another shear revision: tabulated, and said (a run of
            // the study would run it again)
            ++rep.ok;
            ++rep.other_revision;
            results[i] = std::move(r);
        } else if (result_is_failed(r, c)) {
            ++rep.failed;
            results[i] = std::move(r);
        } else {
            ++rep.missing;
            rep.missing_ids.push_back(c.id);
        }
    }
    write_study_tables(s, results, dir.string());
    if (rep.other_revision > 0 && !quiet)
        std::fprintf(stderr,
                     "[study] warning: %zu of the %zu finished cases were made by another shear revision than this "
                     "shearlab's (%d): the tables hold them as they are; running the study again into this folder "
                     "runs them again\n",
                     rep.other_revision, rep.ok, k_shear_revision);
    if (!quiet)
        std::fprintf(stderr, "[study] collected %zu finished, %zu failed, %zu missing case(s) into %s\n", rep.ok,
                     rep.failed, rep.missing, dir.string().c_str());
    return rep;
}

}  // namespace shearlab
