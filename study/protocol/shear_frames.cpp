#include "study/protocol/shear_frames.hpp"

#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>

namespace shearlab {

namespace {

using Clock = std::chrono::steady_clock;

double seconds_since(Clock::time_point t0) { return std::chrono::duration<double>(Clock::now() - t0).count(); }

std::string frame_name(const char* what, std::uint64_t k) {
    char buf[64];
    std::snprintf(buf, sizeof buf, "frames/%s_%06llu.vtp", what, static_cast<unsigned long long>(k));
    return buf;
}

}  // namespace

ShearFrames::ShearFrames(std::string out_dir, double every_m, bool peak, double shear_plane_m, double box_width_m)
    : dir_(std::move(out_dir)), every_(every_m), peak_(peak), shear_plane_(shear_plane_m), box_width_(box_width_m) {
    if (every_ > 0.0) {
        std::filesystem::create_directories(std::filesystem::path(dir_) / "frames");
        particles_pvd_ = std::make_unique<VtkCollection>((std::filesystem::path(dir_) / "particles.pvd").string());
        bonds_pvd_ = std::make_unique<VtkCollection>((std::filesystem::path(dir_) / "bonds.pvd").string());
    }
}

void ShearFrames::decorate(PolyFrame& f, double displacement_m, double shear_force_N) const {
    f.field_data.emplace_back("shear_displacement_m", displacement_m);
    f.field_data.emplace_back("shear_force_N", shear_force_N);
    f.field_data.emplace_back("shear_plane_z_m", shear_plane_);
    f.field_data.emplace_back("box_width_m", box_width_);
}

void ShearFrames::record(const Simulation& sim, const BondModel* bonds, double displacement_m, double shear_force_N) {
    const auto t0 = Clock::now();
    // a record reaches frame k when its displacement is k x every up to the
    // rounding of the record's step count (1e-9 of a frame)
    if (every_ > 0.0 && displacement_m >= (static_cast<double>(next_) - 1e-9) * every_) {
        const std::filesystem::path dir(dir_);
        PolyFrame p = particle_frame(sim.particles, sim.time());
        decorate(p, displacement_m, shear_force_N);
        const std::string pname = frame_name("particles", next_);
        bytes_ += write_vtp((dir / pname).string(), p);
        particles_pvd_->add(displacement_m * 1e3, pname);
        if (bonds) {
            PolyFrame b = bond_frame(sim.particles, sim.domain, *bonds, sim.time());
            decorate(b, displacement_m, shear_force_N);
            const std::string bname = frame_name("bonds", next_);
            bytes_ += write_vtp((dir / bname).string(), b);
            bonds_pvd_->add(displacement_m * 1e3, bname);
        }
        // the next frame: the first multiple of every beyond this record
        next_ = static_cast<std::uint64_t>(std::floor(displacement_m / every_ + 1e-9)) + 1;
    }
    if (peak_ && (!have_peak_ || shear_force_N > peak_force_)) {
        have_peak_ = true;
        peak_force_ = shear_force_N;
        peak_displacement_ = displacement_m;
        peak_particles_ = particle_frame(sim.particles, sim.time());
        decorate(peak_particles_, displacement_m, shear_force_N);
        if (bonds) {
            peak_bonds_ = bond_frame(sim.particles, sim.domain, *bonds, sim.time());
            decorate(*peak_bonds_, displacement_m, shear_force_N);
        }
    }
    if (every_ > 0.0 || peak_) write_time_ += seconds_since(t0);
}

void ShearFrames::write_peak() {
    if (!peak_ || !have_peak_) return;
    const auto t0 = Clock::now();
    const std::filesystem::path dir(dir_);
    std::filesystem::create_directories(dir);
    bytes_ += write_vtp((dir / "particles_at_peak.vtp").string(), peak_particles_);
    if (peak_bonds_) bytes_ += write_vtp((dir / "bonds_at_peak.vtp").string(), *peak_bonds_);
    write_time_ += seconds_since(t0);
}

nlohmann::json ShearFrames::report() const {
    if (!(every_ > 0.0) && !peak_) return nullptr;
    nlohmann::json j;
    if (every_ > 0.0) {
        j["every_mm"] = every_ * 1e3;
        j["frames"] = particles_pvd_->size();
    }
    if (peak_ && have_peak_) j["peak_displacement_mm"] = peak_displacement_ * 1e3;
    j["bytes"] = bytes_;
    j["write_time_s"] = write_time_;
    return j;
}

}  // namespace shearlab
