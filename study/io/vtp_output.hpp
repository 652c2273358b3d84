// VTK XML PolyData frames (.vtp) and their ParaView collection (.pvd).
//
// A frame is a PolyFrame: points, one cell per particle (a vertex) or per bond
// (a line between the two centres), point or cell arrays and a few scalars of
// field data. write_vtp writes it as XML PolyData (VTK file format version
// 1.0) with every array in one appended block, encoding="raw": each array is a
// UInt64 byte count followed by its values, little-endian whatever the host
// ("byte_order" LittleEndian, "header_type" UInt64, as the VTK file-format
// page specifies); the offset attribute of each DataArray counts bytes from
// the first byte after the '_' that opens the block. Field data (TIME in s and
// the caller's scalars) is written as ASCII in the header so a reader sees it
// without decoding the block. Binary rather than ASCII: about half the bytes
// of the legacy ASCII snapshot per particle or bond, and no number formatting
// (docs/performance.md, "VTK series").
//
// Arrays (SI units; the unit is in the name where it has one):
//   particles (particle_frame), point data:
//     id (Int64), material (Int32), radius (Float64, m), velocity (m/s),
//     angular_velocity (rad/s), force (N) (3 x Float64 each) — the fields of the
//     legacy snapshot (study/io/output.hpp). Only active particles.
//   bonds (bond_frame), cell data, one line per bond, intact and broken:
//     bond_id (Int64, the slot in the bond list), intact (UInt8, 1/0),
//     break_mode (UInt8: 0 none, 1 tension, 2 shear, 3 compression),
//     normal_force_N (Fn, > 0 compression), shear_force_N (|Ft|),
//     twisting_moment_N_m, bending_moment_N_m (|Mt|), tensile_stress_Pa,
//     shear_stress_Pa, bond_radius_m (Float64). A broken bond carries no load:
//     the bond model zeroes its forces and moments at the break, so they and
//     its stresses are 0 here (its loads at the break are in bond_breaks.csv).
//     The j end is x_i - dx with dx the minimum image.
//
// Files are written atomically (temporary + rename, study/io/output.hpp).
// VtkCollection rewrites its .pvd the same way after every frame it adds, so
// a run stopped at any point leaves a .pvd that lists only complete frames.
#pragma once

#include <cstdint>
#include <string>
#include <utility>
#include <variant>
#include <vector>

#include "bond/bond_model.hpp"
#include "core/particles.hpp"

namespace shearlab {

struct VtpArray {
    std::string name;
    int components = 1;
    std::variant<std::vector<double>, std::vector<std::int64_t>, std::vector<std::int32_t>, std::vector<std::uint8_t>>
        values;
    [[nodiscard]] std::size_t size() const;  // number of values (tuples x components)
};

struct PolyFrame {
    enum class Cells { vertices, lines };
    Cells cells = Cells::vertices;
    std::vector<double> points;  // x, y, z per point, m
    std::size_t cell_count = 0;  // vertices: one per point; lines: one per two points (2k, 2k+1)
    std::vector<VtpArray> point_data;
    std::vector<VtpArray> cell_data;
    std::vector<std::pair<std::string, double>> field_data;  // written first: TIME
    [[nodiscard]] std::size_t point_count() const { return points.size() / 3; }
};

// Frames of the current state; field data TIME (s). A caller may add more
// field-data scalars (field_data) before writing.
[[nodiscard]] PolyFrame particle_frame(const Particles& p, double time);
[[nodiscard]] PolyFrame bond_frame(const Particles& p, const Domain& d, const BondModel& m, double time);

// Writes the frame; returns the file's size in bytes. Throws std::runtime_error
// naming the file on an I/O error, std::invalid_argument on an inconsistent
// frame (array sizes that do not match the point or cell count).
std::size_t write_vtp(const std::string& path, const PolyFrame& f);

// A ParaView collection: DIR/NAME.pvd listing the frames added so far with
// their timestep (a number in the caller's unit; the shear run uses mm of
// shear displacement). `file` is relative to the .pvd's folder.
class VtkCollection {
public:
    explicit VtkCollection(std::string pvd_path) : path_(std::move(pvd_path)) {}
    void add(double timestep, const std::string& file);  // rewrites the .pvd atomically
    [[nodiscard]] const std::string& path() const { return path_; }
    [[nodiscard]] std::size_t size() const { return entries_.size(); }

private:
    std::string path_;
    std::vector<std::pair<double, std::string>> entries_;
};

}  // namespace shearlab
