// Measured direct shear curves: what a laboratory test file holds, read into SI
// units, and the preparation a curve needs before a model is fitted to it.
//
// A MeasuredTest is one shearing stage: the horizontal (shear) displacement x
// (m, strictly increasing), the shear force F (N) and, when recorded, the
// vertical displacement of the top cap v (m, > 0 upward = dilation), with what
// the file says about the specimen (width and height, m; mass, kg), the normal
// load (N) and/or the normal stress (Pa), the box shape and the shear rate.
//
// Readers (each refuses the whole file on the first problem and reads nothing
// half; errors are MeasuredDataError naming the file and the line or the
// section, and what was expected):
//   read_measured_csv   a CSV file with one header line; the caller names the
//       displacement, force (or shear stress) and optional vertical columns
//       and their units (mm, m, um, in; N, kN, lbf, kgf; Pa, kPa, MPa, psi),
//       and the separator (",", ";", tab, or found as the one the header and
//       the first row hold equally often outside double quotes; a
//       spreadsheet's "sep=;" first line names it). Fields may be quoted
//       ("Force, N"; "" is a quote). A unit a used column's name states
//       ("Force (kN)", "Force, kN", "force_kN") or a units row under the
//       header states must be the unit the column is read in, else the file
//       is refused, naming the key to set. Lines above the header (a
//       logger's description) are skipped with columns/header_line. Rows
//       that repeat the displacement are refused, or merged (the mean of
//       their forces) with columns/repeated_displacement "mean". Other
//       columns are ignored; every row must have as many fields as the
//       header, and the last row its line end (without it the file may be
//       cut inside a number). Blank lines and lines starting with '#' are
//       skipped; line ends may be LF, CRLF or CR; UTF-16 text is refused.
//   read_measured_dst1  the .ini file of a DST-1 shear apparatus (BS 1377-7
//       small shear box, software DS7): sections `[Name]` of `key=value`
//       lines, values in double quotes for the arrays. Read: [Physical
//       Properties] Sample Height (mm), Sample Weight (g); [Apparatus Sizes]
//       Box Area (mm^2, the box is taken as square, width sqrt(area));
//       [Consolidation Stage] Stress Applied (kPa) and Weight Applied (kg, the
//       weight the lever puts on the sample: load = weight x 9.81 m/s^2, the
//       value of g with which the apparatus computes its own Stress Applied);
//       the shearing stage (default [Shearing Stage]): Rate of Shear
//       Displacement (the file states no unit; BS 1377 rates are in mm/min
//       and the files' readings every 0.0114 mm fit that, so mm/min is
//       assumed), Weight Applied (kg), and the arrays Horizontal Displacement
//       (mm), Force (N) and Vertical Displacement (mm; without it a note
//       says the dilation was not read). A restarted test
//       writes its later stages as [Shearing Stage1], [Shearing Stage2], ...;
//       `stage` selects one; without it a file of more than one shearing
//       stage is refused, naming them, and a refusal for too few points names
//       the other stages too. Every statement of the load (the weights of the
//       shearing and consolidation stages, x 9.81 m/s^2; the stresses on the
//       box area) is compared: two more than 1 % apart fill
//       MeasuredTest::load_conflict.
//
// Checks common to both: every value finite (no NaN, no inf), the
// displacement strictly increasing, and at least `min_points` points. A test
// that stopped early (a jammed box, a restart) leaves a short record with no
// peak; the default minimum of 20 points (0.23 mm at the DST-1's reading
// interval, less than a fifth of the displacement at which a sand peaks in a
// 60 mm box) refuses such a record as "looks aborted" rather than fitting it.
//
// Preparation (prepare_measured), each step switchable and appended to
// MeasuredTest::preparation with the numbers it used, in this order:
//   1. force zero offset: subtract the mean force of the first k points (the
//      load cell reads a few tenths of a newton before the box moves), of
//      those within k_zero_offset_span_m of the first displacement and before
//      the first that departs from the first reading (below);
//   2. displacement origin: subtract the first horizontal displacement, and
//      the first vertical displacement (the files do not zero it);
//   3. resampling onto a uniform displacement grid x_i = x_0 + i h,
//      i = 0 .. floor((x_last - x_0) / h), by linear interpolation of F and v;
//   4. stresses: shear stress tau = F / A(x) and normal stress
//      sigma = N / A(x), with the area of the specimen's shearing plane
//         square box of width W    A(x) = W (W - x)                (BS 1377-7)
//         circular box, diameter D A(x) = D^2/2 (acos(u) - u sqrt(1 - u^2)),
//                                  u = x / D  (two circles offset by x)
//      or A = A0 (no area correction) when switched off. The normal load N
//      comes from the file's load, else from its stress times A0 = A(0).
//      x is the displacement as it stands after step 2.
// No step smooths the curve: what is fitted is the measured record. The
// metrics that read single points (peak) smooth a copy (study/analysis).
#pragma once

