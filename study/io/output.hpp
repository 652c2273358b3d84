// Output writers shared by every command (run, and later the shear test).
//
// All files are written atomically: the text goes to a temporary
// "PATH.tmp.<host>.<pid>.<random>.<n>" (temporary_name) and is renamed to PATH
// only when complete, so a reader (ParaView, a plotting script, a
// crashed run) never sees a half-written file under the final name.
//
// Formats (SI units; every CSV column name carries its unit):
//   particle snapshot, legacy VTK polydata (ASCII, "# vtk DataFile Version 3.0"):
//     FIELD TIME (s), POINTS (m), one VERTEX per particle (so ParaView draws them
//     without a filter), POINT_DATA: id, material, radius (m), velocity (m/s),
//     angular_velocity (rad/s), force (N). Use a Glyph filter with scale by
//     "radius" (scale factor 2) to see spheres.
//   particle snapshot, CSV:
//     id,material,radius_m,x_m,y_m,z_m,vx_m_per_s,vy_m_per_s,vz_m_per_s,
//     wx_rad_per_s,wy_rad_per_s,wz_rad_per_s,fx_N,fy_N,fz_N,fixed
//   time series, CSV: columns chosen by the caller (TimeSeries); the standard
//     set is time_s, step, contacts, kinetic_energy_J, max_speed_m_per_s and per
//     wall <wall>_fx_N, _fy_N, _fz_N (force the particles exert on the wall),
//     <wall>_tx_N_m, _ty_N_m, _tz_N_m (torque about the wall origin),
//     <wall>_x_m, _y_m, _z_m (wall origin).
// Numbers are printed with the shortest text that reads back to the same
// double (std::to_chars), so a CSV final state restarts a run exactly.
// Only active particles are written.
#pragma once

#include <functional>
#include <fstream>
#include <memory>
#include <string>
#include <vector>

#include "core/simulation.hpp"

namespace shearlab {

// The temporary name of PATH for one writer: PATH.tmp.<host>.<pid>.<random>.<n>.
// Unique across the hosts of a shared file system (the host name), the
// processes of a host (the pid), containers that share a host name and a pid
// (64 random bits drawn once per process) and the writers of a process (n, a
// counter), so study workers and cluster shards writing into one packing cache
// or output directory never share a temporary.
[[nodiscard]] std::string temporary_name(const std::string& path);

// Writes to temporary_name(PATH); commit() flushes, checks and renames it to PATH.
// Destroyed without commit(), the temporary file is removed.
class AtomicFile {
public:
    explicit AtomicFile(std::string path);
    AtomicFile(const AtomicFile&) = delete;
    AtomicFile& operator=(const AtomicFile&) = delete;
    ~AtomicFile();
    [[nodiscard]] std::ostream& stream() { return out_; }
    void commit();  // throws std::runtime_error naming the file on any I/O error
    [[nodiscard]] const std::string& path() const { return path_; }
    [[nodiscard]] const std::string& temporary_path() const { return tmp_; }

private:
    std::string path_;
    std::string tmp_;
    std::ofstream out_;
    bool done_ = false;
};

void write_text_atomic(const std::string& path, const std::string& text);

// Appends the shortest round-trip text of x.
void append_number(std::string& out, double x);

void write_vtk_particles(const std::string& path, const Particles& p, double time);
void write_csv_particles(const std::string& path, const Particles& p, const MaterialTable& mats);

// A CSV time series with caller-defined columns; rows are streamed to a temporary
// and the file appears under PATH at close().
class TimeSeries {
public:
    using Getter = std::function<double(const Simulation&)>;
    void add(std::string column, Getter g);
    // time_s, step, contacts, kinetic_energy_J, max_speed_m_per_s, and the walls.
    void add_standard(const Simulation& sim);
    [[nodiscard]] const std::vector<std::string>& columns() const { return names_; }
    void open(const std::string& path);  // writes the header
    void sample(const Simulation& sim);  // one row from the getters
    void close();                        // commit; no-op when not open
    [[nodiscard]] bool is_open() const { return file_ != nullptr; }

private:
    std::vector<std::string> names_;
    std::vector<Getter> getters_;
    std::unique_ptr<AtomicFile> file_;
    std::string line_;
};

}  // namespace shearlab
