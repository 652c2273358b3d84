// Measured curves: the CSV and DST-1 .ini readers on small files written here
// (the good case and each refusal, whose message must name the file and the
// line or section), on the real Enschede sand files in ../shared (skipped
// when that folder is absent: the files have no licence and are never copied
// into the repository), and the preparation steps against hand numbers.
#include <gtest/gtest.h>

#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <numbers>
#include <random>
#include <sstream>
#include <string>
#include <system_error>
#include <tuple>
#include <vector>

#include "study/io/measured_curve.hpp"

namespace shearlab {
namespace {

namespace fs = std::filesystem;

// One folder per test process for the files the tests write, removed at exit.
struct Scratch {
    fs::path dir = fs::temp_directory_path() / ("shearlab_measured_" + std::to_string(::getpid()));
    Scratch() { fs::create_directories(dir); }
    ~Scratch() {
        std::error_code ec;
        fs::remove_all(dir, ec);
    }
};

fs::path scratch_dir() {
    static const Scratch s;
    return s.dir;
}

std::string write_file(const std::string& name, const std::string& text) {
    const fs::path p = scratch_dir() / name;
    std::ofstream(p, std::ios::binary) << text;
    return p.string();
}

// 25 rows of x (mm), F (N), v (mm) and an unused column; x = 0.1 i.
std::string csv_text(std::size_t rows = 25) {
    std::ostringstream os;
    os << "x_mm,F_N,v_mm,note\n";
    for (std::size_t i = 0; i < rows; ++i) os << 0.1 * static_cast<double>(i) << "," << 10.0 * static_cast<double>(i) << "," << -0.01 * static_cast<double>(i) << ",a\n";
    return os.str();
}

CsvReadOptions csv_options() {
    CsvReadOptions o;
    o.columns.displacement = "x_mm";
    o.columns.shear_force = "F_N";
    o.columns.vertical_displacement = "v_mm";
    return o;
}

// The same rows under names that state no unit, for reading in other units
// (a name that states one must agree with the unit it is read in).
std::string plain_csv_text(std::size_t rows = 25) {
    const std::string t = csv_text(rows);
    return "x,F,v,note" + t.substr(t.find('\n'));
}

CsvReadOptions plain_csv_options() {
    CsvReadOptions o;
    // (single-character names built as strings: GCC 12 warns falsely on
    // assigning one-character literals, -Wrestrict)
    o.columns.displacement = std::string(1, 'x');
    o.columns.shear_force = std::string(1, 'F');
    o.columns.vertical_displacement = std::string(1, 'v');
    return o;
}

// The message of the MeasuredDataError the reader throws ("" when it reads).
template <class F>
std::string error_of(F&& read) {
    try {
        (void)read();
    } catch (const MeasuredDataError& e) {
        return e.what();
    }
    return "";
}

std::string csv_error(const std::string& name, const std::string& text, const CsvReadOptions& o = csv_options()) {
    const std::string p = write_file(name, text);
    return error_of([&] { return read_measured_csv(p, o); });
}

bool contains(const std::string& s, const std::string& part) { return s.find(part) != std::string::npos; }

TEST(MeasuredCsv, ReadsColumnsInSiUnits) {
    const std::string p = write_file("good.csv", plain_csv_text());
    CsvReadOptions o = plain_csv_options();
    o.columns.force_unit = "kN";
    o.normal_load_N = 441.45;
    const MeasuredTest t = read_measured_csv(p, o);
    ASSERT_EQ(t.size(), 25u);
    EXPECT_EQ(t.format, "csv");
    EXPECT_DOUBLE_EQ(t.displacement_m[3], 0.3e-3);
    EXPECT_DOUBLE_EQ(t.shear_force_N[3], 30e3);  // 30 kN
    EXPECT_DOUBLE_EQ(t.vertical_displacement_m[3], -0.03e-3);
    EXPECT_DOUBLE_EQ(*t.normal_load_N, 441.45);
    EXPECT_TRUE(t.preparation.empty());
}

// A US or older lab's units: inches, pounds-force, kilograms-force, psi,
// each against its definition (1 in = 25.4 mm; 1 lbf = 0.45359237 kg x
// 9.80665 m/s^2; 1 psi = 1 lbf / in^2 = 6894.757 Pa).
TEST(MeasuredCsv, InchesPoundsForceAndPsi) {
    EXPECT_DOUBLE_EQ(length_unit_factor("in"), 25.4e-3);
    EXPECT_DOUBLE_EQ(force_unit_factor("lbf"), 0.45359237 * 9.80665);
    EXPECT_DOUBLE_EQ(force_unit_factor("kgf"), 9.80665);
    EXPECT_NEAR(stress_unit_factor("psi"), 6894.757293168, 1e-6);
    const std::string p = write_file("us.csv", plain_csv_text());
    CsvReadOptions o = plain_csv_options();
    o.columns.displacement_unit = "in";
    o.columns.force_unit = "lbf";
    const MeasuredTest t = read_measured_csv(p, o);
    EXPECT_DOUBLE_EQ(t.displacement_m[3], 0.3 * 25.4e-3);
    EXPECT_DOUBLE_EQ(t.shear_force_N[3], 30.0 * 4.4482216152605);
}

TEST(MeasuredCsv, MetresAndMicrometres) {
    EXPECT_DOUBLE_EQ(length_unit_factor("m"), 1.0);
    EXPECT_DOUBLE_EQ(length_unit_factor("um"), 1e-6);
    const std::string p = write_file("um.csv", plain_csv_text());
    CsvReadOptions o = plain_csv_options();
    o.columns.displacement_unit = "um";
    EXPECT_DOUBLE_EQ(read_measured_csv(p, o).displacement_m[2], 0.2e-6);
    o.columns.displacement_unit = "inch";
    EXPECT_TRUE(contains(error_of([&] { return read_measured_csv(p, o); }), "unknown length unit 'inch'"));
}

TEST(MeasuredCsv, SemicolonAndTabSeparatorsFoundFromTheHeader) {
    std::string semi = csv_text(), tab = csv_text();
    std::replace(semi.begin(), semi.end(), ',', ';');
    std::replace(tab.begin(), tab.end(), ',', '\t');
    for (const auto& [name, text] : {std::pair{"semi.csv", semi}, std::pair{"tab.csv", tab}}) {
        const MeasuredTest t = read_measured_csv(write_file(name, text), csv_options());
        ASSERT_EQ(t.size(), 25u) << name;
        EXPECT_DOUBLE_EQ(t.shear_force_N[4], 40.0) << name;
        EXPECT_DOUBLE_EQ(t.vertical_displacement_m[4], -0.04e-3) << name;
    }
    // a separator given explicitly is taken as given: the semicolon file read
    // with "," has one column, named by the whole header
    CsvReadOptions o = csv_options();
    o.columns.delimiter = ",";
    EXPECT_TRUE(contains(csv_error("semi2.csv", semi, o), "the header has no displacement column 'x_mm'"));
    o.columns.delimiter = "|";
    EXPECT_TRUE(contains(csv_error("semi3.csv", semi, o), "unknown delimiter '|'"));
    // decimal commas with semicolons between the fields
    const std::string euro = "x_mm;F_N;v_mm\n0;0;0\n" + [] {
        std::string rows;
        for (int i = 1; i < 25; ++i) rows += std::to_string(i) + ",25;" + std::to_string(10 * i) + ",5;-0,01\n";
        return rows;
    }();
    o = csv_options();
    o.columns.decimal = ",";
    const MeasuredTest e = read_measured_csv(write_file("euro.csv", euro), o);
    ASSERT_EQ(e.size(), 25u);
    EXPECT_DOUBLE_EQ(e.displacement_m[3], 3.25e-3);
    EXPECT_DOUBLE_EQ(e.shear_force_N[3], 30.5);
    // read with the decimal point, "3,25" is text in a number; a comma mark with
    // comma separators cannot be split
    EXPECT_TRUE(contains(csv_error("euro2.csv", euro, csv_options()), "column 'x_mm'"));
    o.columns.delimiter = ",";
    EXPECT_TRUE(contains(csv_error("euro3.csv", csv_text(), o), "needs another field separator"));
    // found from the header: a decimal comma rules ',' out (header names with
    // commas in them), and separators inside quotes do not count
    std::string named = euro;
    named.replace(0, named.find('\n'), "x, mm;F, N;v, mm");
    o = csv_options();
    o.columns.displacement = "x, mm";
    o.columns.shear_force = "F, N";
    o.columns.vertical_displacement = "v, mm";
    o.columns.decimal = ",";
    EXPECT_DOUBLE_EQ(read_measured_csv(write_file("named.csv", named), o).shear_force_N[3], 30.5);
    std::string quoted = csv_text();
    quoted.replace(0, quoted.find('\n'), "\"x; mm\",\"F; N\",v_mm,note");
    o = csv_options();
    o.columns.displacement = "x; mm";
    o.columns.shear_force = "F; N";
    EXPECT_DOUBLE_EQ(read_measured_csv(write_file("quoted.csv", quoted), o).shear_force_N[4], 40.0);
}

TEST(MeasuredCsv, AShearStressColumnBecomesTheForceOnTheBoxArea) {
    // tau = 10 i kPa at x = 0.1 i mm in a 60 mm square box: F = tau W (W - x)
    // (corrected) or tau W^2 (initial); a round box of diameter D takes the
    // two-circle overlap
    const std::string p = write_file("stress.csv", plain_csv_text());
    CsvReadOptions o = plain_csv_options();
    o.columns.shear_force.clear();
    o.columns.shear_stress = std::string(1, 'F');  // the column's name; its values are read as kPa
    o.columns.stress_area = "corrected";
    o.specimen_width_m = 0.06;
    MeasuredTest t = read_measured_csv(p, o);
    EXPECT_NEAR(t.shear_force_N[10], 100e3 * 0.06 * (0.06 - 1e-3), 1e-9);
    o.columns.stress_area = "initial";
    t = read_measured_csv(p, o);
    EXPECT_NEAR(t.shear_force_N[10], 100e3 * 0.06 * 0.06, 1e-9);
    o.columns.stress_area = "corrected";
    o.box_shape = BoxShape::circular;
    t = read_measured_csv(p, o);
    EXPECT_NEAR(t.shear_force_N[10], 100e3 * shear_plane_area(BoxShape::circular, 0.06, 1e-3), 1e-9);
    EXPECT_LT(shear_plane_area(BoxShape::circular, 0.06, 1e-3), std::numbers::pi * 0.03 * 0.03);
    // without the area it was computed with, or without a width: refused
    o.columns.stress_area.clear();
    EXPECT_TRUE(contains(error_of([&] { return read_measured_csv(p, o); }), "stress_area"));
    o.columns.stress_area = "initial";
    o.specimen_width_m.reset();
    EXPECT_TRUE(contains(error_of([&] { return read_measured_csv(p, o); }), "specimen's width"));
    // a displacement past the box's width leaves no plane: refused with its line
    o.specimen_width_m = 0.002;  // 2 mm: the record reaches 2.4 mm
    o.columns.stress_area = "corrected";
    EXPECT_TRUE(contains(error_of([&] { return read_measured_csv(p, o); }), "leaves no shearing plane"));
    EXPECT_TRUE(contains(error_of([&] { return read_measured_csv(p, o); }), "stress.csv:22"));
    o.columns.stress_area = "initial";
    o.specimen_width_m = 0.06;
    o.columns.stress_unit = "ksi";
    EXPECT_TRUE(contains(error_of([&] { return read_measured_csv(p, o); }), "unknown stress unit 'ksi'"));
}

TEST(MeasuredCsv, MissingHeaderColumnNamesTheLine) {
    CsvReadOptions o = csv_options();
    o.columns.shear_force = "force_N";
    const std::string e = csv_error("nocol.csv", csv_text(), o);
    EXPECT_TRUE(contains(e, "nocol.csv:1: the header has no shear force column 'force_N'")) << e;
    EXPECT_TRUE(contains(e, "'x_mm', 'F_N', 'v_mm', 'note'")) << e;
}

TEST(MeasuredCsv, MissingAndExtraFieldsNameTheLine) {
    std::string text = csv_text();
    const std::string missing = text.substr(0, text.find("0.5,50")) + "0.5,50,-0.05\n" + "0.6,60,-0.06,a\n";
    std::string e = csv_error("missing.csv", missing);
    EXPECT_TRUE(contains(e, "missing.csv:7: 3 fields where the header (line 1) has 4: a missing column")) << e;
    const std::string extra = text.substr(0, text.find("0.5,50")) + "0.5,50,-0.05,a,b\n";
    e = csv_error("extra.csv", extra);
    EXPECT_TRUE(contains(e, "extra.csv:7: 5 fields where the header (line 1) has 4: an extra column")) << e;
}

TEST(MeasuredCsv, TextNanAndInfAreRefused) {
    const std::string base = csv_text();
    const auto with_row = [&](const std::string& row) {
        return base.substr(0, base.find("0.3,30")) + row + "\n" + base.substr(base.find("0.4,40"));
    };
    std::string e = csv_error("text.csv", with_row("0.3,3O,-0.03,a"));  // letter O
    EXPECT_TRUE(contains(e, "text.csv:5: column 'F_N': '3O' is not a number")) << e;
    EXPECT_FALSE(contains(e, "decimal comma")) << e;
    // a semicolon file written with decimal commas, read with the default "." : the hint names the key
    std::string semi = with_row("0.3,30.5,-0.03,a");
    for (char& ch : semi)
        if (ch == ',') ch = ';';
    for (std::size_t at = semi.find('.'); at != std::string::npos; at = semi.find('.', at + 1)) semi[at] = ',';
    e = csv_error("comma.csv", semi);
    EXPECT_TRUE(contains(e, "is not a number (a decimal comma? set \"decimal\": \",\"")) << e;
    e = csv_error("nan.csv", with_row("0.3,nan,-0.03,a"));
    EXPECT_TRUE(contains(e, "nan.csv:5: column 'F_N': 'nan' is not a finite number")) << e;
    e = csv_error("inf.csv", with_row("0.3,30,-inf,a"));
    EXPECT_TRUE(contains(e, "inf.csv:5: column 'v_mm': '-inf' is not a finite number")) << e;
    e = csv_error("empty.csv", with_row("0.3,,-0.03,a"));
    EXPECT_TRUE(contains(e, "empty.csv:5: column 'F_N': an empty field")) << e;
}

TEST(MeasuredCsv, NonIncreasingDisplacementNamesBothLines) {
    const std::string base = csv_text();
    const std::string text = base.substr(0, base.find("0.3,30")) + "0.2,30,-0.03,a\n" + base.substr(base.find("0.4,40"));
    const std::string e = csv_error("back.csv", text);
    EXPECT_TRUE(contains(e, "back.csv:5: displacement 0.2 mm is not greater than 0.2 mm on line 4")) << e;
}

TEST(MeasuredCsv, TooFewPointsLooksAborted) {
    const std::string e = csv_error("short.csv", csv_text(7));
    EXPECT_TRUE(contains(e, "short.csv: 7 points (to 0.6 mm), fewer than the minimum of 20")) << e;
    EXPECT_TRUE(contains(e, "looks aborted")) << e;
}

TEST(MeasuredCsv, TruncatedLastLine) {
    std::string text = csv_text();
    text = text.substr(0, text.size() - 8);  // "2.4,240,-0.24,a\n" cut inside the row
    const std::string e = csv_error("cut.csv", text);
    EXPECT_TRUE(contains(e, "cut.csv:26:")) << e;
    EXPECT_TRUE(contains(e, "the file looks truncated")) << e;
}

TEST(MeasuredCsv, UnreadableFile) {
    const std::string e = error_of([] { return read_measured_csv("/nonexistent/x.csv"); });
    EXPECT_EQ(e, "/nonexistent/x.csv: cannot open the file");
}

// A DST-1 file in the layout of the real ones, with n shearing points.
std::string ini_text(std::size_t n, const std::string& force_override = "") {
    std::ostringstream x, f, v;
    for (std::size_t i = 0; i < n; ++i) {
        const char* sep = i == 0 ? "" : ",";
        x << sep << 0.011415 * static_cast<double>(i);
        f << sep << 2.0 * static_cast<double>(i);
        v << sep << -0.001 * static_cast<double>(i);
    }
    std::ostringstream os;
    os << "[Test Data]\nMachine=\"DST-1\"\n\n[Physical Properties]\nSample Height=25.000000\nSample Weight=147.090000\n"
       << "\n[Apparatus Sizes]\nBox Area=3600.000000\nLever Ratio=10.000000\n\n[Consolidation Stage]\n"
       << "Stress Applied=122.625000\nWeight Applied=45.000000\n\n[Shearing Stage]\nRate of Shear Displacement=0.028578\n"
       << "Weight Applied=45.000000\nHorizontal Displacement=\"" << x.str() << "\"\nForce=\""
       << (force_override.empty() ? f.str() : force_override) << "\"\nVertical Displacement=\"" << v.str() << "\"";
    return os.str();
}

std::string ini_error(const std::string& name, const std::string& text, const Dst1ReadOptions& o = {}) {
    const std::string p = write_file(name, text);
    return error_of([&] { return read_measured_dst1(p, o); });
}

TEST(MeasuredDst1, ReadsHeaderAndArraysInSi) {
    const std::string p = write_file("good.ini", ini_text(30));
    const MeasuredTest t = read_measured_dst1(p);
    ASSERT_EQ(t.size(), 30u);
    EXPECT_EQ(t.stage, "Shearing Stage");
    EXPECT_DOUBLE_EQ(t.displacement_m[2], 0.02283e-3);
    EXPECT_DOUBLE_EQ(t.shear_force_N[2], 4.0);
    EXPECT_DOUBLE_EQ(t.vertical_displacement_m[2], -0.002e-3);
    EXPECT_DOUBLE_EQ(*t.specimen_height_m, 0.025);
    EXPECT_DOUBLE_EQ(*t.specimen_mass_kg, 0.14709);
    EXPECT_DOUBLE_EQ(*t.specimen_width_m, 0.06);  // sqrt(3600 mm^2)
    EXPECT_DOUBLE_EQ(*t.normal_load_N, 45.0 * 9.81);
    EXPECT_DOUBLE_EQ(*t.normal_stress_Pa, 122625.0);
    EXPECT_NEAR(*t.shear_rate_m_per_s, 0.028578e-3 / 60.0, 1e-20);
    EXPECT_TRUE(t.notes.empty());  // 45 kg x 9.81 / 3600 mm^2 = 122.625 kPa exactly
}

TEST(MeasuredDst1, AHeaderValueNotEnteredIsNotedANegativeOneRefused) {
    // the DST-1 writes 0 for a value not entered: not read, and noted
    std::string text = ini_text(30);
    text.replace(text.find("Sample Height=25.000000"), 23, "Sample Height=0.000000");
    const MeasuredTest t = read_measured_dst1(write_file("zero.ini", text));
    EXPECT_FALSE(t.specimen_height_m);
    ASSERT_EQ(t.notes.size(), 1u);
    EXPECT_TRUE(contains(t.notes[0], "Sample Height is 0")) << t.notes[0];
    // a negative one is no value at all: refused with its line
    text = ini_text(30);
    text.replace(text.find("Box Area=3600.000000"), 20, "Box Area=-3600.000000");
    std::string e = ini_error("negative.ini", text);
    EXPECT_TRUE(contains(e, "negative.ini:9")) << e;
    EXPECT_TRUE(contains(e, "Box Area")) << e;
    EXPECT_TRUE(contains(e, "expected a positive value")) << e;
    // a height in m, an area in m^2: the DST-1 writes mm and mm^2
    text = ini_text(30);
    text.replace(text.find("Sample Height=25.000000"), 23, "Sample Height=0.025000");
    e = ini_error("metres.ini", text);
    EXPECT_TRUE(contains(e, "Sample Height")) << e;
    EXPECT_TRUE(contains(e, "expected a value in mm")) << e;
    text = ini_text(30);
    text.replace(text.find("Box Area=3600.000000"), 20, "Box Area=0.003600");
    e = ini_error("square_metres.ini", text);
    EXPECT_TRUE(contains(e, "square_metres.ini:9")) << e;
    EXPECT_TRUE(contains(e, "mm^2")) << e;
}

TEST(MeasuredCsv, ValuesNoShearTestRecordsAreRefused) {
    // a unit given wrong or a corrupted number: refused with the line
    std::string text = csv_text();
    text.replace(text.find("\n0.5,50,"), 8, "\n0.5,1e300,");
    std::string e = csv_error("huge_force.csv", text);
    EXPECT_TRUE(contains(e, "huge_force.csv:7")) << e;
    EXPECT_TRUE(contains(e, "at most 1e7 N")) << e;
    // millimetres read as metres: 2.4 m of travel
    CsvReadOptions metres = plain_csv_options();
    metres.columns.displacement_unit = "m";
    e = csv_error("metres.csv", plain_csv_text(), metres);
    EXPECT_TRUE(contains(e, "check the displacement unit")) << e;
    EXPECT_TRUE(contains(e, "metres.csv:26")) << e;
    // in mm it reads
    EXPECT_EQ(csv_error("mm.csv", csv_text()), "");
}

TEST(MeasuredDst1, UnclosedQuoteAtTheEndLooksTruncated) {
    std::string text = ini_text(30);
    text = text.substr(0, text.size() - 20);
    const std::string e = ini_error("cut.ini", text);
    EXPECT_TRUE(contains(e, "cut.ini:21: [Shearing Stage] Vertical Displacement: the quoted value is not closed")) << e;
    EXPECT_TRUE(contains(e, "looks truncated")) << e;
}

TEST(MeasuredDst1, MissingForceArrayNamesTheSection) {
    std::string text = ini_text(30);
    text = text.substr(0, text.find("Force=\""));
    const std::string e = ini_error("noforce.ini", text);
    EXPECT_TRUE(contains(e, "noforce.ini: [Shearing Stage]: no 'Force' array")) << e;
}

TEST(MeasuredDst1, ArraysOfDifferentLengths) {
    std::ostringstream f;
    for (int i = 0; i < 29; ++i) f << (i ? "," : "") << i;
    const std::string e = ini_error("lengths.ini", ini_text(30, f.str()));
    EXPECT_TRUE(contains(e, "lengths.ini: [Shearing Stage]: Horizontal Displacement has 30 values (line 19), Force 29 (line 20)")) << e;
}

// "0,1,2,<bad>,4,5,...,29"
std::string force_with(const std::string& bad) {
    std::ostringstream os;
    os << "0,1,2," << bad;
    for (int i = 4; i < 30; ++i) os << ',' << i;
    return os.str();
}

TEST(MeasuredDst1, TextAndNanInAnArray) {
    std::string e = ini_error("text.ini", ini_text(30, force_with("x7")));
    EXPECT_TRUE(contains(e, "text.ini:20: [Shearing Stage] Force: value 4 of 30: 'x7' is not a number")) << e;
    e = ini_error("nan.ini", ini_text(30, force_with("NaN")));
    EXPECT_TRUE(contains(e, "nan.ini:20: [Shearing Stage] Force: value 4 of 30: 'NaN' is not a finite number")) << e;
}

TEST(MeasuredDst1, MissingStageListsTheSections) {
    Dst1ReadOptions o;
    o.stage = "Shearing Stage2";
    const std::string e = ini_error("stage.ini", ini_text(30), o);
    EXPECT_TRUE(contains(e, "stage.ini: no section [Shearing Stage2] (sections: [Test Data], [Physical Properties]")) << e;
}

TEST(MeasuredDst1, ShortStageNamesTheOtherStage) {
    std::string text = ini_text(7);
    const std::string later = ini_text(30);
    text += "\n[Shearing Stage1]\n" + later.substr(later.find("Rate of Shear"));
    const std::string e = ini_error("restart.ini", text);
    EXPECT_TRUE(contains(e, "restart.ini: [Shearing Stage]: 7 points (to 0.06849 mm), fewer than the minimum of 20: the test looks aborted")) << e;
    EXPECT_TRUE(contains(e, "the file also holds [Shearing Stage1] with 30 points")) << e;
    Dst1ReadOptions o;
    o.stage = "Shearing Stage1";
    EXPECT_EQ(read_measured_dst1(write_file("restart.ini", text), o).size(), 30u);
}

TEST(MeasuredDst1, MalformedLines) {
    std::string e = ini_error("bad1.ini", "[Test Data]\nMachine \"DST-1\"\n");
    EXPECT_TRUE(contains(e, "bad1.ini:2: expected '[Section]' or 'key=value'")) << e;
    e = ini_error("bad2.ini", "[Test Data\nMachine=\"DST-1\"\n");
    EXPECT_TRUE(contains(e, "bad2.ini:1: a section header without its closing ']'")) << e;
    e = ini_error("bad3.ini", ini_text(30) + "\n[Shearing Stage]\n");
    EXPECT_TRUE(contains(e, "bad3.ini:22: section [Shearing Stage] appears a second time (first at line 16)")) << e;
}

// ----------------------------------------------------------- preparation --

MeasuredTest hand_test() {
    MeasuredTest t;
    t.source = "hand";
    t.displacement_m = {0.001e-3, 0.5e-3, 1.0e-3, 2.0e-3, 3.001e-3};
    t.shear_force_N = {-1.0, -2.0, 100.0, 300.0, 250.0};
    t.vertical_displacement_m = {-0.01e-3, -0.02e-3, -0.05e-3, 0.0, 0.1e-3};
    t.specimen_width_m = 0.06;
    t.normal_load_N = 441.0;
    return t;
}

TEST(MeasuredPreparation, EachStepAgainstHandNumbers) {
    PreparationOptions o;
    o.zero_force_points = 2;  // the second point is 0.499 mm on: offset -1 N, the first point's
    o.displacement_origin = true;
    o.resample_step_m = 0.75e-3;  // record 3.0 mm long after the origin: 0, 0.75, 1.5, 2.25, 3.0 mm
    o.stresses = true;
    const MeasuredTest t = prepare_measured(hand_test(), o);
    ASSERT_EQ(t.size(), 5u);
    EXPECT_NEAR(t.displacement_m[1], 0.75e-3, 1e-15);
    // x = 0.75 mm sits at 0.751 mm of the original record: between 0.5 (-2 N) and
    // 1.0 (100 N): -2 + 102 (0.251 / 0.5) = 49.204 N, + 1 offset = 50.204 N.
    EXPECT_NEAR(t.shear_force_N[1], 50.204, 1e-9);
    // 2.25 mm is 2.251 mm originally: 300 - 50 (0.251 / 1.001) + 1.
    EXPECT_NEAR(t.shear_force_N[3], 300.0 - 50.0 * 0.251 / 1.001 + 1.0, 1e-9);
    // Vertical from its first value -0.01 mm: at 0.751 mm, -0.02 - 0.03 (0.502) + 0.01 = -0.02506 mm.
    EXPECT_NEAR(t.vertical_displacement_m[1], -0.02506e-3, 1e-15);
    // A(2.25 mm) = 60 (60 - 2.25) mm^2 = 3465 mm^2.
    EXPECT_NEAR(t.area_m2[3], 3465e-6, 1e-15);
    EXPECT_NEAR(t.shear_stress_Pa[3], t.shear_force_N[3] / 3465e-6, 1e-6);
    EXPECT_NEAR(t.normal_stress_series_Pa[0], 441.0 / 3600e-6, 1e-6);
    EXPECT_NEAR(t.normal_stress_series_Pa[4], 441.0 / (60.0 * 57.0 * 1e-6), 1e-6);
    ASSERT_EQ(t.preparation.size(), 4u);
    EXPECT_EQ(t.preparation[0].name, "force_zero_offset");
    EXPECT_TRUE(contains(t.preparation[0].detail, "subtracted -1 N, the mean force of the first 1 point (of 2 asked"))
        << t.preparation[0].detail;
    EXPECT_EQ(t.preparation[1].name, "displacement_origin");
    EXPECT_EQ(t.preparation[2].name, "resample");
    EXPECT_TRUE(contains(t.preparation[2].detail, "from 5 points onto 5 with step 0.75 mm")) << t.preparation[2].detail;
    EXPECT_EQ(t.preparation[3].name, "stresses");
}

// The force zero offset takes the first points within 0.03 mm of the first
// displacement: before the shear resistance builds up. A record read every
// 0.01 mm gives it its first 3 points; one read every 0.11 mm (its second
// point on the rising limb, at 61 N) only its first, where the mean of 3 took
// 54 N off the whole record. An offset above 2 % of the peak is noted.
TEST(MeasuredPreparation, ForceZeroOffsetBeforeTheShearResistanceBuildsUp) {
    MeasuredTest fine;
    fine.source = "fine";
    fine.displacement_m = {0.0, 0.01e-3, 0.02e-3, 0.1e-3, 1.0e-3};
    fine.shear_force_N = {-0.4, -0.2, -0.6, 40.0, 300.0};
    PreparationOptions o;
    o.zero_force_points = 3;
    const MeasuredTest f = prepare_measured(fine, o);
    EXPECT_NEAR(f.shear_force_N[4], 300.4, 1e-12);  // -0.4 N, the mean of the first 3
    EXPECT_TRUE(contains(f.preparation[0].detail, "the first 3 points")) << f.preparation[0].detail;
    EXPECT_TRUE(f.notes.empty());

    MeasuredTest coarse;
    coarse.source = "coarse";
    coarse.displacement_m = {0.0, 0.114e-3, 0.228e-3, 1.0e-3};
    coarse.shear_force_N = {-0.4, 61.0, 102.0, 350.0};
    const MeasuredTest c = prepare_measured(coarse, o);
    EXPECT_NEAR(c.shear_force_N[1], 61.4, 1e-12);
    EXPECT_TRUE(contains(c.preparation[0].detail, "first 1 point (of 3 asked")) << c.preparation[0].detail;
    EXPECT_TRUE(c.notes.empty());

    MeasuredTest high = fine;
    high.source = "high";
    for (double& v : high.shear_force_N) v += 20.0;  // a 20 N zero, 6.2 % of the 320 N peak
    const MeasuredTest h = prepare_measured(high, o);
    EXPECT_NEAR(h.shear_force_N[4], 300.4, 1e-12);
    ASSERT_EQ(h.notes.size(), 1u);
    EXPECT_TRUE(contains(h.notes[0], "% of the peak")) << h.notes[0];
    EXPECT_TRUE(contains(h.notes[0], "/preparation/zero_force_points")) << h.notes[0];

    // Starts of the Enschede files, read every 0.0114 mm up to about 1.4 mm
    // (a smooth rise to the peak, readings quantised to 0.36 N as the
    // files'). A dense specimen under a high load resists at the second
    // reading (7_630N: 0, 58, 90 N; peak 720 N): the mean of 3 took 49.4 N
    // off the whole record, 6.9 % of its peak; the reading that departs by
    // more than 1 % of the peak (7.2 N) ends the points, so the first alone
    // is used. 1_180N rises at the third (-1.81, -1.81, 6.53 N; peak 183 N):
    // the first two.
    const auto record = [](std::vector<double> start, double peak, double x_peak, double sd, unsigned seed) {
        MeasuredTest t;
        t.source = "record";
        std::mt19937_64 g(seed);
        std::normal_distribution<double> noise(0.0, sd);
        for (int i = 0; i < 130; ++i) {
            const double x = 0.011415e-3 * i;
            const double fx = peak * std::sin(0.5 * std::numbers::pi * std::min(1.0, x / x_peak));
            t.displacement_m.push_back(x);
            t.shear_force_N.push_back(std::round((fx + noise(g)) / 0.362582) * 0.362582);
        }
        for (std::size_t i = 0; i < start.size(); ++i) t.shear_force_N[i] = start[i];
        return t;
    };
    const MeasuredTest dense = record({0.0, 58.013056, 90.282818}, 720.1, 1.39e-3, 0.0, 1);
    const MeasuredTest d = prepare_measured(dense, o);
    EXPECT_NEAR(d.shear_force_N[1], 58.013056, 1e-12);
    EXPECT_TRUE(contains(d.preparation[0].detail, "first 1 point (of 3 asked: the next departs from the first by more than 7.201 N, the larger of 1 % of the peak"))
        << d.preparation[0].detail;
    EXPECT_TRUE(d.notes.empty());
    const MeasuredTest loose = record({-1.812908, -1.812908, 6.526469}, 183.1, 0.98e-3, 0.0, 2);
    const MeasuredTest l = prepare_measured(loose, o);
    EXPECT_NEAR(l.shear_force_N[2], 6.526469 + 1.812908, 1e-12);
    EXPECT_TRUE(contains(l.preparation[0].detail, "first 2 points (of 3 asked: the next departs")) << l.preparation[0].detail;
    // A noisy record (sd 2 % of a 300 N peak): the noise alone does not end
    // the points (3 sd of a difference of two readings, 25 N, not 1 % of the
    // peak), so the mean of 3 keeps its lower scatter.
    const MeasuredTest noisy = record({}, 300.0, 1.0e-3, 6.0, 3);
    const MeasuredTest n = prepare_measured(noisy, o);
    EXPECT_TRUE(contains(n.preparation[0].detail, "the mean force of the first 3 points")) << n.preparation[0].detail;
}

TEST(MeasuredPreparation, StepsOffLeaveTheRecord) {
    const MeasuredTest a = hand_test();
    const MeasuredTest t = prepare_measured(a, PreparationOptions{});
    EXPECT_EQ(t.displacement_m, a.displacement_m);
    EXPECT_EQ(t.shear_force_N, a.shear_force_N);
    EXPECT_TRUE(t.preparation.empty());
    EXPECT_TRUE(t.area_m2.empty());
}

TEST(MeasuredPreparation, NoAreaCorrectionAndStressFromTheFile) {
    MeasuredTest a = hand_test();
    a.normal_load_N.reset();
    a.normal_stress_Pa = 100e3;  // load = 100 kPa x 3600 mm^2 = 360 N
    PreparationOptions o;
    o.stresses = true;
    o.area_correction = false;
    const MeasuredTest t = prepare_measured(a, o);
    EXPECT_DOUBLE_EQ(t.area_m2[4], 3600e-6);
    EXPECT_NEAR(t.normal_stress_series_Pa[4], 100e3, 1e-6);
    EXPECT_TRUE(contains(t.preparation[0].detail, "normal load 360 N")) << t.preparation[0].detail;
}

TEST(MeasuredPreparation, CircularArea) {
    const double d = 0.06;
    EXPECT_NEAR(shear_plane_area(BoxShape::circular, d, 0.0), std::numbers::pi * d * d / 4.0, 1e-15);
    // u = 1/2: D^2/2 (acos 0.5 - 0.5 sqrt 0.75) = D^2/2 (pi/3 - sqrt3/4).
    EXPECT_NEAR(shear_plane_area(BoxShape::circular, d, d / 2.0),
                0.5 * d * d * (std::numbers::pi / 3.0 - std::sqrt(3.0) / 4.0), 1e-15);
    EXPECT_THROW((void)shear_plane_area(BoxShape::square, d, d), std::invalid_argument);
}

TEST(MeasuredPreparation, RefusalsNameTheSource) {
    MeasuredTest a = hand_test();
    a.specimen_width_m.reset();
    PreparationOptions o;
    o.stresses = true;
    try {
        (void)prepare_measured(a, o);
        FAIL() << "stresses without a width were accepted";
    } catch (const std::invalid_argument& e) {
        EXPECT_TRUE(contains(e.what(), "hand: preparation: stresses need the specimen width")) << e.what();
    }
    PreparationOptions k;
    k.zero_force_points = 6;
    EXPECT_THROW((void)prepare_measured(hand_test(), k), std::invalid_argument);
    PreparationOptions h;
    h.resample_step_m = 5e-3;
    EXPECT_THROW((void)prepare_measured(hand_test(), h), std::invalid_argument);
}

// ------------------------------------------------------- the real files --

const fs::path k_enschede = fs::path(SHEARLAB_SOURCE_DIR) / ".." / "shared" / "research" / "measured" /
                            "enschede_sand_utwente_ASM";

bool shared_present() { return fs::exists(k_enschede / "raw_ini"); }
std::string shared_missing() {
    return "the measured Enschede sand files are not at " + k_enschede.string() +
           " (../shared/research/measured is not part of the repository)";
}

TEST(MeasuredRealFiles, Enschede2_450N) {
    if (!shared_present()) GTEST_SKIP() << shared_missing();
    const MeasuredTest t = read_measured_dst1((k_enschede / "raw_ini" / "2_450N.ini").string());
    ASSERT_EQ(t.size(), 291u);
    const auto ipk = static_cast<std::size_t>(std::max_element(t.shear_force_N.begin(), t.shear_force_N.end()) -
                                              t.shear_force_N.begin());
    // SOURCE.md: peak 355.3 N at 1.42 mm, 122.6 kPa, H0 25 mm, 147.09 g.
    EXPECT_NEAR(t.shear_force_N[ipk], 355.33, 0.01);
    EXPECT_NEAR(t.displacement_m[ipk], 1.42e-3, 0.01e-3);
    EXPECT_NEAR(*t.normal_stress_Pa, 122625.0, 1e-6);
    EXPECT_NEAR(*t.normal_load_N, 441.45, 1e-9);
    EXPECT_DOUBLE_EQ(*t.specimen_height_m, 0.025);
    EXPECT_NEAR(*t.specimen_mass_kg, 0.14709, 1e-12);
    EXPECT_TRUE(t.notes.empty());
    // The CSV copy holds the same arrays.
    CsvReadOptions o;
    o.columns.vertical_displacement = "vertical_displacement_mm";
    const MeasuredTest c = read_measured_csv((k_enschede / "csv" / "2_450N.csv").string(), o);
    ASSERT_EQ(c.size(), t.size());
    for (std::size_t i = 0; i < t.size(); ++i) {
        EXPECT_NEAR(c.displacement_m[i], t.displacement_m[i], 1e-12);
        EXPECT_NEAR(c.shear_force_N[i], t.shear_force_N[i], 1e-9);
        EXPECT_NEAR(c.vertical_displacement_m[i], t.vertical_displacement_m[i], 1e-12);
    }
}

TEST(MeasuredRealFiles, Enschede3_720NIsRefusedAsAborted) {
    if (!shared_present()) GTEST_SKIP() << shared_missing();
    const std::string p = (k_enschede / "raw_ini" / "3_720N.ini").string();
    const std::string e = error_of([&] { return read_measured_dst1(p); });
    EXPECT_TRUE(contains(e, "3_720N.ini: [Shearing Stage]: 7 points (to 0.06849 mm)")) << e;
    EXPECT_TRUE(contains(e, "looks aborted")) << e;
    EXPECT_TRUE(contains(e, "[Shearing Stage1] with 296 points")) << e;
    const std::string ec = error_of([&] { return read_measured_csv((k_enschede / "csv" / "3_720N.csv").string()); });
    EXPECT_TRUE(contains(ec, "7 points")) << ec;
}

TEST(MeasuredRealFiles, EveryOtherTestReads) {
    if (!shared_present()) GTEST_SKIP() << shared_missing();
    // Points and normal stress per file, from SOURCE.md's table.
    const std::vector<std::tuple<std::string, std::size_t, double>> files = {
        {"1_180N", 406, 49.05e3}, {"4_990N", 310, 269.775e3}, {"6_720N", 238, 196.2e3},
        {"7_630N", 223, 171.675e3}, {"8_810N", 265, 220.725e3}};
    for (const auto& [name, n, sigma] : files) {
        const MeasuredTest t = read_measured_dst1((k_enschede / "raw_ini" / (name + ".ini")).string());
        EXPECT_EQ(t.size(), n) << name;
        EXPECT_NEAR(*t.normal_stress_Pa, sigma, 1e-6) << name;
        EXPECT_NEAR(*t.normal_load_N / 3600e-6, sigma, 1e-6) << name;
        EXPECT_TRUE(t.has_vertical()) << name;
    }
}

// Lab exports as users bring them: each read to the same numbers as the
// plain file, or refused saying what to set.
TEST(MeasuredCsv, AUnitInAColumnsNameMustBeTheOneItIsReadIn) {
    // header "(lbf)" read in the default N: refused, naming the key to set
    std::string text = "Displacement (mm),Shear Force (lbf)\n";
    for (int i = 0; i < 25; ++i) text += std::to_string(0.1 * i) + "," + std::to_string(5.0 * i) + "\n";
    CsvReadOptions o;
    o.columns.displacement = "Displacement (mm)";
    o.columns.shear_force = "Shear Force (lbf)";
    std::string e = csv_error("lbf.csv", text, o);
    EXPECT_TRUE(contains(e, "lbf.csv:1")) << e;
    EXPECT_TRUE(contains(e, "its name says lbf, but it would be read in N")) << e;
    EXPECT_TRUE(contains(e, "\"force_unit\": \"lbf\"")) << e;
    // declared, it reads in lbf
    o.columns.force_unit = "lbf";
    EXPECT_DOUBLE_EQ(read_measured_csv(write_file("lbf2.csv", text), o).shear_force_N[4], 20.0 * 4.4482216152605);
    // "Force, N" / "[kN]" / "_mm" forms, and a unit of the wrong kind
    std::string comma = "\"Displacement, mm\",\"Force, kN\"\n";
    for (int i = 0; i < 25; ++i) comma += std::to_string(0.1 * i) + "," + std::to_string(0.01 * i) + "\n";
    CsvReadOptions oc;
    oc.columns.displacement = "Displacement, mm";
    oc.columns.shear_force = "Force, kN";
    e = csv_error("kn.csv", comma, oc);
    EXPECT_TRUE(contains(e, "its name says kN")) << e;
    oc.columns.force_unit = "kN";
    EXPECT_NEAR(read_measured_csv(write_file("kn2.csv", comma), oc).shear_force_N[4], 40.0, 1e-9);
    CsvReadOptions swapped = csv_options();
    swapped.columns.displacement = "F_N";
    swapped.columns.shear_force = "x_mm";
    e = csv_error("swapped.csv", csv_text(), swapped);
    EXPECT_TRUE(contains(e, "column 'F_N' is read as columns/displacement, a length, but its name says N, a force"))
        << e;
    // a name that states no unit this reader knows is read as declared
    EXPECT_EQ(csv_error("plain.csv", plain_csv_text(), plain_csv_options()), "");
}

TEST(MeasuredCsv, QuotedFieldsKeepTheirSeparatorsAndQuotedNumbersRead) {
    std::ostringstream os;
    os << "\"Displacement, mm\",\"Force, N\",\"note\"\n";
    for (int i = 0; i < 25; ++i) os << '"' << 0.1 * i << "\",\"" << 10.0 * i << "\",\"a, b\"\n";
    const std::string text = os.str();
    CsvReadOptions o;
    o.columns.displacement = "Displacement, mm";
    o.columns.shear_force = "Force, N";
    const MeasuredTest t = read_measured_csv(write_file("quoted.csv", text), o);
    ASSERT_EQ(t.size(), 25u);
    EXPECT_DOUBLE_EQ(t.shear_force_N[7], 70.0);
    // a quote left open
    const std::string open = "x_mm,F_N,v_mm\n0,0,0\n\"0.1,1,0\n";
    const std::string e = csv_error("open.csv", open);
    EXPECT_TRUE(contains(e, "open.csv:3: a double quote opened and not closed")) << e;
}

TEST(MeasuredCsv, TheSeparatorIsTheOneTheHeaderAndTheRowsShare) {
    // commas inside the names, ';' between the fields: ';'
    std::string text = "Displacement, mm;Force, N;Vertical, mm\n";
    for (int i = 0; i < 25; ++i)
        text += std::to_string(0.1 * i) + ";" + std::to_string(10.0 * i) + ";" + std::to_string(-0.01 * i) + "\n";
    CsvReadOptions o;
    o.columns.displacement = "Displacement, mm";
    o.columns.shear_force = "Force, N";
    o.columns.vertical_displacement = "Vertical, mm";
    const MeasuredTest t = read_measured_csv(write_file("semi_commas.csv", text), o);
    EXPECT_DOUBLE_EQ(t.shear_force_N[3], 30.0);
    // a spreadsheet's "sep=;" line names it
    std::string semi = csv_text();
    std::replace(semi.begin(), semi.end(), ',', ';');
    EXPECT_DOUBLE_EQ(read_measured_csv(write_file("sepline.csv", "sep=;\n" + semi), csv_options()).shear_force_N[3],
                     30.0);
    CsvReadOptions comma = csv_options();
    comma.columns.delimiter = ",";
    EXPECT_TRUE(contains(csv_error("sepline2.csv", "sep=;\n" + semi, comma), "contradicts columns/delimiter"));
    std::string tab = csv_text();
    std::replace(tab.begin(), tab.end(), ',', '\t');
    EXPECT_DOUBLE_EQ(read_measured_csv(write_file("septab.csv", "sep=\t\n" + tab), csv_options()).shear_force_N[3],
                     30.0);
}

TEST(MeasuredCsv, ALoggersHeaderLinesUnitsRowAndRepeatedReadings) {
    // a description above the header: refused with the hint, read with header_line
    const std::string described = "Test: 2_450N\nOperator: lab\n" + csv_text();
    std::string e = csv_error("described.csv", described);
    EXPECT_TRUE(contains(e, "columns/header_line")) << e;
    CsvReadOptions o = csv_options();
    o.columns.header_line = 3;
    EXPECT_DOUBLE_EQ(read_measured_csv(write_file("described2.csv", described), o).shear_force_N[5], 50.0);
    // a units row under the header: skipped, and checked against the declared units
    std::string units = plain_csv_text();
    units.insert(units.find('\n') + 1, "mm,N,mm,-\n");
    const MeasuredTest u = read_measured_csv(write_file("units.csv", units), plain_csv_options());
    ASSERT_EQ(u.size(), 25u);
    EXPECT_DOUBLE_EQ(u.shear_force_N[5], 50.0);
    std::string kn = plain_csv_text();
    kn.insert(kn.find('\n') + 1, "mm,kN,mm,-\n");
    e = csv_error("units_kn.csv", kn, plain_csv_options());
    EXPECT_TRUE(contains(e, "units row (line 2) says kN")) << e;
    // a row of decimal commas is not a units row: the decimal hint
    std::string euro = "x;F;v\n";
    for (int i = 0; i < 25; ++i) euro += std::to_string(i) + ",1;" + std::to_string(i) + ",5;0,0\n";
    CsvReadOptions eo = plain_csv_options();
    e = csv_error("euro_units.csv", euro, eo);
    EXPECT_TRUE(contains(e, "a decimal comma?")) << e;
    // names whose last word is no unit ("dz_n", "time_in") are read as declared
    std::string names = "x_mm,F_N,dz_n,time_in\n";
    for (int i = 0; i < 25; ++i) names += std::to_string(0.1 * i) + "," + std::to_string(i) + ",0,1\n";
    CsvReadOptions no = csv_options();
    no.columns.vertical_displacement = "dz_n";
    EXPECT_EQ(csv_error("names.csv", names, no), "");
    // repeated displacements: refused with the option named; merged by "mean"
    std::string rep = "x_mm,F_N,v_mm,note\n0,0,0,a\n";
    for (int i = 1; i < 25; ++i) {
        rep += std::to_string(0.1 * i) + "," + std::to_string(10.0 * i) + ",0,a\n";
        if (i == 5) rep += std::to_string(0.1 * i) + "," + std::to_string(10.0 * i + 4.0) + ",0.002,a\n";
    }
    e = csv_error("repeated.csv", rep);
    EXPECT_TRUE(contains(e, "\"repeated_displacement\": \"mean\"")) << e;
    o = csv_options();
    o.columns.repeated_displacement = "mean";
    const MeasuredTest m = read_measured_csv(write_file("repeated2.csv", rep), o);
    ASSERT_EQ(m.size(), 25u);
    EXPECT_DOUBLE_EQ(m.shear_force_N[5], 52.0);                  // (50 + 54) / 2
    EXPECT_DOUBLE_EQ(m.vertical_displacement_m[5], 0.001e-3);    // (0 + 0.002) / 2 mm
    ASSERT_EQ(m.notes.size(), 1u);
    EXPECT_TRUE(contains(m.notes[0], "1 row(s) repeated")) << m.notes[0];
    // a decrease is still refused
    std::string back = csv_text();
    back.replace(back.find("\n0.5,"), 5, "\n0.35,");
    EXPECT_TRUE(contains(error_of([&] { return read_measured_csv(write_file("back.csv", back), o); }),
                         "must increase strictly"));
}

TEST(MeasuredCsv, EncodingsAndLineEndsOfOtherSystems) {
    // old Mac line ends (CR alone) read as lines
    std::string cr = csv_text();
    std::replace(cr.begin(), cr.end(), '\n', '\r');
    const MeasuredTest t = read_measured_csv(write_file("cr.csv", cr), csv_options());
    ASSERT_EQ(t.size(), 25u);
    EXPECT_DOUBLE_EQ(t.shear_force_N[24], 240.0);
    // UTF-16 refused, saying what to save instead
    std::string u16 = "\xff\xfe";
    for (const char ch : csv_text()) {
        u16 += ch;
        u16 += '\0';
    }
    const std::string e = csv_error("utf16.csv", u16);
    EXPECT_TRUE(contains(e, "UTF-16")) << e;
    EXPECT_TRUE(contains(e, "UTF-8")) << e;
}

TEST(MeasuredCsv, TheShearlabLayoutsVerticalColumnIsReadUnnamed) {
    // horizontal_displacement_mm, shear_force_N, vertical_displacement_mm:
    // the defaults read all three; without the vertical column, a note says so
    std::string text = "horizontal_displacement_mm,shear_force_N,vertical_displacement_mm\n";
    std::string two = "horizontal_displacement_mm,shear_force_N\n";
    for (int i = 0; i < 25; ++i) {
        text += std::to_string(0.1 * i) + "," + std::to_string(10.0 * i) + "," + std::to_string(0.01 * i) + "\n";
        two += std::to_string(0.1 * i) + "," + std::to_string(10.0 * i) + "\n";
    }
    const MeasuredTest t = read_measured_csv(write_file("layout.csv", text));
    ASSERT_TRUE(t.has_vertical());
    EXPECT_DOUBLE_EQ(t.vertical_displacement_m[3], 0.03e-3);
    EXPECT_TRUE(t.notes.empty());
    const MeasuredTest w = read_measured_csv(write_file("layout2.csv", two));
    EXPECT_FALSE(w.has_vertical());
    ASSERT_EQ(w.notes.size(), 1u);
    EXPECT_TRUE(contains(w.notes[0], "the dilation is not read")) << w.notes[0];
}

TEST(MeasuredCsv, NumbersOutsideTheDoublesAndDoubleSigns) {
    std::string text = csv_text();
    text.replace(text.find("\n0.5,50,"), 8, "\n0.5,+-50,");
    EXPECT_TRUE(contains(csv_error("sign.csv", text), "'+-50' is not a number"));
    text = csv_text();
    text.replace(text.find("\n0.5,50,-0.05"), 13, "\n0.5,50,-1e-400");  // below the smallest double: zero
    const MeasuredTest t = read_measured_csv(write_file("tiny.csv", text), csv_options());
    EXPECT_EQ(t.vertical_displacement_m[5], 0.0);
    text = csv_text();
    text.replace(text.find("\n0.5,50,"), 8, "\n0.5,1e400,");
    EXPECT_TRUE(contains(csv_error("big.csv", text), "'1e400' is not a finite number"));
}

TEST(MeasuredDst1, ARestartedTestNamesItsStagesAndReadsTheOneNamed) {
    // a first stage long enough, a second one after it: refused unless named
    std::string text = ini_text(30);
    std::ostringstream x, f;
    for (int i = 0; i < 40; ++i) {
        x << (i ? "," : "") << 0.05 * i;
        f << (i ? "," : "") << 3.0 * i;
    }
    text += "\n\n[Shearing Stage1]\nWeight Applied=45.000000\nHorizontal Displacement=\"" + x.str() + "\"\nForce=\"" +
            f.str() + "\"\n";
    std::string e = ini_error("restarted.ini", text);
    EXPECT_TRUE(contains(e, "more than one shearing stage")) << e;
    EXPECT_TRUE(contains(e, "[Shearing Stage1] with 40 points to 1.95 mm")) << e;
    EXPECT_TRUE(contains(e, "\"stage\"")) << e;
    Dst1ReadOptions o;
    o.stage = "Shearing Stage1";
    const MeasuredTest t = read_measured_dst1(write_file("restarted2.ini", text), o);
    EXPECT_EQ(t.stage, "Shearing Stage1");
    ASSERT_EQ(t.size(), 40u);
    EXPECT_DOUBLE_EQ(t.shear_force_N[2], 6.0);
    o.stage = "Shearing Stage";
    EXPECT_EQ(read_measured_dst1(write_file("restarted3.ini", text), o).size(), 30u);
}

TEST(MeasuredDst1, LoadsStatedDifferentlyAreReported) {
    // the shearing stage's weight (90 kg, 882.9 N) against the consolidation's
    // stress (122.625 kPa on 3600 mm^2, 441.45 N)
    std::string text = ini_text(30);
    text.replace(text.rfind("Weight Applied=45.000000"), 24, "Weight Applied=90.000000");
    MeasuredTest t = read_measured_dst1(write_file("weights.ini", text));
    EXPECT_TRUE(contains(t.load_conflict, "[Shearing Stage] Weight Applied 90 kg")) << t.load_conflict;
    EXPECT_TRUE(contains(t.load_conflict, "[Consolidation Stage]")) << t.load_conflict;
    // the consolidation's weight alone differs: reported as well
    text = ini_text(30);
    text.replace(text.find("Weight Applied=45.000000"), 24, "Weight Applied=50.000000");
    t = read_measured_dst1(write_file("weights2.ini", text));
    EXPECT_TRUE(contains(t.load_conflict, "[Consolidation Stage] Weight Applied 50 kg")) << t.load_conflict;
    // all agreeing: nothing
    EXPECT_EQ(read_measured_dst1(write_file("weights3.ini", ini_text(30))).load_conflict, "");
    // a decimal comma: the hint is the DST-1's, not a CSV key
    text = ini_text(30);
    text.replace(text.rfind("Weight Applied=45.000000"), 24, "Weight Applied=45,000000");
    const std::string e = ini_error("comma.ini", text);
    EXPECT_TRUE(contains(e, "export the test again with '.' as the decimal mark")) << e;
    EXPECT_FALSE(contains(e, "columns")) << e;
}

}  // namespace
}  // namespace shearlab