#include <cstddef>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

namespace shearlab {

// A measured file that cannot be read: the message is
// "FILE:LINE: what" or "FILE: [Section]: what" or "FILE: what".
class MeasuredDataError : public std::runtime_error {
public:
    MeasuredDataError(const std::string& file, const std::string& where, const std::string& what);
    [[nodiscard]] const std::string& file() const { return file_; }
    [[nodiscard]] const std::string& where() const { return where_; }

private:
    std::string file_;
    std::string where_;
};

enum class BoxShape { square, circular };

[[nodiscard]] const char* to_string(BoxShape s);

struct PreparationStep {
    std::string name;    // force_zero_offset | displacement_origin | resample | stresses
    std::string detail;  // what it did, with the numbers
};

struct MeasuredTest {
    std::string source;  // the file read
    std::string format;  // "csv" | "dst1_ini"
    std::string stage;   // the .ini section read ("" for CSV)

    std::vector<double> displacement_m;           // strictly increasing
    std::vector<double> shear_force_N;            // same length
    std::vector<double> vertical_displacement_m;  // same length, or empty (not measured)

    std::optional<double> normal_load_N;
    std::optional<double> normal_stress_Pa;
    std::optional<double> specimen_width_m;  // side of a square box, diameter of a circular one
    std::optional<double> specimen_height_m;
    std::optional<double> specimen_mass_kg;
    BoxShape box_shape = BoxShape::square;
    std::optional<double> shear_rate_m_per_s;

    // Filled by the stresses step of prepare_measured (empty otherwise).
    std::vector<double> area_m2;
    std::vector<double> shear_stress_Pa;
    std::vector<double> normal_stress_series_Pa;

    std::vector<PreparationStep> preparation;  // steps applied, in order
    std::vector<std::string> notes;             // what the reader noticed (inconsistent header values)
    // The file states its normal load more than once (weights, stresses) and
    // two statements differ by more than 1 %: both, in words ("" = none). The
    // load read is the shearing stage's weight; a caller refuses the file
    // unless the user gives the load.
    std::string load_conflict;

