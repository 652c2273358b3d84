#include "study/io/bond_output.hpp"

#include <vector>

#include "study/io/output.hpp"

namespace shearlab {

void write_vtk_bonds(const std::string& path, const Particles& p, const Domain& d, const BondModel& m, double time) {
    const BondList& b = m.bonds();
    std::vector<std::size_t> live;
    for (std::size_t k = 0; k < b.size(); ++k)
        if (b.intact[k]) live.push_back(k);
    std::string s;
    s.reserve(256 + live.size() * 400);
    s += "# vtk DataFile Version 3.0\nshearlab bonds\nASCII\nDATASET POLYDATA\nFIELD FieldData 1\nTIME 1 1 double\n";
    append_number(s, time);
    s += "\nPOINTS " + std::to_string(2 * live.size()) + " double\n";
    auto vec = [&s](const Vec3& v) {
        append_number(s, v.x());
        s += ' ';
        append_number(s, v.y());
        s += ' ';
        append_number(s, v.z());
        s += '\n';
    };
    for (std::size_t k : live) {
        const Vec3& xi = p.x[static_cast<std::size_t>(b.i[k])];
        Vec3 dx = xi - p.x[static_cast<std::size_t>(b.j[k])];
        if (d.any_periodic()) dx = d.min_image(dx);
        vec(xi);
        vec(xi - dx);
    }
    s += "LINES " + std::to_string(live.size()) + " " + std::to_string(3 * live.size()) + "\n";
    for (std::size_t n = 0; n < live.size(); ++n) {
        s += "2 ";
        s += std::to_string(2 * n);
        s += ' ';
        s += std::to_string(2 * n + 1);
        s += '\n';
    }
    s += "CELL_DATA " + std::to_string(live.size()) + "\n";
    auto scalar = [&](const char* name, const char* type, auto&& value) {
        s += std::string("SCALARS ") + name + " " + type + " 1\nLOOKUP_TABLE default\n";
        for (std::size_t k : live) {
            append_number(s, value(k));
            s += '\n';
        }
    };
    scalar("bond_id", "double", [](std::size_t k) { return static_cast<double>(k); });
    scalar("normal_force_N", "double", [&](std::size_t k) { return b.state[k].fn; });
    scalar("shear_force_N", "double", [&](std::size_t k) { return b.state[k].ft.norm(); });
    scalar("twisting_moment_N_m", "double", [&](std::size_t k) { return b.state[k].mn; });
    scalar("bending_moment_N_m", "double", [&](std::size_t k) { return b.state[k].mt.norm(); });
    scalar("tensile_stress_Pa", "double", [&](std::size_t k) { return bond_stress(b.state[k], b.section[k]).tensile; });
    scalar("shear_stress_Pa", "double", [&](std::size_t k) { return bond_stress(b.state[k], b.section[k]).shear; });
    scalar("bond_radius_m", "double", [&](std::size_t k) { return b.section[k].radius; });
    write_text_atomic(path, s);
}

void write_csv_break_events(const std::string& path, const BondModel& m) {
    std::string s =
        "time_s,bond,particle_i_id,particle_j_id,mode,normal_force_N,shear_force_N,twisting_moment_N_m,"
        "bending_moment_N_m,tensile_stress_Pa,shear_stress_Pa\n";
    for (const BreakEvent& e : m.break_events()) {
        append_number(s, e.time);
        for (const std::string& field : {std::to_string(e.bond), std::to_string(e.id_i), std::to_string(e.id_j),
                                         std::string(bond_break_name(e.mode))}) {
            s += ',';
            s += field;
        }
        s += ',';
        for (double v : {e.state.fn, e.state.ft.norm(), e.state.mn, e.state.mt.norm(), e.stress.tensile}) {
            append_number(s, v);
            s += ',';
        }
        append_number(s, e.stress.shear);
        s += '\n';
    }
    write_text_atomic(path, s);
}

void add_bond_columns(TimeSeries& ts, const std::shared_ptr<const BondModel>& m) {
    ts.add("bonds_intact", [m](const Simulation&) { return static_cast<double>(m->counts().intact); });
    ts.add("bonds_broken", [m](const Simulation&) { return static_cast<double>(m->counts().broken); });
    ts.add("bonds_broken_tension", [m](const Simulation&) { return static_cast<double>(m->counts().broken_tension); });
    ts.add("bonds_broken_shear", [m](const Simulation&) { return static_cast<double>(m->counts().broken_shear); });
    ts.add("bonds_broken_compression",
           [m](const Simulation&) { return static_cast<double>(m->counts().broken_compression); });
    ts.add("bond_energy_J", [m](const Simulation&) { return m->elastic_energy(); });
}

}  // namespace shearlab
