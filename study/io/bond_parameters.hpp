// Bond input: a plain config struct, its validation, the JSON reader, and the
// factory that turns it into a BondModel.
//
// JSON (a "bonds" object of a scene file; SI units):
//   {
//     "bond_time": 0.0,               s >= 0, default 0 (bonds form at the first step)
//     "contact_gap": 1e-5,            m >= 0, default 0: bond when the surface gap is below it
//     "contact_radius_scale": 1.05,   >= 1, default 1: EDEM contact radius / physical radius
//     "pairs": [{
//       "materials": ["soil", "soil"],
//       "radius": 0.00093,            m > 0          } exactly one of the two
//       "radius_scale": 0.8,          > 0 (x smaller particle radius) }
//       "normal_stiffness": 1e11,     N/m^3 > 0
//       "shear_stiffness": 5e10,      N/m^3 > 0
//       "normal_strength": 1e6,       Pa > 0
//       "shear_strength": 1e6,        Pa > 0
//       "compression_breaks": false   optional
//     }]
//   }
// A pair of surfaces qualifies when gap < max(contact_gap, (scale - 1)(r_i + r_j))
// (bond/bond_list.hpp).
#pragma once

#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "bond/bond_model.hpp"
#include "core/material.hpp"

namespace shearlab {

class JsonReader;

struct BondPairSpec {
    std::string material_a;
    std::string material_b;
    std::optional<double> radius;        // m
    std::optional<double> radius_scale;  // -
    double normal_stiffness = 0.0;       // N/m^3
    double shear_stiffness = 0.0;        // N/m^3
    double normal_strength = 0.0;        // Pa
    double shear_strength = 0.0;         // Pa
    bool compression_breaks = false;
};

struct BondParameters {
    double bond_time = 0.0;             // s
    double contact_gap = 0.0;           // m
    double contact_radius_scale = 1.0;  // -
    std::vector<BondPairSpec> pairs;
};

// Every problem with `spec` against the materials, one message each, in the
// form "PATH: expected ..., got ..." with JSON-pointer paths under `path`
// (e.g. "/bonds/pairs/1/normal_stiffness"). Empty when the spec is valid.
[[nodiscard]] std::vector<std::string> bond_parameter_errors(const BondParameters& spec, const MaterialTable& mats,
                                                        const std::string& path = "/bonds");
// Throws std::invalid_argument with all messages (one per line) when invalid.
void validate_bond_parameters(const BondParameters& spec, const MaterialTable& mats, const std::string& path = "/bonds");

// Validates, then builds the per-material-pair table / the model.
[[nodiscard]] BondTable make_bond_table(const BondParameters& spec, const MaterialTable& mats);
[[nodiscard]] std::shared_ptr<BondModel> make_bond_model(const BondParameters& spec, const MaterialTable& mats);

// The spheres a pair's bonds join and the step they run with, for
// implausible_bond_pair.
struct BondedSpheres {
    double r_min = 0.0;             // m, the smallest radius
    double r_max = 0.0;             // m, the largest
    double density = 0.0;           // kg/m^3
    double time_step = 0.0;         // s
    std::string time_step_path;     // its JSON path, for the message (e.g. /protocol/time_step)
};

// One implausible value of a pair: its key ("radius", "radius_scale",
// "normal_stiffness", ...) and the message.
struct BondPairProblem {
    std::string key;
    std::string what;
};

// The bond radius (radius, or radius_scale x the smaller radius) may not be
// below this fraction of the radius of the spheres it joins.
inline constexpr double k_min_bond_radius_fraction = 1e-3;

// Values of a pair that are well typed and positive but cannot give data, in
// this order (the first found):
//  - a bond radius below k_min_bond_radius_fraction of the smallest sphere's
//    radius (radius_scale below it): such a bond carries nothing, and its
//    section (R^4) underflows (1e-300 m gave NaN stresses);
//  - stiffness, strength and radius whose products are not finite: the
//    forces, moments, stresses and stored energy of a bond stretched,
//    sheared and levered by one largest radius and turned by 1 rad, and its
//    force and moment at the strengths (a strength of 1e300 Pa, never
//    reached, is allowed);
//  - springs whose characteristic time (BondModel::characteristic_time,
//    estimated for the pairs of the smallest and largest spheres) is below
//    time_step / k_bond_step_limit: the run would blow up.
[[nodiscard]] std::optional<BondPairProblem> implausible_bond_pair(const BondPairSpec& b, const BondedSpheres& s);

// Reads a "bonds" object (format above). Structural and range errors, unknown
// keys and unknown material names are SpecErrors "FILE: /json/path: ...".
[[nodiscard]] BondParameters read_bond_parameters(const JsonReader& r, const MaterialTable& mats);

}  // namespace shearlab