    [[nodiscard]] std::size_t size() const { return displacement_m.size(); }
    [[nodiscard]] bool has_vertical() const { return !vertical_displacement_m.empty(); }
};

inline constexpr std::size_t k_min_measured_points = 20;
// The most points a resampling may put on a record (a step finer than any
// lab's reading interval only interpolates, and every fit reads every point).
inline constexpr std::size_t k_max_resampled_points = 100000;
// The normal stresses a soil shear test runs under, Pa: outside them a load
// or its unit is wrong.
inline constexpr double k_min_normal_stress_Pa = 10.0;
inline constexpr double k_max_normal_stress_Pa = 1e7;

// The vertical column read when none is named and the file has it (the
// layout shearlab writes its own curves in).
inline constexpr const char* k_default_vertical_column = "vertical_displacement_mm";

struct CsvColumns {
    std::string displacement = "horizontal_displacement_mm";
    std::string shear_force = "shear_force_N";
    std::string vertical_displacement;  // "" = the column k_default_vertical_column if present, else not read
    std::string displacement_unit = "mm";  // mm | m | um
    std::string force_unit = "N";          // N | kN
    std::string vertical_unit = "mm";      // mm | m | um
    // The field separator: ",", ";", "\t", or "auto" (the one of the three
    // the header line holds most often outside double quotes; "," when it
    // holds none; never "," with a decimal comma).
    std::string delimiter = "auto";
    // The decimal mark: "." or "," (European exports: "1,25" with ";" between
    // the fields; "," is refused with the "," separator).
    std::string decimal = ".";
    // Instead of a force column, a shear stress column (a record that reports
    // tau): turned into the force F = tau A, with A the shearing plane's area
    // of the specimen (CsvReadOptions::specimen_width_m and box_shape) at the
    // displacement as recorded ("corrected", A(x) as BS 1377-7 reports tau;
    // the laboratory computed it from the same column) or at 0 ("initial", A0).
    std::string shear_stress;              // "" = the force column is read
    std::string stress_unit = "kPa";       // Pa | kPa | MPa
    std::string stress_area;               // corrected | initial (needed with shear_stress)
    // The header's line (1-based; 0: the first line that is not blank or a
    // '#' comment, after a spreadsheet's "sep=;" line): the lines above it
    // (a logger's test description) are skipped.
    std::size_t header_line = 0;
    // Rows that repeat the displacement before them (a logger sampling in
    // time while the box stands): "refuse", or "mean" (each run of equal
    // displacements read as one point, the mean of its forces).
    std::string repeated_displacement = "refuse";
};

struct CsvReadOptions {
    CsvColumns columns;
    std::size_t min_points = k_min_measured_points;
    // What the file does not say (a CSV holds only the curve).
    std::optional<double> normal_load_N;
    std::optional<double> normal_stress_Pa;
    std::optional<double> specimen_width_m;
    std::optional<double> specimen_height_m;
    BoxShape box_shape = BoxShape::square;
};

inline constexpr const char* k_dst1_default_stage = "Shearing Stage";

struct Dst1ReadOptions {
    // The shearing stage to read; "" = [Shearing Stage], and then a file that
    // holds more than one (a restarted test) is refused, naming them.
    std::string stage;
    std::size_t min_points = k_min_measured_points;
};

// Factor to SI of a length unit ("mm" -> 1e-3, "m" -> 1, "um" -> 1e-6,
// "in" -> 0.0254), a force unit ("N" -> 1, "kN" -> 1e3, "lbf" ->
// 4.4482216152605, "kgf" -> 9.80665) or a stress unit ("Pa", "kPa", "MPa",
// "psi" = lbf/in^2); std::invalid_argument for another name.
[[nodiscard]] double length_unit_factor(const std::string& unit);
[[nodiscard]] double force_unit_factor(const std::string& unit);
[[nodiscard]] double stress_unit_factor(const std::string& unit);

[[nodiscard]] MeasuredTest read_measured_csv(const std::string& path, const CsvReadOptions& opt = {});
[[nodiscard]] MeasuredTest read_measured_dst1(const std::string& path, const Dst1ReadOptions& opt = {});

// The force zero offset averages the first points that lie within 0.03 mm
// of the first displacement (at least the first point), and stops before the
// first whose force departs from the first reading by more than 1 % of the
// peak: before the shear resistance builds up. A record read every 0.1 mm has
// its second point on the rising limb already; a dense specimen under a high
// load resists at the second reading (the Enschede 7_630N file: 0, 58 and
// 90 N at 0, 0.011 and 0.023 mm, where the mean of 3 took 49 N off the whole
// record). The departure bounds what a rising start adds to the offset by 1 %
// of the peak; on a noisy record it is at least 3 sd of the difference of two
// readings (the sd from the median absolute second difference of the whole
// record), so that noise alone does not cut the points to one. An offset
// above 2 % of the peak adds a note.
inline constexpr double k_zero_offset_span_m = 0.03e-3;
inline constexpr double k_zero_offset_departure = 0.01;
inline constexpr double k_zero_offset_note = 0.02;

struct PreparationOptions {
    std::optional<std::size_t> zero_force_points;  // k >= 1: step 1 on; nullopt: off
    bool displacement_origin = false;              // step 2
    std::optional<double> resample_step_m;         // h > 0: step 3 on
    bool stresses = false;                         // step 4
    bool area_correction = true;                   // step 4 with A(x); false: A = A0
};

// The test with the switched-on steps applied (see the header comment).
// Throws std::invalid_argument, naming the source file, for k larger than the
// record, h not finite and positive or longer than the record, or stresses
// without a specimen width or without a normal load or stress, or a
// displacement reaching the width (no shearing plane left).
[[nodiscard]] MeasuredTest prepare_measured(const MeasuredTest& test, const PreparationOptions& opt);

// Area of the shearing plane at relative displacement x (formulas above);
// std::invalid_argument for x outside [0, width).
[[nodiscard]] double shear_plane_area(BoxShape shape, double width_m, double x_m);

// Linear interpolation of (x, y) at q, x strictly increasing, q in [x0, x_last].
[[nodiscard]] double interpolate_linear(const std::vector<double>& x, const std::vector<double>& y, double q);

}  // namespace shearlab
