// Particle sources for scene files: random generation in a region and packing
// files. Kept apart from the scene parser so that later inputs (the shear box
// filling its rings) reuse the same `generate` block and file reader.
//
// Generation is random sequential insertion (RSA): radii are drawn from the
// distribution, sorted largest first (large spheres are the hardest to place),
// and each sphere is tried at uniformly random centres inside the region shrunk
// by its radius until it overlaps neither an earlier sphere nor a wall. The
// random numbers come from std::mt19937_64 seeded with `seed`, turned into
// doubles with the 53 high bits (u = (k >> 11) 2^-53) rather than
// std::uniform_real_distribution, whose algorithm the standard leaves to the
// library: the same seed gives the same packing with any compiler.
// RSA of equal spheres jams near a solid fraction of 0.38 (Torquato, Random
// Heterogeneous Materials, 2002, sec. 3.4.4); a request above 0.5 is refused
// at once, and one that jams earlier reports how far it got.
//
// Radius distributions (m): constant {value}; uniform {min, max}, uniform in R
// (number-weighted); discrete {values, weights?}, weights default to equal.
// Regions (m): box {min, max}; cylinder {centre, axis: "z", radius, zmin, zmax}
// with zmin/zmax absolute z coordinates.
//
// Packing files: whitespace or comma separated. Either a LAMMPS dump (columns
// named by its "ITEM: ATOMS ..." line, which must include id radius x y z), a
// header line naming the columns, or bare rows "id radius x y z". Lines that
// start with '#' are comments. Positions in m, radii in m.
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "core/vec.hpp"
#include "core/wall.hpp"
#include "study/io/json_reader.hpp"

namespace shearlab {

struct RadiusSpec {
    enum class Kind { constant, uniform, discrete };
    Kind kind = Kind::constant;
    double min = 0.0;  // m (constant: min = max = value)
    double max = 0.0;  // m
    std::vector<double> values;   // discrete radii, m
    std::vector<double> weights;  // discrete probabilities (normalised)
    [[nodiscard]] double largest() const { return max; }
    [[nodiscard]] double mean_volume() const;  // m^3, expected sphere volume
};

struct RegionSpec {
    enum class Kind { box, cylinder };
    Kind kind = Kind::box;
    Vec3 min = Vec3::Zero(), max = Vec3::Zero();  // box, m
    Vec3 centre = Vec3::Zero();                   // cylinder axis point (x, y used), m
    double radius = 0.0, zmin = 0.0, zmax = 0.0;  // cylinder, m
    [[nodiscard]] double volume() const;          // m^3
};

struct GenerateSpec {
    std::string path;      // JSON path of the block, for messages
    std::string file;      // scene file, for messages
    std::string material;  // material name (resolved by the caller)
    RadiusSpec radius;
    RegionSpec region;
    std::optional<std::int64_t> count;
    std::optional<double> fill_fraction;  // solid volume / region volume
    std::uint64_t seed = 0;
    Vec3 velocity = Vec3::Zero();
    std::int64_t max_attempts = 20000;    // per sphere
};

struct SphereRow {
    std::int64_t id = 0;
    double radius = 0.0;
    Vec3 x = Vec3::Zero();
};

[[nodiscard]] RadiusSpec read_radius_spec(const JsonReader& r);
[[nodiscard]] RegionSpec read_region_spec(const JsonReader& r);
// Reads a generate block {material, radius, region, count | fill_fraction, seed,
// velocity?, max_attempts?}.
[[nodiscard]] GenerateSpec read_generate_spec(const JsonReader& r);

// Places the spheres of `g` (ids are left 0) avoiding `existing` and `walls`.
// Throws SpecError at g.path when the region cannot hold them.
[[nodiscard]] std::vector<SphereRow> generate_spheres(const GenerateSpec& g, const std::vector<SphereRow>& existing,
                                                      const std::vector<Wall>& walls);

// Reads a packing file; errors name the file and line. Throws std::runtime_error.
[[nodiscard]] std::vector<SphereRow> read_sphere_file(const std::string& path);

}  // namespace shearlab
