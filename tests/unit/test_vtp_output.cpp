// The VTK XML PolyData writer (study/io/vtp_output.*) read back by an
// independent reader (tests/vtp_reader.hpp): counts, connectivity, every
// array against the state it was written from (exactly: the values are raw
// doubles, so any difference is a writer error), and the .pvd collection.
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <sstream>
#include <string>

#include "../physics/bond_rig.hpp"
#include "study/io/vtp_output.hpp"
#include "tests/temp_dir.hpp"
#include "tests/vtp_reader.hpp"

namespace shearlab {
namespace {

std::string slurp(const std::string& path) {
    std::ifstream in(path);
    std::stringstream ss;
    ss << in.rdbuf();
    return ss.str();
}

TEST(VtpOutput, ParticlesReadBackExactly) {
    Particles p;
    for (int k = 0; k < 5; ++k) {
        p.add(100 + k, k % 2, 1e-3 * (1.0 + 0.1 * k), 2600.0, Vec3(0.01 * k, -0.002 * k + 1e-17, 0.3 + k / 7.0));
        p.v[k] = Vec3(0.1 * k, -1.0 / (k + 3.0), 2.5e-3);
        p.omega[k] = Vec3(k, 2.0 * k, -3.0 * k) / 11.0;
        p.f[k] = Vec3(1e-5 * k, -4.0, std::sqrt(2.0) * k);
    }
    p.active[2] = 0;  // left the box: not written
    const test::TempDir tmp("vtp_particles");
    const std::string path = (tmp / "p.vtp").string();
    PolyFrame fr = particle_frame(p, 0.125);
    fr.field_data.emplace_back("shear_displacement_m", 1.5e-3);
    const std::size_t bytes = write_vtp(path, fr);
    const test::VtpFile f = test::read_vtp(path);
    EXPECT_EQ(bytes, slurp(path).size());
    EXPECT_EQ(f.root.at("type"), "PolyData");
    EXPECT_EQ(f.root.at("header_type"), "UInt64");
    EXPECT_EQ(f.piece.at("NumberOfPoints"), "4");
    EXPECT_EQ(f.piece.at("NumberOfVerts"), "4");
    EXPECT_EQ(f.piece.at("NumberOfLines"), "0");
    EXPECT_EQ(f.field("TIME"), 0.125);
    EXPECT_EQ(f.field("shear_displacement_m"), 1.5e-3);
    const int written[4] = {0, 1, 3, 4};
    const auto& pts = f.get("Points", "Points").values;
    const auto& id = f.get("PointData", "id").values;
    const auto& mat = f.get("PointData", "material").values;
    const auto& rad = f.get("PointData", "radius").values;
    const auto& vel = f.get("PointData", "velocity").values;
    const auto& w = f.get("PointData", "angular_velocity").values;
    const auto& force = f.get("PointData", "force").values;
    EXPECT_EQ(f.get("PointData", "velocity").attr.at("NumberOfComponents"), "3");
    ASSERT_EQ(pts.size(), 12u);
    ASSERT_EQ(vel.size(), 12u);
    ASSERT_EQ(w.size(), 12u);
    ASSERT_EQ(force.size(), 12u);
    ASSERT_EQ(id.size(), 4u);
    for (int n = 0; n < 4; ++n) {
        const auto k = static_cast<std::size_t>(written[n]);
        const auto c = static_cast<std::size_t>(n);
        EXPECT_EQ(id[c], static_cast<double>(p.id[k]));
        EXPECT_EQ(mat[c], p.material[k]);
        EXPECT_EQ(rad[c], p.radius[k]);
        for (int a = 0; a < 3; ++a) {
            EXPECT_EQ(pts[3 * c + a], p.x[k][a]) << n << " " << a;
            EXPECT_EQ(vel[3 * c + a], p.v[k][a]);
            EXPECT_EQ(w[3 * c + a], p.omega[k][a]);
            EXPECT_EQ(force[3 * c + a], p.f[k][a]);
        }
    }
    const auto& conn = f.get("Verts", "connectivity").values;
    const auto& off = f.get("Verts", "offsets").values;
    ASSERT_EQ(conn.size(), 4u);
    ASSERT_EQ(off.size(), 4u);
    for (std::size_t c = 0; c < 4; ++c) {
        EXPECT_EQ(conn[c], static_cast<double>(c));
        EXPECT_EQ(off[c], static_cast<double>(c + 1));
    }
}

TEST(VtpOutput, BondsIntactAndBroken) {
    const bondtest::ThreadGuard serial(1);  // a 3-particle system: OpenMP barriers would dominate
    Particles p;
    for (int k = 0; k < 3; ++k) p.add(10 + k, 0, 1e-3, 2600.0, Vec3(2e-3 * k, 0, 0));
    BondModel m(bondtest::unit_bond_table(), {1e-6, 1.0});
    ASSERT_EQ(m.install(p, Domain{}, 0.0), 2u);
    // stretch bond 1 (particles 1-2) until it breaks in tension; bond 0 is
    // stretched and sheared a little
    p.v[2] = Vec3(1.0, 0, 0);
    p.v[0] = Vec3(-0.01, 0.004, 0);
    for (int k = 0; k < 50; ++k) {
        m.set_clock((k + 1) * 1e-7);
        p.x[0] += 1e-7 * p.v[0];
        p.x[2] += 1e-7 * p.v[2];
        m.add_forces(p, Domain{}, 1e-7);
    }
    const BondList& b = m.bonds();
    ASSERT_EQ(m.counts().broken, 1u);
    ASSERT_TRUE(b.intact[0]);
    ASSERT_LT(b.state[0].fn, 0.0);  // tension
    ASSERT_GT(b.state[0].ft.norm(), 0.0);
    const test::TempDir tmp("vtp_bonds");
    const std::string path = (tmp / "b.vtp").string();
    write_vtp(path, bond_frame(p, Domain{}, m, 5e-6));
    const test::VtpFile f = test::read_vtp(path);
    EXPECT_EQ(f.piece.at("NumberOfPoints"), "4");
    EXPECT_EQ(f.piece.at("NumberOfLines"), "2");
    EXPECT_EQ(f.piece.at("NumberOfVerts"), "0");
    EXPECT_EQ(f.field("TIME"), 5e-6);
    const auto& pts = f.get("Points", "Points").values;
    ASSERT_EQ(pts.size(), 12u);
    for (std::size_t k = 0; k < 2; ++k)
        for (int a = 0; a < 3; ++a) {
            EXPECT_EQ(pts[6 * k + a], p.x[static_cast<std::size_t>(b.i[k])][a]);
            EXPECT_EQ(pts[6 * k + 3 + a], p.x[static_cast<std::size_t>(b.j[k])][a]);
        }
    EXPECT_EQ(f.get("Lines", "connectivity").values, (std::vector<double>{0, 1, 2, 3}));
    EXPECT_EQ(f.get("Lines", "offsets").values, (std::vector<double>{2, 4}));
    EXPECT_EQ(f.get("CellData", "bond_id").values, (std::vector<double>{0, 1}));
    EXPECT_EQ(f.get("CellData", "intact").values, (std::vector<double>{1, 0}));
    EXPECT_EQ(f.get("CellData", "break_mode").values,
              (std::vector<double>{0, static_cast<double>(static_cast<int>(BondBreak::tension))}));
    const BondStress st = bond_stress(b.state[0], b.section[0]);
    const double intact_values[][2] = {{f.get("CellData", "normal_force_N").values[0], b.state[0].fn},
                                       {f.get("CellData", "shear_force_N").values[0], b.state[0].ft.norm()},
                                       {f.get("CellData", "twisting_moment_N_m").values[0], b.state[0].mn},
                                       {f.get("CellData", "bending_moment_N_m").values[0], b.state[0].mt.norm()},
                                       {f.get("CellData", "tensile_stress_Pa").values[0], st.tensile},
                                       {f.get("CellData", "shear_stress_Pa").values[0], st.shear},
                                       {f.get("CellData", "bond_radius_m").values[0], 0.5e-3}};
    for (const auto& v : intact_values) EXPECT_EQ(v[0], v[1]);
    // the broken bond carries nothing
    for (const char* name : {"normal_force_N", "shear_force_N", "twisting_moment_N_m", "bending_moment_N_m",
                             "tensile_stress_Pa", "shear_stress_Pa"})
        EXPECT_EQ(f.get("CellData", name).values[1], 0.0) << name;
    EXPECT_EQ(f.get("CellData", "bond_radius_m").values[1], 0.5e-3);
}

TEST(VtpOutput, InconsistentFrameIsAnError) {
    const test::TempDir tmp("vtp_bad");
    PolyFrame f;
    f.points = {0, 0, 0, 1, 1, 1};
    f.cell_count = 2;
    f.point_data.push_back({"radius", 1, std::vector<double>{1.0}});  // one value for two points
    try {
        write_vtp((tmp / "bad.vtp").string(), f);
        ADD_FAILURE() << "no error";
    } catch (const std::invalid_argument& e) {
        EXPECT_NE(std::string(e.what()).find("'radius' has 1 values, expected 2 x 1"), std::string::npos) << e.what();
    }
    EXPECT_FALSE(std::filesystem::exists(tmp / "bad.vtp"));
    f.point_data.clear();
    f.cells = PolyFrame::Cells::lines;  // 2 points make 1 line, not 2
    EXPECT_THROW(write_vtp((tmp / "bad.vtp").string(), f), std::invalid_argument);
}

TEST(VtpOutput, CollectionListsTheFramesSoFar) {
    const test::TempDir tmp("vtp_pvd");
    VtkCollection c((tmp / "series.pvd").string());
    c.add(0.0, "frames/a_000000.vtp");
    const std::string one = slurp((tmp / "series.pvd").string());
    EXPECT_NE(one.find("<VTKFile type=\"Collection\""), std::string::npos);
    EXPECT_NE(one.find("<DataSet timestep=\"0\" group=\"\" part=\"0\" file=\"frames/a_000000.vtp\"/>"),
              std::string::npos);
    EXPECT_NE(one.find("</Collection>\n</VTKFile>\n"), std::string::npos);
    c.add(0.5, "frames/a_000001.vtp");
    const std::string two = slurp((tmp / "series.pvd").string());
    EXPECT_NE(two.find("<DataSet timestep=\"0.5\" group=\"\" part=\"0\" file=\"frames/a_000001.vtp\"/>"),
              std::string::npos);
    EXPECT_LT(two.find("a_000000"), two.find("a_000001"));
    EXPECT_EQ(c.size(), 2u);
    // nothing but the collection itself (the temporary was renamed)
    EXPECT_EQ(std::distance(std::filesystem::directory_iterator(tmp.path()), std::filesystem::directory_iterator()), 1);
}

}  // namespace
}  // namespace shearlab
