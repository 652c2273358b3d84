#include "study/protocol/scene_runner.hpp"

#include "study/io/bond_output.hpp"

#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <sstream>
#include <stdexcept>

#include <nlohmann/json.hpp>

#include "core/exec/parallel.hpp"
#include "study/io/output.hpp"
#include "study/io/progress.hpp"

namespace shearlab {

namespace {

using Clock = std::chrono::steady_clock;

std::string fmt(double x, int prec = 6) {
    std::ostringstream os;
    os.precision(prec);
    os << x;
    return os.str();
}

std::string step_tag(std::uint64_t step) {
    char buf[32];
    std::snprintf(buf, sizeof buf, "%09llu", static_cast<unsigned long long>(step));
    return buf;
}

void check_finite(const Simulation& sim) {
    const double ke = sim.particles.kinetic_energy();
    if (!std::isfinite(ke))
        throw std::runtime_error("the simulation became unstable at step " + std::to_string(sim.steps()) + " (t = " +
                                 fmt(sim.time()) +
                                 " s): non-finite kinetic energy; reduce time_step (see the Rayleigh step in run.log)");
}

// The output directory (and its snapshots/ folder when snapshots are asked for).
std::filesystem::path make_output_dirs(const std::string& out_dir, const OutputSpec& out) {
    namespace fs = std::filesystem;
    std::error_code ec;
    fs::create_directories(out_dir, ec);
    if (ec || !fs::is_directory(out_dir))
        throw std::runtime_error("cannot create the output directory '" + out_dir + "'" +
                                 (ec ? ": " + ec.message() : ""));
    const fs::path dir(out_dir);
    if (out.snapshot_every > 0 && (out.vtk || out.csv)) {
        fs::create_directories(dir / "snapshots", ec);
        if (ec) throw std::runtime_error("cannot create '" + (dir / "snapshots").string() + "': " + ec.message());
    }
    return dir;
}

// run.json: the set-up, each stage, the final state and the files written.
nlohmann::json run_json(const Scene& scene, const RunSummary& sum, const nlohmann::json& stages_json,
                        std::size_t n_snapshots) {
    const Simulation& sim = scene.sim;
    const OutputSpec& out = scene.plan.outputs;
    nlohmann::json walls = nlohmann::json::array();
    for (const Wall& w : sim.walls)
        walls.push_back({{"name", w.name},
                         {"force_N", {w.force.x(), w.force.y(), w.force.z()}},
                         {"torque_N_m", {w.torque.x(), w.torque.y(), w.torque.z()}},
                         {"origin_m", {w.origin.x(), w.origin.y(), w.origin.z()}}});
    return {
        {"shearlab_version", SHEARLAB_VERSION},
        {"scene", scene.spec.file},
        {"description", scene.spec.description},
        {"threads", thread_count()},
        {"particles", sim.particles.size()},
        {"contact_law", sim.contact_model().name()},
        {"time_step",
         {{"mode", scene.time_step_mode},
          {"dt_s", sum.time_step.dt},
          {"rayleigh_s", sum.time_step.rayleigh},
          {"fraction_of_rayleigh", sum.time_step.fraction}}},
        {"stages", stages_json},
        {"final",
         {{"steps", sum.steps},
          {"time_s", sum.time},
          {"kinetic_energy_J", sum.kinetic_energy},
          {"max_speed_m_per_s", sum.max_speed},
          {"contacts", sum.contacts},
          {"neighbour_rebuilds", sum.rebuilds},
          {"walls", walls}}},
        {"wall_clock_s", sum.wall_seconds},
        {"files", sum.files},
        {"snapshots", {{"count", n_snapshots}, {"every_steps", out.snapshot_every},
                       {"pattern", "snapshots/particles_<step, 9 digits>.vtk|.csv"}}}};
}

}  // namespace

RunSummary run_scene(Scene& scene, const RunOptions& o) {
    namespace fs = std::filesystem;
    Simulation& sim = scene.sim;
    const RunPlan& plan = scene.plan;
    const OutputSpec& out = plan.outputs;
    RunSummary sum;
    const fs::path dir = make_output_dirs(o.out_dir, out);

    const auto t_start = Clock::now();
    sim.initialize();
    sum.time_step = sim.time_step_report();

    // The log: set-up first, so a failed run still says what it was.
    std::string log;
    auto say = [&](const std::string& line) {
        log += line + "\n";
        if (o.progress) *o.progress << line << "\n" << std::flush;
    };
    say("shearlab " SHEARLAB_VERSION " run " + scene.spec.file);
    if (!scene.spec.description.empty()) say("description: " + scene.spec.description);
    say("particles: " + std::to_string(sim.particles.size()) + ", walls: " + std::to_string(sim.walls.size()) +
        ", contact law: " + sim.contact_model().name() + ", threads: " + std::to_string(thread_count()));
    say("time step: " + fmt(sum.time_step.dt) + " s = " + fmt(sum.time_step.fraction, 4) + " x Rayleigh step " +
        fmt(sum.time_step.rayleigh) + " s (" + scene.time_step_mode + ")");
    say("stages: " + std::to_string(plan.stages.size()) + ", total " + std::to_string(plan.total_steps()) + " steps = " +
        fmt(static_cast<double>(plan.total_steps()) * sim.dt()) + " s simulated");

    // A failed run leaves run.log with the reason and a FAILED marker, and no
    // run.json (the summary of a finished run): nothing it wrote can be taken
    // for a finished result.
    auto mark_failed = [&](const std::string& why) {
        std::error_code ec;
        fs::remove(dir / "run.json", ec);
        try {
            write_text_atomic((dir / "run.log").string(), log + "FAILED: " + why + "\n");
            write_text_atomic((dir / "FAILED").string(), why + "\n");
        } catch (const std::exception&) {  // the original error matters more
        }
    };
    TimeSeries ts;
    std::size_t stage_index = 0;
    std::vector<std::string> warnings;
    const bool bonds_at_start =
        scene.bonds && scene.spec.bonds && scene.spec.bonds->bond_time <= 0.5 * sim.dt();
    try {
        check_finite(sim);
        const HealthReport& h = sim.health_report();
        if (h.initial_overlap_fraction > scene.spec.max_initial_overlap) {
            const std::string who =
                h.initial_overlap_b >= 0
                    ? "particles " + std::to_string(h.initial_overlap_a) + " and " + std::to_string(h.initial_overlap_b)
                    : "particle " + std::to_string(h.initial_overlap_a) + " and wall '" +
                          sim.walls[static_cast<std::size_t>(h.initial_overlap_wall)].name + "'";
            throw SpecError(scene.spec.file, "/max_initial_overlap",
                            who + " overlap by " + fmt(h.initial_overlap_fraction, 4) +
                                " of the smaller radius at t = 0, above the bound " +
                                fmt(scene.spec.max_initial_overlap, 4) +
                                " (an overlap gives its elastic energy back as speed); separate them, or set "
                                "max_initial_overlap (at most 0.5, the engine's own overlap limit) to run anyway");
        }
        // bonds that form at the first step are installed now, so that the
        // t = 0 row and the log count them (the same bonds: the positions
        // are those of the first step's start)
        if (bonds_at_start) (void)scene.bonds->install(sim.particles, sim.domain, sim.time());
        if (scene.bonds) {
            if (bonds_at_start) say("bonds: " + std::to_string(scene.bonds->counts().total) + " installed at t = 0");
            else say("bonds: installed at t = " + fmt(scene.spec.bonds->bond_time) + " s");
        }
    } catch (const std::exception& e) {
        mark_failed(e.what());
        throw;
    }
    if (out.time_series_every > 0) {
        ts.add_standard(sim);
        ts.add("stage", [&stage_index](const Simulation&) { return static_cast<double>(stage_index); });
        if (scene.bonds) add_bond_columns(ts, scene.bonds);
        ts.open((dir / "time_series.csv").string());
        ts.sample(sim);
    }
    std::size_t n_snapshots = 0;
    auto snapshot = [&](const std::string& stem, bool listed) {
        if (out.vtk) {
            write_vtk_particles((dir / (stem + ".vtk")).string(), sim.particles, sim.time());
            if (listed) sum.files.push_back(stem + ".vtk");
            if (scene.bonds) {
                write_vtk_bonds((dir / (stem + "_bonds.vtk")).string(), sim.particles, sim.domain, *scene.bonds, sim.time());
                if (listed) sum.files.push_back(stem + "_bonds.vtk");
            }
        }
        if (out.csv) {
            write_csv_particles((dir / (stem + ".csv")).string(), sim.particles, sim.materials);
            if (listed) sum.files.push_back(stem + ".csv");
        }
        if (!listed) ++n_snapshots;
    };
    if (out.snapshot_every > 0) snapshot("snapshots/particles_" + step_tag(sim.steps()), false);

    nlohmann::json stages_json = nlohmann::json::array();
    const std::uint64_t total = plan.total_steps();
    std::uint64_t done = 0;
    Progress progress(o.progress, o.progress_interval_s);
    progress.start_stage("run");
    const auto ts_every = static_cast<std::uint64_t>(out.time_series_every);
    const auto snap_every = static_cast<std::uint64_t>(out.snapshot_every);
    try {
    for (stage_index = 0; stage_index < plan.stages.size(); ++stage_index) {
        const StagePlan& st = plan.stages[stage_index];
        const double t0 = sim.time();
        const auto w0 = Clock::now();
        for (std::uint64_t k = 0; k < st.steps; ++k) {
            sim.step();
            ++done;
            const std::uint64_t n = sim.steps();
            const bool ts_due = ts_every > 0 && (n % ts_every == 0 || k + 1 == st.steps);
            if (ts_due) {
                check_finite(sim);
                ts.sample(sim);
            }
            if (snap_every > 0 && n % snap_every == 0) {
                check_finite(sim);
                snapshot("snapshots/particles_" + step_tag(n), false);
            }
            if ((k & 63u) == 0 && progress.due())
                progress.update(n, sim.time(), static_cast<double>(done) / static_cast<double>(std::max<std::uint64_t>(total, 1)),
                                "stage '" + st.name + "' (" + std::to_string(stage_index + 1) + "/" +
                                    std::to_string(plan.stages.size()) + "): step " + std::to_string(k + 1) + "/" +
                                    std::to_string(st.steps));
        }
        check_finite(sim);
        const double wall = std::chrono::duration<double>(Clock::now() - w0).count();
        say("stage '" + st.name + "': " + std::to_string(st.steps) + " steps, t = " + fmt(t0) + " -> " +
            fmt(sim.time()) + " s, KE = " + fmt(sim.particles.kinetic_energy()) + " J, contacts = " +
            std::to_string(sim.contacts()) + ", " + fmt(wall, 3) + " s wall clock");
        stages_json.push_back({{"name", st.name},
                               {"steps", st.steps},
                               {"start_time_s", t0},
                               {"end_time_s", sim.time()},
                               {"kinetic_energy_J", sim.particles.kinetic_energy()},
                               {"wall_clock_s", wall}});
    }
    } catch (const std::exception& e) {
        // keep what the run said so far, with the reason it stopped
        mark_failed(e.what());
        throw;
    }
    stage_index = plan.stages.empty() ? 0 : plan.stages.size() - 1;

    try {  // the final outputs: a write that fails (a full disk) marks the run failed
    if (ts.is_open()) {
        ts.close();
        sum.files.push_back("time_series.csv");
    }
    snapshot("particles_final", true);
    if (scene.bonds) {
        write_csv_break_events((dir / "bond_breaks.csv").string(), *scene.bonds);
        sum.files.push_back("bond_breaks.csv");
    }

    sum.steps = sim.steps();
    sum.time = sim.time();
    sum.kinetic_energy = sim.particles.kinetic_energy();
    sum.max_speed = sim.particles.max_speed();
    sum.contacts = sim.contacts();
    sum.rebuilds = sim.rebuilds();
    sum.wall_seconds = std::chrono::duration<double>(Clock::now() - t_start).count();
    say("done: " + std::to_string(sum.steps) + " steps, t = " + fmt(sum.time) + " s, KE = " + fmt(sum.kinetic_energy) +
        " J, max speed = " + fmt(sum.max_speed) + " m/s, " + std::to_string(sum.rebuilds) + " neighbour rebuilds, " +
        fmt(sum.wall_seconds, 3) + " s wall clock");

    nlohmann::json bonds_json = nullptr;
    if (scene.bonds) {
        const BondCounts b = scene.bonds->counts();
        say("bonds: " + std::to_string(b.total) + " installed, " + std::to_string(b.intact) + " intact at the end, " +
            std::to_string(b.broken) + " broken (" + std::to_string(b.broken_tension) + " in tension, " +
            std::to_string(b.broken_shear) + " in shear, " + std::to_string(b.broken_compression) +
            " in compression)");
        if (b.total == 0) {
            warnings.push_back("bonds were asked for (/bonds) but none was installed: no pair was within the "
                               "install gap at the bond time; the run is cohesionless");
            say("warning: " + warnings.back());
        }
        bonds_json = {{"bonds_installed", b.total},       {"bonds_intact_at_end", b.intact},
                      {"bonds_broken", b.broken},         {"bonds_broken_tension", b.broken_tension},
                      {"bonds_broken_shear", b.broken_shear}, {"bonds_broken_compression", b.broken_compression}};
    }
    sum.files.push_back("run.log");
    sum.files.push_back("run.json");
    nlohmann::json summary = run_json(scene, sum, stages_json, n_snapshots);
    summary["status"] = "ok";
    summary["bonds"] = bonds_json;
    summary["warnings"] = warnings;
    const HealthReport& h = sim.health_report();
    summary["checks"] = {{"count", h.checks},
                         {"every_steps", sim.health.every},
                         {"speed_bound_m_per_s", h.speed_bound},
                         {"largest_speed_over_bound", h.largest_speed_ratio},
                         {"largest_overlap_over_limit", h.largest_overlap_ratio},
                         {"largest_energy_over_bound", h.largest_energy_ratio},
                         {"initial_overlap_fraction", h.initial_overlap_fraction}};
    write_text_atomic((dir / "run.log").string(), log);
    write_text_atomic((dir / "run.json").string(), summary.dump(2) + "\n");
    } catch (const std::exception& e) {
        mark_failed(e.what());
        throw;
    }
    std::error_code ec;
    fs::remove(dir / "FAILED", ec);  // of an earlier run into this directory
    return sum;
}

}  // namespace shearlab
