// The VTK series and the peak frames of a shear run (study/protocol/shear_frames.*)
// against the run's own records, read back with the test reader
// (tests/vtp_reader.hpp). The small bonded sample of the other shear tests
// (91 spheres of 4-5 mm, 210 bonds), 2 mm of travel recorded every 0.1 mm;
// about 2 s for the two runs.
//
// What is checked:
//   * frames every 0.5 mm: 5 of them (0, 0.5, ..., 2 mm), each .pvd lists them
//     in order with timestep = the record's displacement in mm; each frame's
//     field data names its record (displacement and load-cell force exactly),
//     its particle count is the record's active count and its intact bonds the
//     record's bonds_intact;
//   * the peak frames are the record of the raw peak of the summary (its force
//     and displacement exactly), the intact bonds there the record's;
//   * writing frames does not change the run: the curve is the same bits as
//     the run without them;
//   * summary.json reports the frames, their bytes (the files' sizes) and
//     their write time.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

#include <nlohmann/json.hpp>

#include "study/io/json_reader.hpp"
#include "study/protocol/direct_shear.hpp"
#include "tests/temp_dir.hpp"
#include "tests/vtp_reader.hpp"

namespace shearlab {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

json tiny_bonded_case() {
    json d = load_json_file(std::string(SHEARLAB_DATA_DIR) + "/cases/calibrated.json");
    d["sample"]["radius"] = {{"distribution", "uniform"}, {"min", 4e-3}, {"max", 5e-3}};
    d["sample"]["height"] = 0.025;
    d["box"]["upper_ring_height"] = 0.025;
    d["protocol"]["time_step"] = 2e-5;
    d["protocol"]["settle_speed"] = 1e-3;
    d["protocol"]["reequilibrate_time"] = 0.01;
    d["protocol"]["load_hold_time"] = 0.005;
    d["protocol"]["max_displacement"] = 0.002;
    d["protocol"]["record_every"] = 1e-4;
    return d;
}

std::size_t count_intact(const test::VtpFile& f) {
    std::size_t n = 0;
    for (double v : f.get("CellData", "intact").values) n += v == 1.0 ? 1 : 0;
    return n;
}

TEST(ShearFrames, SeriesAndPeakMatchTheRecords) {
    const test::TempDir tmp("shear_frames");
    const ShearCase c = read_shear_case(tiny_bonded_case(), "tiny_bonded.json");
    ShearRunOptions o;
    o.quiet = true;
    o.out_dir = (tmp / "out").string();
    o.vtk_every = 5e-4;
    const ShearResult r = run_direct_shear(c, o);
    ShearRunOptions plain;
    plain.quiet = true;
    const ShearResult q = run_direct_shear(c, plain);
    ASSERT_EQ(r.curve.size(), 21u);
    ASSERT_EQ(q.curve.size(), r.curve.size());
    for (std::size_t i = 0; i < r.curve.size(); ++i) {
        ASSERT_EQ(r.curve[i].shear_force, q.curve[i].shear_force) << i;
        ASSERT_EQ(r.curve[i].lid_displacement, q.curve[i].lid_displacement) << i;
        ASSERT_EQ(r.curve[i].bonds_broken, q.curve[i].bonds_broken) << i;
    }
    ASSERT_GT(r.curve.back().bonds_broken, r.curve.front().bonds_broken);  // bonds break while shearing

    std::ifstream pvd_in(tmp / "out" / "bonds.pvd");
    std::stringstream pvd;
    pvd << pvd_in.rdbuf();
    std::uintmax_t bytes = 0;
    std::size_t at = 0;
    for (int k = 0; k < 5; ++k) {
        const CurvePoint& rec = r.curve[static_cast<std::size_t>(5 * k)];
        char name[64];
        std::snprintf(name, sizeof name, "frames/bonds_%06d.vtp", k);
        // the .pvd lists the frame in order with the record's displacement in mm
        const std::size_t e = pvd.str().find(std::string("file=\"") + name + "\"", at);
        ASSERT_NE(e, std::string::npos) << name;
        const std::size_t ts = pvd.str().rfind("timestep=\"", e) + 10;
        EXPECT_EQ(std::stod(pvd.str().substr(ts, pvd.str().find('"', ts) - ts)), rec.displacement * 1e3) << name;
        at = e;
        const test::VtpFile b = test::read_vtp((tmp / "out" / name).string());
        EXPECT_EQ(b.field("shear_displacement_m"), rec.displacement) << name;
        EXPECT_EQ(b.field("shear_force_N"), rec.shear_force) << name;
        EXPECT_EQ(b.field("shear_plane_z_m"), c.box.ring_height + 0.5 * c.box.gap);
        EXPECT_EQ(std::stoul(b.piece.at("NumberOfLines")), rec.bonds_intact + rec.bonds_broken);
        EXPECT_EQ(count_intact(b), rec.bonds_intact) << name;
        std::snprintf(name, sizeof name, "frames/particles_%06d.vtp", k);
        const test::VtpFile p = test::read_vtp((tmp / "out" / name).string());
        EXPECT_EQ(std::stoul(p.piece.at("NumberOfPoints")), rec.active) << name;
        EXPECT_EQ(p.field("shear_displacement_m"), rec.displacement) << name;
        bytes += fs::file_size(tmp / "out" / name);
        std::snprintf(name, sizeof name, "frames/bonds_%06d.vtp", k);
        bytes += fs::file_size(tmp / "out" / name);
    }
    EXPECT_FALSE(fs::exists(tmp / "out" / "frames" / "bonds_000005.vtp"));

    // the peak frames: the record of the summary's raw peak
    std::size_t ipk = 0;
    for (std::size_t i = 0; i < r.curve.size(); ++i)
        if (r.curve[i].shear_force > r.curve[ipk].shear_force) ipk = i;
    const test::VtpFile peak = test::read_vtp((tmp / "out" / "bonds_at_peak.vtp").string());
    EXPECT_EQ(peak.field("shear_force_N"), r.summary.raw_peak_force_N);
    EXPECT_EQ(peak.field("shear_displacement_m"), r.summary.displacement_at_raw_peak_m);
    EXPECT_EQ(count_intact(peak), r.curve[ipk].bonds_intact);
    const test::VtpFile ppeak = test::read_vtp((tmp / "out" / "particles_at_peak.vtp").string());
    EXPECT_EQ(std::stoul(ppeak.piece.at("NumberOfPoints")), r.curve[ipk].active);
    bytes += fs::file_size(tmp / "out" / "bonds_at_peak.vtp") + fs::file_size(tmp / "out" / "particles_at_peak.vtp");

    const json s = load_json_file((tmp / "out" / "summary.json").string());
    ASSERT_TRUE(s.contains("vtk_frames"));
    EXPECT_EQ(s["vtk_frames"]["frames"].get<int>(), 5);
    EXPECT_EQ(s["vtk_frames"]["bytes"].get<std::uintmax_t>(), bytes);
    EXPECT_GT(s["vtk_frames"]["write_time_s"].get<double>(), 0.0);
    EXPECT_LT(s["vtk_frames"]["write_time_s"].get<double>(), s["wall_time_s"].get<double>());
    EXPECT_EQ(s["vtk_frames"]["peak_displacement_mm"].get<double>(), r.summary.displacement_at_raw_peak_m * 1e3);
}

TEST(ShearFrames, EveryBelowTheCurveIntervalIsAnError) {
    const ShearCase c = read_shear_case(tiny_bonded_case(), "tiny_bonded.json");
    ShearRunOptions o;
    o.quiet = true;
    o.vtk_every = 5e-5;  // below record_every (1e-4 m)
    try {
        (void)run_direct_shear(c, o);
        ADD_FAILURE() << "no error";
    } catch (const std::invalid_argument& e) {
        const std::string m = e.what();
        EXPECT_NE(m.find("--vtk-every 0.05 mm"), std::string::npos) << m;
        EXPECT_NE(m.find("/protocol/record_every"), std::string::npos) << m;
        EXPECT_NE(m.find("tiny_bonded.json"), std::string::npos) << m;
    }
    o.vtk_every = std::nan("");
    EXPECT_THROW((void)run_direct_shear(c, o), std::invalid_argument);
}

}  // namespace
}  // namespace shearlab
