// What a shear run shows besides its curve: the VTK series every `every` of
// shear displacement, and the particles and bonds at the peak.
//
// Series (ShearRunOptions::vtk_every > 0): frame k is written at the first
// record of the curve (every /protocol/record_every of displacement, point 0
// the loaded state) whose displacement reaches k x every, as
//   DIR/frames/particles_NNNNNN.vtp and DIR/frames/bonds_NNNNNN.vtp
// (study/io/vtp_output.hpp), listed in DIR/particles.pvd and DIR/bonds.pvd with
// timestep = the record's shear displacement in mm, so ParaView plays the test
// against displacement. Each .pvd is rewritten after each frame: a run stopped
// early leaves a series of complete frames.
//
// Peak (ShearRunOptions::peak_frames): the state at the running maximum of the
// raw load-cell force (ring + lid, the interval mean of each record, no
// smoothing; the first record that reaches the maximum, as the summary's
// raw_peak_shear_force_N) is kept in memory and written at the end as
// DIR/particles_at_peak.vtp and DIR/bonds_at_peak.vtp.
//
// Field data of every frame: TIME (s), shear_displacement_m, shear_force_N (the
// record's load-cell force), shear_plane_z_m, box_width_m.
#pragma once

#include <cstdint>
#include <memory>
#include <optional>
#include <string>

#include <nlohmann/json.hpp>

#include "bond/bond_model.hpp"
#include "core/simulation.hpp"
#include "study/io/vtp_output.hpp"

namespace shearlab {

class ShearFrames {
public:
    // every_m: 0 for no series. Creates DIR/frames when a series is asked for.
    ShearFrames(std::string out_dir, double every_m, bool peak, double shear_plane_m, double box_width_m);
    // After each record of the curve: its displacement (m) and load-cell force (N).
    void record(const Simulation& sim, const BondModel* bonds, double displacement_m, double shear_force_N);
    // Writes the peak frames (when asked for and a record was seen).
    void write_peak();
    // {"every_mm", "frames", "bytes", "write_time_s", "peak_displacement_mm"} for summary.json;
    // null when neither a series nor the peak was asked for.
    [[nodiscard]] nlohmann::json report() const;

private:
    void decorate(PolyFrame& f, double displacement_m, double shear_force_N) const;

    std::string dir_;
    double every_ = 0.0;
    bool peak_ = false;
    double shear_plane_ = 0.0, box_width_ = 0.0;
    std::uint64_t next_ = 0;  // index of the next series frame
    std::unique_ptr<VtkCollection> particles_pvd_, bonds_pvd_;
    std::uint64_t bytes_ = 0;
    double write_time_ = 0.0;  // s, building and writing frames (series and peak)
    double peak_force_ = 0.0;
    double peak_displacement_ = 0.0;
    bool have_peak_ = false;
    PolyFrame peak_particles_;
    std::optional<PolyFrame> peak_bonds_;
};

}  // namespace shearlab
