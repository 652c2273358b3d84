// Bond snapshot (VTK lines) and break log (CSV) writers.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

#include <unistd.h>

#include "../physics/bond_rig.hpp"
#include "study/io/bond_output.hpp"

namespace shearlab {
namespace {

std::string slurp(const std::string& path) {
    std::ifstream in(path);
    std::stringstream ss;
    ss << in.rdbuf();
    return ss.str();
}

TEST(BondOutput, VtkLinesAndBreakLog) {
    const bondtest::ThreadGuard serial(1);  // a 3-particle system: OpenMP barriers would dominate
    Particles p;
    for (int k = 0; k < 3; ++k) p.add(10 + k, 0, 1e-3, 2600.0, Vec3(2e-3 * k, 0, 0));
    BondModel m(bondtest::unit_bond_table(), {1e-6, 1.0});
    ASSERT_EQ(m.install(p, Domain{}, 0.0), 2u);
    // stretch bond 1 (particles 1-2) until it breaks; bond 0 keeps a tension
    p.v[2] = Vec3(1.0, 0, 0);
    p.v[0] = Vec3(-0.01, 0, 0);
    for (int k = 0; k < 50; ++k) {
        m.set_clock((k + 1) * 1e-7);
        p.x[0] += 1e-7 * p.v[0];
        p.x[2] += 1e-7 * p.v[2];
        m.add_forces(p, Domain{}, 1e-7);
    }
    ASSERT_EQ(m.counts().broken, 1u);
    const auto dir = std::filesystem::temp_directory_path() / ("shearlab_bond_output_" + std::to_string(::getpid()));
    std::filesystem::create_directories(dir);
    const std::string vtk = (dir / "bonds.vtk").string(), csv = (dir / "breaks.csv").string();
    write_vtk_bonds(vtk, p, Domain{}, m, 5e-6);
    write_csv_break_events(csv, m);
    const std::string v = slurp(vtk);
    EXPECT_NE(v.find("DATASET POLYDATA"), std::string::npos);
    EXPECT_NE(v.find("POINTS 2 double"), std::string::npos);  // one intact bond, two ends
    EXPECT_NE(v.find("LINES 1 3\n2 0 1\n"), std::string::npos);
    EXPECT_NE(v.find("CELL_DATA 1"), std::string::npos);
    for (const char* name : {"normal_force_N", "shear_force_N", "twisting_moment_N_m", "bending_moment_N_m",
                             "tensile_stress_Pa", "shear_stress_Pa", "bond_radius_m"})
        EXPECT_NE(v.find(std::string("SCALARS ") + name + " double 1"), std::string::npos) << name;
    // the intact bond is in tension: negative normal force
    const auto at = v.find("SCALARS normal_force_N double 1\nLOOKUP_TABLE default\n");
    ASSERT_NE(at, std::string::npos);
    EXPECT_EQ(v[at + std::string("SCALARS normal_force_N double 1\nLOOKUP_TABLE default\n").size()], '-');
    const std::string c = slurp(csv);
    EXPECT_EQ(c.rfind("time_s,bond,particle_i_id,particle_j_id,mode,normal_force_N,shear_force_N,"
                      "twisting_moment_N_m,bending_moment_N_m,tensile_stress_Pa,shear_stress_Pa\n", 0), 0u);
    EXPECT_NE(c.find(",1,11,12,tension,-"), std::string::npos) << c;
    std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace shearlab
