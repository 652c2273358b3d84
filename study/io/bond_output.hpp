// Bond output: snapshots for ParaView, the break-event log, and the columns a
// time series needs. Files are written atomically (study/io/output.hpp).
//
//   bond snapshot, legacy VTK polydata (ASCII): one LINE per intact bond
//     between the two particle centres (the j end is x_i - dx with dx the
//     minimum image, so a bond across a periodic boundary is drawn short, from
//     x_i outwards). FIELD TIME (s). CELL_DATA:
//       bond_id, normal_force_N (Fn, > 0 compression, < 0 tension),
//       shear_force_N (|Ft|), twisting_moment_N_m (Mn, about n from j to i),
//       bending_moment_N_m (|Mt|), tensile_stress_Pa (-Fn/A + 2|Mt|R_B/J),
//       shear_stress_Pa (|Ft|/A + |Mn|R_B/J), bond_radius_m.
//   break log, CSV, one row per break in the order they happened:
//     time_s,bond,particle_i_id,particle_j_id,mode,normal_force_N,shear_force_N,
//     twisting_moment_N_m,bending_moment_N_m,tensile_stress_Pa,shear_stress_Pa
//   time-series columns (study/io/output.hpp TimeSeries): bonds_intact,
//     bonds_broken, bonds_broken_tension, bonds_broken_shear,
//     bonds_broken_compression (counts, -), bond_energy_J.
#pragma once

#include <memory>
#include <string>

#include "bond/bond_model.hpp"

namespace shearlab {

class TimeSeries;

void write_vtk_bonds(const std::string& path, const Particles& p, const Domain& d, const BondModel& m, double time);
void write_csv_break_events(const std::string& path, const BondModel& m);
void add_bond_columns(TimeSeries& ts, const std::shared_ptr<const BondModel>& m);

}  // namespace shearlab
