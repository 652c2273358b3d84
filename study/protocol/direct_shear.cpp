#include "study/protocol/direct_shear.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <limits>
#include <memory>
#include <stdexcept>

#include "core/exec/parallel.hpp"
#include "core/health.hpp"
#include "study/io/bond_output.hpp"
#include "study/io/bond_parameters.hpp"
#include "study/io/json_reader.hpp"
#include "study/io/output.hpp"
#include "study/io/progress.hpp"
#include "study/protocol/shear_frames.hpp"

namespace shearlab {

void write_curve_csv(const std::string& path, const std::vector<CurvePoint>& curve) {
    AtomicFile f(path);
    f.stream() << "shear_displacement_mm,shear_force_N,normal_force_N,vertical_displacement_mm,bonds_intact,"
                  "bonds_broken,time_s,lid_shear_force_N,lower_ring_force_N,particles_lost,ring_shear_force_N,"
                  "bottom_shear_force_N,lid_tilt_moment_N_m,lid_tilt_deg\n";
    char buf[440];
    for (const CurvePoint& p : curve) {
        std::snprintf(buf, sizeof buf, "%.6f,%.6g,%.6g,%.6f,%zu,%zu,%.7g,%.6g,%.6g,%zu,%.6g,%.6g,%.6g,%.6g\n",
                      p.displacement * 1e3, p.shear_force, p.normal_force, p.lid_displacement * 1e3, p.bonds_intact,
                      p.bonds_broken, p.time, p.lid_shear_force, p.lower_ring_force, p.lost, p.ring_shear_force,
                      p.bottom_shear_force, p.lid_tilt_moment, p.lid_tilt * (180.0 / k_pi));
        f.stream() << buf;
    }
    f.commit();
}

namespace {

// Warnings of a finished run (summary.json "warnings" and stderr): where the
// curve is not the test the case asked for.
//   the lid force's interval means off the normal load by more than 5 % (the
//     servo holds the default case within 0.5 %, and the servo test asks 2 %);
//   a time step above half the Rayleigh step (DEM practice is 0.1-0.3; the
//     run refuses a step above the Rayleigh step itself);
//   an overlap above 0.65 of the smaller radius (Hertz theory is a
//     small-strain contact, and the health check stops the run at one radius;
//     the largest overlap of a run is one pair at one instant, and the default
//     case reaches 0.42-0.52 of the radius over seeds 1-4);
//   the lid at its velocity cap (within 1 %) in more than 1 % of the shear
//     steps (it could not follow the sample);
//   any particle that left the box (the sample the curve measures lost it);
//   90 % of the bonds or more broken before the shearing (the curve is
//     nearly that of a cohesionless sample);
//   more than half of the bonds wider than the smaller sphere they join (a
//     parallel bond's radius is at most that sphere's, Potyondy and Cundall
//     2004; a sweep of the radius past the smallest spheres makes a few);
//   bonds whose largest stress stayed below 1e-3 of the sample's normal
//     stress (too soft to carry anything: the curve is a cohesionless one).
constexpr double k_warn_load_deviation = 0.05;
constexpr double k_warn_broken_before_shear = 0.9;
constexpr double k_warn_idle_bond_stress = 1e-3;
constexpr double k_warn_wide_bond_share = 0.5;
constexpr double k_warn_rayleigh_fraction = 0.5;
constexpr double k_warn_overlap = 0.65;
constexpr double k_warn_capped_share = 0.01;

// The wall forces of the last force evaluation (N; horizontal ones along the
// shear direction x): the upper ring's and the lid's resistance to the shear
// motion, the x force on the lower ring and on the bottom plate, the upward
// force on the lid, and the lid's moment about its centre line along y (N m).
struct WallForces {
    double ring = 0.0, lid = 0.0, lower = 0.0, bottom = 0.0, normal = 0.0, lid_moment = 0.0;
    static WallForces of(const ShearBox& box, const Simulation& s) {
        const Wall& lid_wall = s.walls[static_cast<std::size_t>(box.lid())];
        return {box.shear_force(s),
                box.lid_shear_force(s),
                box.lower_shear_force(s),
                s.walls[static_cast<std::size_t>(box.bottom())].force.x(),
                box.normal_force(s),
                lid_wall.torque.y()};
    }
    WallForces& operator+=(const WallForces& o) {
        ring += o.ring;
        lid += o.lid;
        lower += o.lower;
        bottom += o.bottom;
        normal += o.normal;
        lid_moment += o.lid_moment;
        return *this;
    }
    [[nodiscard]] WallForces scaled(double k) const {
        return {ring * k, lid * k, lower * k, bottom * k, normal * k, lid_moment * k};
    }
};

// Sums of WallForces over the steps of an interval, for its means.
struct IntervalSums {
    WallForces sum;
    long samples = 0;
    void add(const WallForces& f) {
        sum += f;
        ++samples;
    }
    void reset() { *this = IntervalSums{}; }
    [[nodiscard]] WallForces mean() const { return sum.scaled(1.0 / static_cast<double>(std::max(1L, samples))); }
};

// Per-step state shared by the servo controller and the recorder.
struct LoadState {
    ServoController servo;
    TiltServo tilt;  // freedom 0: the lid stays level
    double target = 0.0;
    bool servo_on = false;
    // while loading: the cap is fast_velocity until the lid force reaches
    // fast_fraction of the target, then the loading's own (slow_velocity)
    bool loading = false, fast_done = false;
    // shear stage: steps, and steps with the lid at its velocity cap
    std::uint64_t shear_steps = 0, capped_steps = 0;
    double fast_velocity = 0.0, fast_fraction = 0.0, slow_velocity = 0.0, approach_velocity = 0.0;
    // interval sums of the wall forces (read at the start of each step: the
    // forces of the step before)
    IntervalSums interval;
};

// Where the load cell's force acts, from the contacts of one step: the x
// force of the sample on the upper ring (its resistance, N) split by the half
// of the ring (rear: behind the ring's centre, the face that pushes the
// sample; front: ahead of it, the leading face) and by the part of the wall
// (side: the inner face, contact normal within 60 degrees of horizontal; rim:
// the ring's bottom end face and edge, which ride over the lower half as the
// offset opens), and the lid's share. The x force of the sample on the lower
// ring is split the same way (its centre at x = 0; its rim is the top end face
// and edge, under the upper half at the front as the offset opens).
struct BoundarySplit {
    double displacement = 0.0;  // m
    double rear_side = 0.0, front_side = 0.0, rear_rim = 0.0, front_rim = 0.0, lid = 0.0;
    double lower_rear_side = 0.0, lower_front_side = 0.0, lower_rear_rim = 0.0, lower_front_rim = 0.0;
    [[nodiscard]] double total() const { return rear_side + front_side + rear_rim + front_rim + lid; }
    [[nodiscard]] double lower_total() const {
        return lower_rear_side + lower_front_side + lower_rear_rim + lower_front_rim;
    }
};

// Needs the contacts of the last step recorded (record_contacts).
BoundarySplit boundary_split(const Simulation& sim, const ShearBox& box) {
    BoundarySplit b;
    b.displacement = box.offset(sim);
    std::vector<char> part(sim.walls.size(), 0);  // 1 upper ring, 2 lower ring
    for (int w : box.upper_walls()) part[static_cast<std::size_t>(w)] = 1;
    for (int w : box.lower_walls()) part[static_cast<std::size_t>(w)] = 2;
    const double centre = box.offset(sim);  // the ring's centre sits at x = offset
    sim.contact_model().for_each_contact(sim.pair_list(), [&](const ContactRecord& r) {
        if (r.j >= 0) return;
        const auto w = static_cast<std::size_t>(-1 - r.j);
        const double fx = r.force_on_i.x();  // the wall's resistance gains what pushes the particle along +x
        if (static_cast<int>(w) == box.lid()) {
            b.lid += fx;
            return;
        }
        if (!part[w]) return;
        const auto i = static_cast<std::size_t>(r.i);
        double dist = 0.0;
        Vec3 n = Vec3::UnitX();
        (void)sim.walls[w].closest(sim.particles.x[i], sim.particles.radius[i], dist, n);
        const bool rim = std::abs(n.z()) > 0.5;
        if (part[w] == 1) {
            const bool front = sim.particles.x[i].x() > centre;
            (rim ? (front ? b.front_rim : b.rear_rim) : (front ? b.front_side : b.rear_side)) += fx;
        } else {  // the lower ring: the x force the sample exerts on it
            const bool front = sim.particles.x[i].x() > 0.0;
            (rim ? (front ? b.lower_front_rim : b.lower_rear_rim) : (front ? b.lower_front_side : b.lower_rear_side)) -=
                fx;
        }
    });
    return b;
}

void write_boundary_csv(const std::string& path, const std::vector<BoundarySplit>& rows) {
    AtomicFile f(path);
    f.stream() << "shear_displacement_mm,ring_rear_side_N,ring_front_side_N,ring_rear_rim_N,ring_front_rim_N,lid_N,"
                  "total_N,lower_rear_side_N,lower_front_side_N,lower_rear_rim_N,lower_front_rim_N,lower_total_N\n";
    char buf[384];
    for (const BoundarySplit& b : rows) {
        std::snprintf(buf, sizeof buf, "%.6f,%.6g,%.6g,%.6g,%.6g,%.6g,%.6g,%.6g,%.6g,%.6g,%.6g,%.6g\n",
                      b.displacement * 1e3, b.rear_side, b.front_side, b.rear_rim, b.front_rim, b.lid, b.total(),
                      b.lower_rear_side, b.lower_front_side, b.lower_rear_rim, b.lower_front_rim, b.lower_total());
        f.stream() << buf;
    }
    f.commit();
}

// The boundaries from `from` m of displacement on (LateBoundary).
LateBoundary late_boundary(const std::vector<BoundarySplit>& rows, const std::vector<CurvePoint>& curve, double from) {
    BoundarySplit m;
    std::size_t n = 0;
    for (const BoundarySplit& b : rows)
        if (b.displacement >= from) {
            m.rear_side += b.rear_side;
            m.front_side += b.front_side;
            m.rear_rim += b.rear_rim;
            m.front_rim += b.front_rim;
            m.lid += b.lid;
            m.lower_rear_side += b.lower_rear_side;
            m.lower_front_side += b.lower_front_side;
            m.lower_rear_rim += b.lower_rear_rim;
            m.lower_front_rim += b.lower_front_rim;
            ++n;
        }
    double moment = 0.0, normal = 0.0;
    std::size_t nc = 0;
    for (const CurvePoint& p : curve)
        if (p.displacement >= from) {
            moment += p.lid_tilt_moment;
            normal += p.normal_force;
            ++nc;
        }
    LateBoundary j;
    j.from_m = from;
    j.records = n;
    if (n == 0 || nc == 0) return j;
    const double nan = std::nan("");
    const double t = m.total();
    auto share = [&](double x) { return t != 0.0 ? x / t : nan; };
    j.mean_total_N = t / static_cast<double>(n);
    j.share_ring_rear_side = share(m.rear_side);
    j.share_ring_front_side = share(m.front_side);
    j.share_ring_rear_rim = share(m.rear_rim);
    j.share_ring_front_rim = share(m.front_rim);
    j.share_lid = share(m.lid);
    const double tl = m.lower_total();
    auto lower_share = [&](double x) { return tl != 0.0 ? x / tl : nan; };
    j.mean_lower_total_N = tl / static_cast<double>(n);
    j.lower_share_rear_side = lower_share(m.lower_rear_side);
    j.lower_share_front_side = lower_share(m.lower_front_side);
    j.lower_share_rear_rim = lower_share(m.lower_rear_rim);
    j.lower_share_front_rim = lower_share(m.lower_front_rim);
    j.lid_tilt_moment_N_m = moment / static_cast<double>(nc);
    j.lid_normal_eccentricity_m = normal != 0.0 ? -moment / normal : nan;
    return j;
}

double interp_at(const std::vector<CurvePoint>& c, double x) {
    for (std::size_t i = 1; i < c.size(); ++i)
        if (c[i].displacement >= x) {
            const double t = (x - c[i - 1].displacement) / (c[i].displacement - c[i - 1].displacement);
            return c[i - 1].shear_force + t * (c[i].shear_force - c[i - 1].shear_force);
        }
    return std::nan("");
}

nlohmann::json finite_or_null(double x) { return std::isfinite(x) ? nlohmann::json(x) : nlohmann::json(nullptr); }

// One run: the case, its box and simulation, and what the stages share. It
// stays where it is built (the servo controller holds references into it).
struct ShearRun {
    const ShearCase& c;
    ShearBox box;
    Simulation sim;
    double top;                // m, the settled sample's top
    double rmax;               // m, the largest radius
    double sample_mass = 0.0;  // kg, for the horizontal momentum bound of the force balance
    std::size_t packing_count = 0;
    TimeStepReport time_step;  // as the run starts
    std::size_t lost = 0;      // particles that left the box (removed and counted)
    std::shared_ptr<BondModel> bonds;
    std::shared_ptr<LoadState> load = std::make_shared<LoadState>();

