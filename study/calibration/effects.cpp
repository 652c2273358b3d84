#include "study/calibration/effects.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>
#include <utility>

namespace shearlab {
namespace {

SignalCurve compliance(const SignalCurve& c, const std::vector<double>& p, const ApparatusContext&) {
    const double cf = p[0];
    SignalCurve o;
    const bool v = !c.vertical_m.empty();
    double last = -std::numeric_limits<double>::infinity();
    for (std::size_t i = 0; i < c.x_m.size(); ++i) {
        const double x = c.x_m[i] + cf * c.force_N[i];
        if (!(x > last)) continue;  // snap-back: the record cannot go back
        last = x;
        o.x_m.push_back(x);
        o.force_N.push_back(c.force_N[i]);
        if (v) o.vertical_m.push_back(c.vertical_m[i]);
    }
    return o;
}

SignalCurve force_offset(const SignalCurve& c, const std::vector<double>& p, const ApparatusContext&) {
    SignalCurve o = c;
    for (double& f : o.force_N) f += p[0];
    return o;
}

SignalCurve force_gain(const SignalCurve& c, const std::vector<double>& p, const ApparatusContext&) {
    SignalCurve o = c;
    for (double& f : o.force_N) f *= p[0];
    return o;
}

SignalCurve slack(const SignalCurve& c, const std::vector<double>& p, const ApparatusContext&) {
    const double s = p[0];
    if (!(s > 0.0)) return c;
    SignalCurve o;
    const bool v = !c.vertical_m.empty();
    // The flat start: the box moves, the shear plane does not.
    o.x_m.push_back(c.x_m.front());
    o.force_N.push_back(c.force_N.front());
    if (v) o.vertical_m.push_back(c.vertical_m.front());
    for (std::size_t i = 0; i < c.x_m.size(); ++i) {
        o.x_m.push_back(c.x_m[i] + s);
        o.force_N.push_back(c.force_N[i]);
        if (v) o.vertical_m.push_back(c.vertical_m[i]);
    }
    return o;
}

SignalCurve x_offset(const SignalCurve& c, const std::vector<double>& p, const ApparatusContext&) {
    SignalCurve o = c;
    for (double& x : o.x_m) x += p[0];
    return o;
}

SignalCurve area(const SignalCurve& c, const std::vector<double>& p, const ApparatusContext& ctx) {
    SignalCurve o = c;
    const double w = ctx.width_m;
    for (std::size_t i = 0; i < o.x_m.size(); ++i) {
        const double d = w - p[0] * c.x_m[i];
        if (!(d > 0.0)) throw std::invalid_argument("area_correction: the displacement reaches the box width");
        o.force_N[i] = c.force_N[i] * w / d;
    }
    return o;
}

SignalCurve force_drift(const SignalCurve& c, const std::vector<double>& p, const ApparatusContext&) {
    SignalCurve o = c;
    for (std::size_t i = 0; i < o.x_m.size(); ++i) o.force_N[i] = c.force_N[i] + p[0] * c.x_m[i];
    return o;
}

// F' = F + mu N s(x), s = 1 - exp(-(x - x0) / x_m) from the record's first
// point x0 (s = 1 past it for x_m = 0): the friction of the apparatus itself
// (the upper frame on its rollers or guides, the halves on each other),
// mobilised over x_m and then sliding at mu times the normal load.
SignalCurve apparatus_friction(const SignalCurve& c, const std::vector<double>& p, const ApparatusContext& ctx) {
    SignalCurve o = c;
    const double f = p[0] * ctx.normal_load_N, xm = p[1], x0 = c.x_m.front();
    for (std::size_t i = 1; i < o.x_m.size(); ++i)
        o.force_N[i] = c.force_N[i] + f * (xm > 0.0 ? -std::expm1(-(c.x_m[i] - x0) / xm) : 1.0);
    return o;
}

SignalCurve lag(const SignalCurve& c, const std::vector<double>& p, const ApparatusContext&) {
    const double l = p[0];
    if (!(l > 0.0)) return c;
    SignalCurve o = c;
    const bool v = !c.vertical_m.empty();
    for (std::size_t i = 1; i < c.x_m.size(); ++i) {
        const double a = 1.0 - std::exp(-(c.x_m[i] - c.x_m[i - 1]) / l);
        o.force_N[i] = o.force_N[i - 1] + a * (c.force_N[i] - o.force_N[i - 1]);
        if (v) o.vertical_m[i] = o.vertical_m[i - 1] + a * (c.vertical_m[i] - o.vertical_m[i - 1]);
    }
    return o;
}

// The table. Signatures are what the residual r = measured - model shows
// when the measured record has the effect and the model does not.
std::vector<EffectDefinition> make_registry() {
    std::vector<EffectDefinition> t;
    auto row = [&t](std::string name, std::string description, std::string mechanism, std::string signature,
                    std::vector<EffectParameter> params, EffectSite site, ApparatusFunction f,
                    std::vector<std::string> keys, bool scales) {
        EffectDefinition e;
        e.name = std::move(name);
        e.description = std::move(description);
        e.mechanism = std::move(mechanism);
        e.signature = std::move(signature);
        e.parameters = std::move(params);
        e.site = site;
        e.apply = f;
        e.case_keys = std::move(keys);
        e.scales_force = scales;
        t.push_back(std::move(e));
    };
    const EffectSite app = EffectSite::apparatus, dem = EffectSite::dem;
    row("load_train_compliance", "series spring between the displacement transducer and the shear plane",
        "the transducer reads the carriage; the load train (yoke, proving ring or load cell, pins) deflects by "
        "F/k, so the recorded displacement is the shear-plane displacement plus C F",
        "negative residual on the rising limb growing with the slope (the measured curve is stretched in x, "
        "softer initial gradient), peak displaced by C F_peak; correlates with -dF/dx",
        {{"compliance", "m/N", 0.0, 1e-6, 0.0}}, app, &compliance, {}, false);
    row("load_cell_offset", "zero offset of the load cell",
        "the force zero was not taken (or had drifted) before shearing: every reading is shifted by F0",
        "a constant residual over the whole record, the same at every normal load (load scaling: offset)",
        {{"offset", "N", -30.0, 30.0, 0.0}}, app, &force_offset, {}, false);
    row("load_cell_gain", "calibration factor of the load cell",
        "a wrong calibration factor (or lever ratio) multiplies every force reading by g",
        "a residual proportional to the force (correlation with force ~ 1), largest at the peak, growing "
        "with the normal load",
        {{"gain", "-", 0.8, 1.25, 1.0}}, app, &force_gain, {}, true);
    row("seating_slack", "play before the shear plane is engaged",
        "the ring seats against the specimen (or takes up the play of pins and gaps) over the first s of "
        "travel: the recorded displacement leads the shear-plane displacement by s after contact",
        "a flat start (force near zero over the first s), then a negative residual on the rising limb; the "
        "pre-peak window mean is negative, post-peak small",
        {{"slack", "m", 0.0, 0.5e-3, 0.0}}, app, &slack, {}, false);
    row("displacement_offset", "zero offset of the displacement transducer",
        "the displacement zero is off by d (a reading taken late or early): the whole record is shifted in x",
        "a residual proportional to -d dF/dx everywhere (rising limb and softening branch of opposite sign), "
        "no flat start",
        {{"offset", "m", -0.3e-3, 0.3e-3, 0.0}}, app, &x_offset, {}, false);
    row("area_correction", "area correction of a square box applied on one side only",
        "in a square box the shearing plane shrinks as A(x) = W (W - x); a record reported per shrinking area "
        "against a model that is not (or the reverse) differs by the factor W / (W - lambda x)",
        "a residual ~ lambda F x / W: zero at the start, growing along the record, largest after the peak",
        {{"lambda", "-", -1.0, 1.0, 0.0}}, app, &area, {}, false);
    row("logger_lag", "first-order response of the force channel",
        "the logger (or an analogue filter, or a slow load cell) low-passes the force with a time constant "
        "tau; at the constant shear rate v_s it acts as a length l = v_s tau along the record",
        "a residual ~ -l dF/dx: negative on the rising limb, positive after the peak, the measured peak lower "
        "and later; correlates with -dF/dx",
        {{"lag_length", "m", 0.0, 0.2e-3, 0.0}}, app, &lag, {}, false);
    row("load_cell_drift", "drift of the load cell's zero during the shearing",
        "the zero taken before shearing drifts (temperature, creep of the cell or of its amplifier) at a "
        "steady rate; at the constant shear rate the drift is r per metre of travel, F' = F + r x",
        "a residual growing linearly from zero along the record, the same in newtons at every normal load "
        "(where an area correction grows with the force)",
        {{"rate", "N/m", -5e3, 5e3, 0.0}}, app, &force_drift, {}, false);
    row("apparatus_friction", "friction of the apparatus itself",
        "the upper frame slides on rollers or guides and the halves touch across the gap; the load cell reads "
        "that friction with the sample's resistance, mobilised over the first x_m of travel and then a "
        "fraction mu of the normal load (BS 1377-7 asks for it to be measured on the empty box), "
        "F' = F + mu N (1 - exp(-x / x_m))",
        "a residual that rises over the first x_m from zero at the start and stays constant after, in "
        "proportion to the normal load (where a load-cell offset is there from the first point and the same "
        "in newtons at every load)",
        {{"coefficient", "-", 0.0, 0.1, 0.0}, {"mobilisation", "m", 0.0, 0.05e-3, 0.0}}, app, &apparatus_friction,
        {}, false);
    row("wall_friction", "friction between the sample and the box walls separate from the grains'",
        "grains slide along the ring and lid: wall friction carries part of the shear and the normal load "
        "(arching), so the force on the shear plane depends on it independently of the inter-particle "
        "friction",
        "a residual growing with the normal load (load scaling: grows_with_load) concentrated at the peak and "
        "in the residual strength; dilation changes little",
        {{"wall_friction", "-", 0.0, 1.0, 0.3}}, dem, nullptr, {"wall_contact.friction"}, false);
    row("rolling_resistance", "rolling resistance standing in for grain shape",
        "angular sand grains interlock and resist rolling; spheres roll freely unless a rolling torque "
        "(EPSD, mu_r F_n R) stands in for their shape",
        "peak and dilation under-predicted together (positive residual at the peak, negative dilation "
        "residual), post-peak softening too weak",
        {{"rolling_friction", "-", 0.0, 0.3, 0.0}}, dem, nullptr, {"contact.rolling_friction"}, false);
    row("ring_gap", "gap between the rings with loss of material",
        "the rings are separated by a gap g to avoid ring-ring friction; grains smaller than it escape as "
        "the box shears, the sample loosens and the lid settles",
        "a drop of the force with a simultaneous drop of the vertical displacement late in the record "
        "(a negative dilation residual growing along x), more at low normal load",
        {{"gap", "m", 0.0, 2e-3, 0.0}}, dem, nullptr, {"box.gap"}, false);
    row("lid_tilt", "a lid free to tilt on its ball seat",
        "the dead weight reaches the lid through a ball seat, so the lid turns about its centre line until the "
        "sample's moment on it is balanced (lambda = 1: free; 0: held level); a level lid holds the upper half's "
        "rotation back and makes the shear band carry a moment",
        "a residual negative after the peak that grows along the record (the fixed lid's late hardening), "
        "the peak itself little changed; the dilation after the peak lower",
        {{"freedom", "-", 0.0, 1.0, 0.0}}, dem, nullptr, {"box.lid_tilt"}, false);
    return t;
}

void check_curve(const SignalCurve& c, const std::string& who) {
    if (c.x_m.size() < 2 || c.force_N.size() != c.x_m.size() ||
        (!c.vertical_m.empty() && c.vertical_m.size() != c.x_m.size()))
        throw std::invalid_argument(who + ": a curve of at least 2 points, force (and vertical) as long as x");
    for (std::size_t i = 0; i < c.x_m.size(); ++i)
        if (!std::isfinite(c.x_m[i]) || !std::isfinite(c.force_N[i]) || (i > 0 && !(c.x_m[i] > c.x_m[i - 1])))
            throw std::invalid_argument(who + ": x must be finite and increasing, F finite (point " +
                                        std::to_string(i + 1) + ")");
}

}  // namespace

const char* to_string(EffectSite s) { return s == EffectSite::apparatus ? "apparatus" : "dem"; }

const std::vector<EffectDefinition>& effect_registry() {
    static const std::vector<EffectDefinition> table = make_registry();
    return table;
}

std::vector<const EffectDefinition*> select_effects(const std::vector<std::string>& names) {
    const std::vector<EffectDefinition>& t = effect_registry();
    std::vector<const EffectDefinition*> out;
    if (names.empty()) throw std::invalid_argument("effects: an empty list (name candidates or say \"all\")");
    if (names.size() == 1 && names[0] == "all") {
        for (const EffectDefinition& e : t) out.push_back(&e);
        return out;
    }
    for (const std::string& n : names) {
        if (n == "all")
            throw std::invalid_argument("effects: \"all\" stands alone (every candidate); give it as \"effects\": "
                                        "\"all\", or list the candidates without it");
        const auto it = std::find_if(t.begin(), t.end(), [&n](const EffectDefinition& e) { return e.name == n; });
        if (it == t.end()) {
            std::string known;
            for (const EffectDefinition& e : t) {
                if (!known.empty()) known += ", ";
                known += e.name;
            }
            std::string msg = "effects: unknown candidate '";
            msg += n;
            msg += "' (known: ";
            msg += known;
            msg += ", or \"all\")";
            throw std::invalid_argument(msg);
        }
        if (std::find(out.begin(), out.end(), &*it) != out.end())
            throw std::invalid_argument("effects: candidate '" + n + "' listed twice");
        out.push_back(&*it);
    }
    return out;
}

SignalCurve apply_effect(const EffectDefinition& e, const SignalCurve& curve, const std::vector<double>& params,
                         const ApparatusContext& ctx) {
    if (e.site != EffectSite::apparatus || e.apply == nullptr)
        throw std::invalid_argument("effect " + e.name + " is re-simulated in the DEM, not applied to a signal");
    if (params.size() != e.parameters.size())
        throw std::invalid_argument("effect " + e.name + ": expected " + std::to_string(e.parameters.size()) +
                                    " parameter(s)");
    for (std::size_t i = 0; i < params.size(); ++i) {
        const EffectParameter& p = e.parameters[i];
        if (!(params[i] >= p.lower && params[i] <= p.upper))
            throw std::invalid_argument("effect " + e.name + ": " + p.name + " = " + std::to_string(params[i]) +
                                        " outside [" + std::to_string(p.lower) + ", " + std::to_string(p.upper) +
                                        "] " + p.unit);
    }
    check_curve(curve, "effect " + e.name);
    return e.apply(curve, params, ctx);
}

}  // namespace shearlab
