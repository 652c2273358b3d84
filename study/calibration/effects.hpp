// The catalogue of effects a calibrated shear model may lack: one registry
// table (effects.cpp, `effect_registry`), each row a real model extension with
// physical parameters, its mechanism and the signature it leaves in the
// residual r = measured - model (study/analysis/residual_analysis.hpp).
//
// Where an effect acts:
//   apparatus  applied to the simulated signal as the instrument would record
//              it: a pure function (x, F, v) -> (x', F', v') of the
//              calibrated simulated curve, so refitting it needs no DEM run;
//   dem        re-simulated: its parameters are case keys (dotted paths of
//              the shear case, as in a calibration file), and the refit goes
//              through a DemRefit callback (effect_selection.hpp) that the
//              caller wires to the DEM calibration.
//
// Apparatus effects (x: recorded shear displacement, m; F: shear force, N;
// v: vertical displacement, m; W: the box width, m). Each is the identity at
// its `neutral` parameter values.
//   load_train_compliance  C (m/N): the transducer reads the carriage, and the
//       load train between carriage and shear plane is a series spring of
//       stiffness k = 1/C, so x' = x + C F. Where the force falls faster than
//       the spring can follow (dF/dx < -1/C, a snap-back) the recorded
//       displacement cannot go back: points with x' not above the largest
//       earlier x' are dropped (the record jumps there).
//   load_cell_offset       F0 (N): F' = F + F0 (a zero not taken).
//   load_cell_gain         g (-): F' = g F (a calibration factor off).
//   seating_slack          s (m): the box travels s before the shear plane
//       is engaged (the ring seating against the specimen, play in the pins):
//       the sample's displacement is max(0, x' - s). The record keeps the
//       start of the simulated curve from x' = 0 to s (F(0), v(0)) and then
//       x' = x + s.
//   displacement_offset    d (m): the displacement zero is off by d,
//       x' = x + d (either sign); the curve is extrapolated linearly at its
//       start when the recorded grid needs it (in the selection). Unlike the
//       slack there is no flat start.
//   area_correction        lambda (-): the force as reported per unit of a
//       shrinking shearing plane A(x) = W (W - x) of a square box while the
//       other side is not (or the reverse): F' = F W / (W - lambda x);
//       lambda = 1: the record is area-corrected and the model is not,
//       lambda < 0: the reverse (to first order). Residual ~ lambda F x / W.
//   logger_lag             l (m): the logger's first-order filter (time
//       constant tau at the shear rate v_s: l = v_s tau) applied along the
//       record, F'_i = F'_{i-1} + (1 - exp(-(x_i - x_{i-1}) / l)) (F_i -
//       F'_{i-1}), F'_0 = F_0, and the same for v. Residual ~ -l dF/dx.
//   load_cell_drift        r (N/m): F' = F + r x, the zero drifting at a
//       steady rate during the shearing (per metre of travel at the constant
//       shear rate); nothing at x = 0, where the zero was taken. Residual
//       ~ r x, the same newtons at every normal load.
//   apparatus_friction     mu (-), x_m (m): the friction of the apparatus
//       itself (the upper frame on its rollers or guides), mobilised over the
//       first x_m of travel, then mu times the normal load N of the test:
//       F' = F + mu N (1 - exp(-(x - x_0) / x_m)), nothing at the first
//       point x_0. x_m is at most 0.05 mm: a bearing's friction is mobilised
//       within micrometres, and a slow rise over tenths of a millimetre with
//       a force scale beside it is the shape another packing gives a DEM
//       curve (docs/loop.md). Residual ~ mu N: constant along the record,
//       in proportion to the normal load.
// DEM effects (case keys; their parameters are the key's values):
//   wall_friction        wall_contact.friction separate from the
//                        inter-particle friction
//   rolling_resistance   contact.rolling_friction standing in for grain shape
//   ring_gap             box.gap, with loss of material through it
//   lid_tilt             box.lid_tilt, the lid's freedom to tilt on its ball
//                        seat (geometry/servo.hpp TiltServo)
//
// A user lists the candidates by name or says "all" (select_effects). Adding
// a candidate is one row of the table: nothing in effect_selection names a
// row.
#pragma once

#include <string>
#include <vector>

namespace shearlab {

struct EffectParameter {
    std::string name;
    std::string unit;
    double lower = 0.0;
    double upper = 1.0;
    double neutral = 0.0;  // the value at which the effect is absent (the default)
};

enum class EffectSite { apparatus, dem };

[[nodiscard]] const char* to_string(EffectSite s);

// A shear curve as the instrument sees it; vertical_m may be empty.
struct SignalCurve {
    std::vector<double> x_m;
    std::vector<double> force_N;
    std::vector<double> vertical_m;
};

// What an apparatus effect may need to know of the test.
struct ApparatusContext {
    double width_m = 0.06;  // side of the square box
    double normal_load_N = 0.0;
};

using ApparatusFunction = SignalCurve (*)(const SignalCurve& curve, const std::vector<double>& params,
                                          const ApparatusContext& ctx);

struct EffectDefinition {
    std::string name;
    std::string description;
    std::string mechanism;
    std::string signature;  // the residual it leaves when the model lacks it
    std::vector<EffectParameter> parameters;
    EffectSite site = EffectSite::apparatus;
    ApparatusFunction apply = nullptr;  // apparatus rows
    std::vector<std::string> case_keys;  // dem rows: one dotted case path per parameter
    // A multiplicative force factor of its own (the gain): the selection then
    // adds no separate overall force scale to it.
    bool scales_force = false;
};

// The table, in a fixed order.
[[nodiscard]] const std::vector<EffectDefinition>& effect_registry();

// The rows named, in the order given; {"all"} gives the whole table.
// std::invalid_argument naming an unknown candidate and listing the known
// ones, a name given twice, or an empty list.
[[nodiscard]] std::vector<const EffectDefinition*> select_effects(const std::vector<std::string>& names);

// Applies an apparatus row (std::invalid_argument for a dem row, a parameter
// count that differs from the row's, a value outside its bounds, or a curve
// whose arrays differ in length or whose x does not increase).
[[nodiscard]] SignalCurve apply_effect(const EffectDefinition& e, const SignalCurve& curve,
                                       const std::vector<double>& params, const ApparatusContext& ctx);

}  // namespace shearlab