    ShearRun(const ShearCase& c_, double top_, double rmax_)
        : c(c_), sim(make_box_simulation(c_, box, top_ + 2.0 * rmax_)), top(top_), rmax(rmax_) {}
    ShearRun(const ShearRun&) = delete;
    ShearRun& operator=(const ShearRun&) = delete;

    void remove_lost_particles() { lost += remove_lost(sim, box, 2.0 * rmax); }
    [[nodiscard]] std::size_t active() const {
        return static_cast<std::size_t>(std::count(sim.particles.active.begin(), sim.particles.active.end(), 1));
    }
};

// The settled sample must fit under the top of the upper ring and reach one
// particle diameter above the shear plane.
void check_sample_height(const ShearCase& c, double top, double rmax) {
    const double box_top = c.box.ring_height + c.box.gap + c.box.upper_ring_height;
    if (top > box_top)
        throw std::runtime_error(c.file + ": /sample: the settled sample (top " + format_number(top * 1e3, 6) +
                                 " mm) does not fit in the box (top of the upper ring " + format_number(box_top * 1e3, 6) +
                                 " mm); lower /sample/height or /sample/count by " +
                                 format_number((top - box_top) * 1e3, 3) +
                                 " mm of bed or more, or raise /box/upper_ring_height");
    if (top < c.box.ring_height + c.box.gap + 2.0 * rmax)
        throw std::runtime_error(c.file + ": /sample: the settled sample (top " + format_number(top * 1e3, 6) +
                                 " mm) does not reach one particle diameter above the shear plane; raise /sample/height or /sample/count");
}

// Stage 2 starts: the packing's spheres at rest, with the run's own material.
std::unique_ptr<ShearRun> place_sample(const ShearCase& c, const std::vector<SphereRow>& rows) {
    double top = 0.0, rmax = 0.0;
    for (const SphereRow& r : rows) {
        top = std::max(top, r.x.z() + r.radius);
        rmax = std::max(rmax, r.radius);
    }
    check_sample_height(c, top, rmax);
    auto run = std::make_unique<ShearRun>(c, top, rmax);
    Simulation& sim = run->sim;
    sim.particles.reserve(rows.size());
    for (const SphereRow& r : rows) sim.particles.add(r.id, 0, r.radius, c.material.density, r.x);
    for (const double m : sim.particles.mass) run->sample_mass += m;
    run->packing_count = rows.size();
    set_case_time_step(sim, c, c.protocol.time_step, "shear test's");
    // neighbours close in memory (and a thread's block compact in space):
    // the packing's rows come in deposition order
    sim.sort_particles_spatially();
    sim.initialize();
    run->time_step = sim.time_step_report();
    return run;
}

// Stage 2: re-equilibrate for reequilibrate_time.
void reequilibrate(ShearRun& run, Progress& progress) {
    Simulation& sim = run.sim;
    progress.start_stage("re-equilibrate");
    const auto n_eq = static_cast<std::uint64_t>(std::llround(run.c.protocol.reequilibrate_time / sim.dt()));
    // in runs of 256 steps (one team of threads each), the lost particles
    // removed after every run and the progress every fourth
    for (std::uint64_t s = 0; s < n_eq;) {
        if ((s & 1023) == 0)
            progress.update(sim.steps(), sim.time(), static_cast<double>(s) / static_cast<double>(n_eq), "");
        const std::uint64_t n = std::min<std::uint64_t>(256, n_eq - s);
        sim.run(n);
        s += n;
        if (n == 256) run.remove_lost_particles();
    }
    progress.finish_stage("max speed " + format_number(sim.particles.max_speed() * 1e3, 6) + " mm/s");
}

// Stage 3: the parallel bonds between the particles in contact now.
void install_bonds(ShearRun& run) {
    if (!run.c.bonded) return;
    Simulation& sim = run.sim;
    run.bonds = make_bond_model(run.c.bonds, sim.materials);
    // installed now, to check their springs before the run goes on; the
    // first step's controller (attach_bonds) sees the same positions and
    // finds no pair left to bond
    run.bonds->install(sim.particles, sim.domain, sim.time());
    check_bond_time_step(run.c, *run.bonds, sim.particles, sim.dt());
    attach_bonds(sim, run.bonds, sim.time());
}

// Stage 4: the lid comes down under the servo until its force has stayed
// within load_tolerance of the target for load_hold_time. Installs the
// controller that drives the servo and sums the wall forces of every step for
// the records. Returns the wall forces over the hold window (the steps since
// the lid force last left the tolerance band): the loaded state.
IntervalSums load_sample(ShearRun& run, Progress& progress) {
    const ShearCase& c = run.c;
    Simulation& sim = run.sim;
    ShearBox& box = run.box;
    auto st = run.load;
    st->servo = c.protocol.servo;
    st->servo.max_velocity = c.protocol.load_max_velocity;  // the shear stage restores the servo's own
    st->target = c.protocol.normal_load;
    st->loading = true;
    st->slow_velocity = c.protocol.load_max_velocity;
    st->fast_velocity = std::max(c.protocol.load_fast_velocity, c.protocol.load_max_velocity);
    st->fast_fraction = c.protocol.load_fast_fraction;
    st->approach_velocity = st->servo.approach_velocity;
    st->tilt.freedom = c.box.lid_tilt;
    st->tilt.max_tilt = c.box.lid_max_tilt;
    st->tilt.gain = c.protocol.servo.gain;
    st->tilt.alpha = c.protocol.servo.alpha;
    // the lid's edge moves no faster than the servo's cap
    st->tilt.max_rate = c.protocol.servo.max_velocity / (0.5 * c.box.width);
    const double dt = sim.dt();
    sim.add_controller([st, &box, dt](Simulation& s) {
        st->interval.add(WallForces::of(box, s));
        if (st->servo_on) {
            const double F = box.normal_force(s);
            if (st->loading) {
                if (!(F < st->fast_fraction * st->target)) st->fast_done = true;
                st->servo.max_velocity = st->fast_done ? st->slow_velocity : st->fast_velocity;
                // between touches of the loose top the lid moves on at the
                // fast cap too, not at the servo's slow approach speed
                st->servo.approach_velocity =
                    st->fast_done ? st->approach_velocity : std::max(st->approach_velocity, st->fast_velocity);
            }
            const double v = st->servo.step(F, st->target, box.lid_stiffness(s), dt);
            if (!st->loading) {
                ++st->shear_steps;
                if (std::abs(v) >= 0.99 * st->servo.max_velocity) ++st->capped_steps;  // the filter nears the cap, never reaches it
            }
            box.set_lid_velocity(s, -v);
            if (st->tilt.freedom > 0.0)
                box.set_lid_tilt_rate(s, st->tilt.step(box.lid_tilt_moment(s), box.lid_tilt(s),
                                                       box.lid_rotational_stiffness(s), dt));
        }
    });
    const double lid_start = top_of(sim.particles);  // touching the highest sphere
    sim.walls[static_cast<std::size_t>(box.lid())].origin.z() = lid_start;
    sim.rebuild();

    progress.start_stage("load");
    st->servo_on = true;
    const double F0 = c.protocol.normal_load;
    double held = 0.0;
    IntervalSums hold;
    const double t_load0 = sim.time();
    bool loaded = false;
    // After every step (Simulation::run's observer, on one thread): the hold
    // window, the stop when the lid force has held, and a stop every 256
    // steps for the lost particles and the progress, which run between runs.
    double F = box.normal_force(sim);
    const auto after = [&](Simulation& s) {
        F = box.normal_force(s);
        if (std::abs(F - F0) < c.protocol.load_tolerance * F0) {
            held += dt;
            hold.add(WallForces::of(box, s));
        } else {
            held = 0.0;
            hold.reset();
        }
        if (held >= c.protocol.load_hold_time) loaded = true;
        return loaded || (s.steps() & 255) == 0 || !(s.time() - t_load0 < c.protocol.load_max_time);
    };
    while (!loaded && sim.time() - t_load0 < c.protocol.load_max_time) {
        (void)sim.run(std::numeric_limits<std::uint64_t>::max(), after);
        if ((sim.steps() & 255) == 0) run.remove_lost_particles();
        if ((sim.steps() & 1023) == 0) {
            char d[96];
            std::snprintf(d, sizeof d, "lid force %.1f N (target %.1f N)", F, F0);
            progress.update(sim.steps(), sim.time(), (sim.time() - t_load0) / c.protocol.load_max_time, d);
        }
    }
    if (!loaded)
        throw std::runtime_error(c.file + ": /protocol/load_max_time: the lid force did not settle within " +
                                 format_number(c.protocol.load_tolerance * 100, 6) + " % of " + format_number(F0, 6) +
                                 " N in " + format_number(c.protocol.load_max_time, 6) + " s (last " +
                                 format_number(box.normal_force(sim), 6) + " N); raise load_max_time or check the servo");
    progress.finish_stage("lid force " + format_number(box.normal_force(sim), 6) + " N at height " +
                          format_number(box.lid_height(sim) * 1e3, 6) + " mm");
    return hold;
}

// What the shear stage recorded.
struct ShearRecords {
    std::vector<CurvePoint> curve;
    std::vector<BoundarySplit> boundary;  // one per record after point 0
    double lid_ref = 0.0;                 // m, the lid's height when shearing starts
    double max_deviation = 0.0;           // largest |F - F0| / F0 of the interval means
    std::uint64_t first_step = 0;         // the step count when shearing starts
};

// One record of the curve from the interval sums.
CurvePoint curve_point(ShearRun& run, const IntervalSums& sums, double lid_ref, double t0) {
    const Simulation& sim = run.sim;
    CurvePoint p;
    p.displacement = run.box.offset(sim);
    const WallForces m = sums.mean();
    // the load cell holds the upper ring, and the lid sits in the ring and
    // rides with it: the cell measures both (docs/shear_protocol.md)
    p.shear_force = m.ring + m.lid;
    p.ring_shear_force = m.ring;
    p.lid_shear_force = m.lid;
    p.lower_ring_force = m.lower;
    p.bottom_shear_force = m.bottom;
    p.normal_force = m.normal;
    p.lid_tilt_moment = m.lid_moment;
    p.lid_tilt = run.box.lid_tilt(sim);
    p.lid_displacement = run.box.lid_height(sim) - lid_ref;
    if (run.bonds) {
        p.bonds_intact = run.bonds->counts().intact;
        p.bonds_broken = run.bonds->counts().broken;
    }
    p.lost = run.lost;
    p.active = run.active();
    p.time = sim.time() - t0;
    return p;
}

// Stage 5: the upper ring (and the lid with it) moves along +x at
// shear_speed to max_displacement; every record_every of displacement, the
// interval means of the wall forces, and the boundary split of the interval's
// last step. Point 0 is the loaded state (`hold`).
ShearRecords shear_sample(ShearRun& run, const IntervalSums& hold, const ShearRunOptions& o, ShearFrames& frames,
                          Progress& progress) {
    const ShearCase& c = run.c;
    Simulation& sim = run.sim;
    ShearBox& box = run.box;
    const double dt = sim.dt();
    const double F0 = c.protocol.normal_load;
    ShearRecords rec;
    run.load->loading = false;
    run.load->servo.approach_velocity = run.load->approach_velocity;
    run.load->servo.max_velocity = c.protocol.shear_lid_max_velocity;  // the loading's cap ends here
    rec.lid_ref = box.lid_height(sim);
    box.set_shear_velocity(sim, c.protocol.shear_speed);
    if (o.shear_parallel_threshold) sim.parallel_threshold = *o.shear_parallel_threshold;
    progress.start_stage("shear");
    const auto steps_per_record =
        static_cast<std::uint64_t>(std::max(1.0, std::round(c.protocol.record_every / (c.protocol.shear_speed * dt))));
    const auto n_records =
        static_cast<std::uint64_t>(std::llround(c.protocol.max_displacement / c.protocol.record_every));
    rec.first_step = sim.steps();
    const double t_shear0 = sim.time();
    rec.curve.push_back(curve_point(run, hold, rec.lid_ref, t_shear0));
    frames.record(sim, run.bonds.get(), rec.curve.back().displacement, rec.curve.back().shear_force);
    for (std::uint64_t r = 0; r < n_records; ++r) {
        run.load->interval.reset();
        // the interval's last step with its contacts kept, for the boundary
        // split (the same arithmetic: run(n) is n steps, bit for bit)
        sim.run(steps_per_record - 1);
        sim.contact_model().record_contacts(true);
        sim.step();
        rec.boundary.push_back(boundary_split(sim, box));
        sim.contact_model().record_contacts(false);
        // particles that left the box are removed and counted
        const double off = box.offset(sim);
        run.remove_lost_particles();
        rec.curve.push_back(curve_point(run, run.load->interval, rec.lid_ref, t_shear0));
        rec.max_deviation = std::max(rec.max_deviation, std::abs(rec.curve.back().normal_force - F0) / F0);
        frames.record(sim, run.bonds.get(), rec.curve.back().displacement, rec.curve.back().shear_force);
        char d[128];
        std::snprintf(d, sizeof d, "shear %.2f / %.2f mm  force %.1f N", off * 1e3, c.protocol.max_displacement * 1e3,
                      rec.curve.back().shear_force);
        progress.update(sim.steps(), sim.time(), static_cast<double>(r + 1) / static_cast<double>(n_records), d);
    }
    progress.finish_stage(std::to_string(rec.curve.size()) + " points");
    return rec;
}

// The run's summary from its records.
ShearSummary summarise(const ShearRun& run, const ShearRecords& rec, const ShearRunOptions& o) {
    const ShearCase& c = run.c;
    const Simulation& sim = run.sim;
    const std::vector<CurvePoint>& curve = rec.curve;
    ShearSummary s;
    std::size_t ipk = 0;
    for (std::size_t i = 0; i < curve.size(); ++i)
        if (curve[i].shear_force > curve[ipk].shear_force) ipk = i;
    s.raw_peak_force_N = curve[ipk].shear_force;
    s.displacement_at_raw_peak_m = curve[ipk].displacement;
    s.initial_gradient_range_m = std::min(5e-4, c.protocol.max_displacement);
    s.initial_gradient_N_per_m =
        (interp_at(curve, s.initial_gradient_range_m) - curve.front().shear_force) / s.initial_gradient_range_m;
    s.force_at_10mm_N = interp_at(curve, 0.010);
    s.final_vertical_displacement_m = curve.back().lid_displacement;
    s.normal_force_target_N = c.protocol.normal_load;
    s.normal_force_max_deviation = rec.max_deviation;
    s.particles = sim.particles.size();
    s.sample_mass_kg = run.sample_mass;
    s.particles_lost = run.lost;
    s.particles_in_packing = run.packing_count;
    s.particles_active_at_end = run.active();
    s.warnings = c.warnings;
    const auto warn = [&](std::string w) {
        if (!o.quiet) std::fprintf(stderr, "warning: %s\n", w.c_str());
        s.warnings.push_back(std::move(w));
    };
    if (run.bonds) {
        s.bonds = run.bonds->counts();
        if (s.bonds.total == 0)
            warn("the case is bonded but no bond was installed: no pair of particles was within the install gap "
                 "(/bond) after re-equilibration; the curve is that of a cohesionless sample");
        else if (curve.front().bonds_intact == 0)
            warn("every one of the " + std::to_string(s.bonds.total) +
                 " bonds broke before the shearing (under the normal load): the curve is that of a cohesionless "
                 "sample; raise /bond/normal_strength and /bond/shear_strength, or lower /protocol/normal_load");
        else if (static_cast<double>(curve.front().bonds_broken) >=
                 k_warn_broken_before_shear * static_cast<double>(s.bonds.total))
            warn(std::to_string(curve.front().bonds_broken) + " of the " + std::to_string(s.bonds.total) +
                 " bonds broke before the shearing (under the normal load): the curve is nearly that of a "
                 "cohesionless sample; raise /bond/normal_strength and /bond/shear_strength, or lower "
                 "/protocol/normal_load");
        if (s.bonds.total > 0) {
            const BondList& bl = run.bonds->bonds();
            std::size_t wide = 0;
            double widest = 0.0;
            for (std::size_t b = 0; b < bl.size(); ++b) {
                const double r_small = std::min(sim.particles.radius[static_cast<std::size_t>(bl.i[b])],
                                                sim.particles.radius[static_cast<std::size_t>(bl.j[b])]);
                if (bl.section[b].radius > r_small * (1.0 + 1e-12)) {
                    ++wide;
                    widest = std::max(widest, bl.section[b].radius / r_small);
                }
            }
            // most of them: a sweep of the bond radius past the smallest
            // spheres (METHOD.md's) makes a few, and is meant to
            if (static_cast<double>(wide) > k_warn_wide_bond_share * static_cast<double>(bl.size()))
                warn(std::to_string(wide) + " of the " + std::to_string(s.bonds.total) +
                     " bonds are wider than the smaller sphere they join (up to " + format_number(widest, 3) +
                     " times its radius): a parallel bond's radius is at most that sphere's; lower /bond/radius "
                     "(or /bond/radius_scale to at most 1)");
            const double sigma_n = c.protocol.normal_load / run.box.area();
            const double carried = std::max(run.bonds->peak_tensile_stress(), run.bonds->peak_shear_stress());
            if (carried < k_warn_idle_bond_stress * sigma_n)
                warn("the bonds carried at most " + format_number(carried, 3) + " Pa, below " +
                     format_number(k_warn_idle_bond_stress, 2) + " of the sample's normal stress (" +
                     format_number(sigma_n, 4) +
                     " Pa): too soft to take part, the curve is that of a cohesionless sample; raise "
                     "/bond/normal_stiffness and /bond/shear_stiffness");
        }
    }
    if (run.lost > 0)
        warn(std::to_string(run.lost) + " of the " + std::to_string(run.packing_count) +
             " particles left the box and were removed (" +
             format_number(100.0 * static_cast<double>(run.lost) / static_cast<double>(std::max<std::size_t>(1, run.packing_count)), 3) +
             " %): the curve is that of a sample that lost them; check /box/gap against the smallest particle and "
             "/box/wall_thickness against /protocol/max_displacement");
    s.checks = sim.health_report();
    s.steps = sim.steps();
    s.shear_steps = sim.steps() - rec.first_step;
    s.time_step = run.time_step;
    s.sample_top_before_load_m = run.top;
    s.lid_height_at_shear_start_m = rec.lid_ref;
    s.threads = o.threads;
    // A sample squashed below the shear plane (very soft particles under a
    // high load) leaves the upper ring empty: the curve then measures only
    // lid friction, not the shear strength of the sample.
    double lid_min = rec.lid_ref;
    for (const CurvePoint& p : curve) lid_min = std::min(lid_min, rec.lid_ref + p.lid_displacement);
    s.lowest_lid_height_m = lid_min;
    if (lid_min <= run.box.shear_plane())
        warn("the lid came down to " + format_number(lid_min * 1e3, 4) + " mm, at or below the shear plane (" +
             format_number(run.box.shear_plane() * 1e3, 4) +
             " mm): the sample does not reach into the upper ring, so the shear force is not the sample's shear "
             "resistance");
    // The servo did not hold the normal load: the test ran at another stress.
    if (rec.max_deviation > k_warn_load_deviation)
        warn("the lid force departed from the normal load of " + format_number(c.protocol.normal_load, 6) +
             " N by up to " + format_number(100.0 * rec.max_deviation, 3) + " % (interval means; at most " +
             format_number(100.0 * k_warn_load_deviation, 2) +
             " % expected): the curve is not one at a constant normal load; lower /protocol/shear_speed");
    // The lid could not follow the sample: held at its cap, it held the
    // sample down (or let it go) whatever the load.
    if (run.load->shear_steps > 0 &&
        static_cast<double>(run.load->capped_steps) > k_warn_capped_share * static_cast<double>(run.load->shear_steps))
        warn("the lid moved at its velocity cap of " + format_number(c.protocol.shear_lid_max_velocity, 4) + " m/s in " +
             format_number(100.0 * static_cast<double>(run.load->capped_steps) /
                               static_cast<double>(run.load->shear_steps), 3) +
             " % of the shear steps: it could not follow the sample's dilation or compaction, so the normal load was "
             "not held; raise /protocol/servo/max_velocity or lower /protocol/shear_speed");
    if (run.time_step.fraction > k_warn_rayleigh_fraction)
        warn("the time step " + format_number(run.time_step.dt, 4) + " s is " +
             format_number(run.time_step.fraction, 3) + " of the Rayleigh step of the smallest sphere (" +
             format_number(run.time_step.rayleigh, 4) + " s); above " + format_number(k_warn_rayleigh_fraction, 2) +
             " the contact forces are resolved in too few steps: lower /protocol/time_step");
    const double overlap = s.checks.largest_overlap_ratio * sim.health.max_overlap_fraction;
    if (overlap > k_warn_overlap)
        warn("two spheres overlapped by " + format_number(overlap, 3) + " of the smaller radius (above " +
             format_number(k_warn_overlap, 2) +
             "): Hertz contact holds for small overlaps, so the particles are too soft for this load; raise "
             "/material/shear_modulus or lower /protocol/normal_load");
    // the boundaries late in the test: the last fifth of the travel
    s.boundary_late = late_boundary(rec.boundary, curve, 0.8 * c.protocol.max_displacement);
    s.input = c.resolved;
    return s;
}

void write_outputs(const ShearRun& run, const ShearRecords& rec, const ShearSummary& s, const ShearRunOptions& o) {
    const std::filesystem::path dir(o.out_dir);
    std::filesystem::create_directories(dir);
    write_curve_csv((dir / "curve.csv").string(), rec.curve);
    write_boundary_csv((dir / "boundary.csv").string(), rec.boundary);
    if (run.bonds) write_csv_break_events((dir / "bond_breaks.csv").string(), *run.bonds);
    if (o.vtk) {
        write_vtk_particles((dir / "particles_final.vtk").string(), run.sim.particles, run.sim.time());
        if (run.bonds)
            write_vtk_bonds((dir / "bonds_final.vtk").string(), run.sim.particles, run.sim.domain, *run.bonds,
                            run.sim.time());
    }
    // bonds_at_peak.vtp and the frames' report come before summary.json, which names them
    AtomicFile f((dir / "summary.json").string());
    f.stream() << to_json(s).dump(2) << "\n";
    f.commit();
}

}  // namespace

nlohmann::json to_json(const LateBoundary& b) {
    nlohmann::json j;
    j["from_mm"] = b.from_m * 1e3;
    j["records"] = b.records;
    if (b.records == 0) return j;
    j["mean_total_N"] = finite_or_null(b.mean_total_N);
    j["share_ring_rear_side"] = finite_or_null(b.share_ring_rear_side);
    j["share_ring_front_side"] = finite_or_null(b.share_ring_front_side);
    j["share_ring_rear_rim"] = finite_or_null(b.share_ring_rear_rim);
    j["share_ring_front_rim"] = finite_or_null(b.share_ring_front_rim);
    j["share_lid"] = finite_or_null(b.share_lid);
    j["mean_lower_total_N"] = finite_or_null(b.mean_lower_total_N);
    j["lower_share_rear_side"] = finite_or_null(b.lower_share_rear_side);
    j["lower_share_front_side"] = finite_or_null(b.lower_share_front_side);
    j["lower_share_rear_rim"] = finite_or_null(b.lower_share_rear_rim);
    j["lower_share_front_rim"] = finite_or_null(b.lower_share_front_rim);
    j["lid_tilt_moment_N_m"] = finite_or_null(b.lid_tilt_moment_N_m);
    j["lid_normal_eccentricity_mm"] = finite_or_null(b.lid_normal_eccentricity_m * 1e3);
    return j;
}

nlohmann::json to_json(const ShearSummary& s) {
    nlohmann::json j;
    j["raw_peak_shear_force_N"] = s.raw_peak_force_N;
    j["displacement_at_raw_peak_mm"] = s.displacement_at_raw_peak_m * 1e3;
    j["initial_gradient_N_per_mm"] = finite_or_null(s.initial_gradient_N_per_m * 1e-3);
    j["initial_gradient_range_mm"] = {0.0, s.initial_gradient_range_m * 1e3};
    j["force_at_10mm_N"] = finite_or_null(s.force_at_10mm_N);
    j["final_vertical_displacement_mm"] = s.final_vertical_displacement_m * 1e3;
    j["normal_force_target_N"] = s.normal_force_target_N;
    j["normal_force_max_deviation_pct"] = s.normal_force_max_deviation * 100.0;
    j["particles"] = s.particles;
    j["sample_mass_kg"] = s.sample_mass_kg;
    j["particles_lost"] = s.particles_lost;
    j["particles_in_packing"] = s.particles_in_packing;
    j["particles_active_at_end"] = s.particles_active_at_end;
    j["bonds"] = {{"total", s.bonds.total},
                  {"intact", s.bonds.intact},
                  {"broken", s.bonds.broken},
                  {"broken_tension", s.bonds.broken_tension},
                  {"broken_shear", s.bonds.broken_shear}};
    j["bonds_installed"] = s.bonds.total;
    j["bonds_intact_at_end"] = s.bonds.intact;
    j["checks"] = {{"count", s.checks.checks},
                   {"speed_bound_m_per_s", s.checks.speed_bound},
                   {"largest_speed_over_bound", s.checks.largest_speed_ratio},
                   {"largest_overlap_over_limit", s.checks.largest_overlap_ratio},
                   {"largest_energy_over_bound", s.checks.largest_energy_ratio},
                   {"input_work_J", s.checks.input_work}};
    j["steps"] = s.steps;
    j["shear_steps"] = s.shear_steps;
    j["time_step_s"] = s.time_step.dt;
    j["rayleigh_time_step_s"] = s.time_step.rayleigh;
    j["rayleigh_fraction"] = s.time_step.fraction;
    j["sample_top_before_load_mm"] = s.sample_top_before_load_m * 1e3;
    j["lid_height_at_shear_start_mm"] = s.lid_height_at_shear_start_m * 1e3;
    j["lowest_lid_height_mm"] = s.lowest_lid_height_m * 1e3;
    j["threads"] = s.threads;
    j["version"] = SHEARLAB_VERSION;
    j["engine_build"] = engine_build_id();
    j["shear_revision"] = k_shear_revision;
    j["packing"] = s.packing;
    j["warnings"] = s.warnings;
    j["boundary_late"] = to_json(s.boundary_late);
    j["input"] = s.input;
    if (!s.frames.is_null()) j["vtk_frames"] = s.frames;
    j["wall_time_s"] = s.wall_time_s;
    return j;
}

void check_bond_time_step(const ShearCase& c, const BondModel& bonds, const Particles& p, double dt) {
    const double t_c = bonds.characteristic_time(p);
    if (!(t_c > 0.0) || dt <= k_bond_step_limit * t_c) return;
    const BondPairSpec& b = c.bonds.pairs.front();
    const std::string radius = b.radius ? "/bond/radius " + format_number(*b.radius, 6) + " m"
                                        : "/bond/radius_scale " + format_number(b.radius_scale.value_or(0.0), 6);
    throw SpecError(c.file, "/protocol/time_step",
                    "the " + std::to_string(bonds.counts().intact) + " bonds installed (/bond/normal_stiffness " +
                        format_number(b.normal_stiffness, 6) + " N/m^3, /bond/shear_stiffness " +
                        format_number(b.shear_stiffness, 6) + " N/m^3, " + radius +
                        ") oscillate in sqrt(m*/k) = " + format_number(t_c, 4) +
                        " s on the spheres present, and velocity Verlet is unstable above " +
                        format_number(k_bond_step_limit, 2) + " times that: expected a time step <= " +
                        format_number(k_bond_step_limit * t_c, 4) + " s, got " + format_number(dt, 4) +
                        " s; use a smaller /protocol/time_step (0.2 of the spring time, " + format_number(0.2 * t_c, 4) +
                        " s, is advised), or softer or thinner bonds");
}

ShearResult run_direct_shear(const ShearCase& c, const ShearRunOptions& o) {
    const auto wall0 = std::chrono::steady_clock::now();
    if (o.vtk_every != 0.0 && !(std::isfinite(o.vtk_every) && o.vtk_every >= c.protocol.record_every * (1 - 1e-9)))
        throw std::invalid_argument("--vtk-every " + format_number(o.vtk_every * 1e3, 6) +
                                    " mm: expected a finite number of mm at least the curve interval "
                                    "/protocol/record_every of " + c.file + " (" +
                                    format_number(c.protocol.record_every * 1e3, 6) +
                                    " mm): frames are taken at the records");
    set_thread_count(o.threads);
    Progress progress(o.quiet);
    for (const std::string& w : c.warnings)
        if (!o.quiet) std::fprintf(stderr, "warning: %s: %s\n", c.file.c_str(), w.c_str());
    nlohmann::json packing_info;
    ShearResult res;
    std::unique_ptr<ShearRun> run;
    ShearRecords rec;
    const bool writes = !o.out_dir.empty();
    std::optional<ShearFrames> frames;
    try {
        const std::vector<SphereRow> rows = settled_packing(c, o.cache_dir, o.quiet, packing_info);
        run = place_sample(c, rows);
        reequilibrate(*run, progress);
        install_bonds(*run);
        const IntervalSums hold = load_sample(*run, progress);
        frames.emplace(o.out_dir, writes ? o.vtk_every : 0.0, writes && (o.peak_frames || o.vtk || o.vtk_every > 0.0),
                       run->box.shear_plane(), c.box.width);
        rec = shear_sample(*run, hold, o, *frames, progress);
    } catch (const std::exception& e) {
        // An overlap past the limit with a step already well inside the
        // Rayleigh step: the particles are too soft for the load, and a
        // smaller step does not help.
        const auto* div = dynamic_cast<const DivergenceError*>(&e);
        std::string why = e.what();
        if (div && div->check() == "overlap" && run && run->time_step.fraction <= 0.2) {
            const std::string advice = "(reduce the time step, or check the input)";
            const std::size_t at = why.find(advice);
            const std::string soft = "(the time step is " + format_number(run->time_step.fraction, 3) +
                                     " of the Rayleigh step, so a smaller one does not help: the particles are too "
                                     "soft for the load; raise /material/shear_modulus or lower /protocol/normal_load)";
            if (at != std::string::npos)
                why.replace(at, advice.size(), soft);
            else
                why += " " + soft;
        }
        // what the case was read with may be the cause (a travel past the
        // rings' end faces lets particles out, which then fly)
        if (div && !c.warnings.empty()) {
            why += " [the case's warnings:";
            for (const std::string& w : c.warnings) why += " " + w + ";";
            why += "]";
        }
        // a stopped run leaves no summary.json (the mark of a finished run)
        // but a FAILED marker with the reason
        if (!o.out_dir.empty()) {
            std::error_code ec;
            const std::filesystem::path dir(o.out_dir);
            std::filesystem::create_directories(dir, ec);
            std::filesystem::remove(dir / "summary.json", ec);
            try {
                write_text_atomic((dir / "FAILED").string(), why + "\n");
            } catch (const std::exception&) {  // the original error matters more
            }
        }
        if (div && why != e.what()) throw DivergenceError(div->check(), div->step(), div->particle(), why);
        throw;
    }
    res.summary = summarise(*run, rec, o);
    res.summary.packing = packing_info;
    if (writes) frames->write_peak();
    res.summary.frames = frames->report();
    res.summary.wall_time_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - wall0).count();
    if (!o.out_dir.empty()) {
        write_outputs(*run, rec, res.summary, o);
        std::error_code ec;
        std::filesystem::remove(std::filesystem::path(o.out_dir) / "FAILED", ec);
    }
    res.curve = std::move(rec.curve);
    return res;
}

}  // namespace shearlab
