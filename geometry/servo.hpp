// Servo controller for a loading lid (constant normal load), after YADE's
// KinemSimpleShearBox / KinemCNLEngine: the lid moves by the displacement that
// would cancel the force error if the sample were a spring of stiffness k,
// scaled by a gain, with the velocity low-pass filtered and capped.
//
//   v_cmd = gain (F_target - F) / (k dt)          (toward the sample when F < F_target)
//   v     = v_prev + alpha (v_cmd - v_prev),      |v| <= v_max
// k is the sum of the normal contact stiffnesses on the lid (N/m). With no
// contact (k = 0) the lid approaches at `approach_velocity`.
//
// Units: N, N/m, s, m/s. The returned velocity is along the lid's inward
// normal (positive: into the sample). The controller is a pure value type so
// it can be tested without a simulation.
#pragma once

#include <algorithm>
#include <cmath>

namespace shearlab {

struct ServoController {
    double gain = 0.1;                // fraction of the force error corrected per step, (0, 1]
    double alpha = 0.3;               // velocity filter weight per step, (0, 1]
    double max_velocity = 0.02;       // m/s
    double approach_velocity = 0.01;  // m/s, used while the lid touches nothing
    double velocity = 0.0;            // state: current lid velocity, m/s

    double step(double force, double target, double stiffness, double dt) {
        double cmd = approach_velocity;
        if (stiffness > 0.0) cmd = gain * (target - force) / (stiffness * dt);
        cmd = std::clamp(cmd, -max_velocity, max_velocity);
        velocity += alpha * (cmd - velocity);
        velocity = std::clamp(velocity, -max_velocity, max_velocity);
        return velocity;
    }
};

// Tilt servo of a lid that turns about its centre line (the real top cap
// carries its dead weight through a ball seat: it may tilt). The particles'
// moment M on the lid about that line turns it; a restraint of stiffness
// k_theta holds it back. Quasi-statically the lid sits where M = k_theta theta.
// With the sample's own rotational stiffness under the lid k_rot (N m/rad,
// the normal contact stiffness on the lid times the second moment of its
// area per unit area), the restraint is given as a freedom
//
//   lambda = k_rot / (k_rot + k_theta)      0: fixed (the lid never turns),
//                                            1: free (M -> 0)
//
// and each step the tilt moves by the part `gain` of the distance to the
// balance,
//
//   rate_cmd = gain (lambda M / k_rot - (1 - lambda) theta) / dt,
//
// low-pass filtered with alpha and capped at max_rate; the tilt stays within
// +-max_tilt. Units: N m, N m/rad, rad, rad/s. Positive theta and M about
// the same axis (the moment turns the lid its way).
struct TiltServo {
    double freedom = 0.0;     // lambda, [0, 1]
    double gain = 0.1;        // (0, 1]
    double alpha = 0.3;       // (0, 1]
    double max_rate = 1.0;    // rad/s
    double max_tilt = 0.05;   // rad
    double rate = 0.0;        // state: current rate, rad/s

    double step(double moment, double tilt, double k_rot, double dt) {
        if (freedom <= 0.0) return rate = 0.0;
        const double toward = (k_rot > 0.0 ? freedom * moment / k_rot : 0.0) - (1.0 - freedom) * tilt;
        const double cmd = std::clamp(gain * toward / dt, -max_rate, max_rate);
        rate += alpha * (cmd - rate);
        rate = std::clamp(rate, -max_rate, max_rate);
        // the filter decays a rate geometrically towards 0: below 1e-12 rad/s
        // (a turn of 1e-17 rad per step) it is 0, before it underflows
        if (std::abs(rate) < 1e-12) rate = 0.0;
        // the lid's seat in the ring stops it at +-max_tilt
        rate = std::clamp(rate, (-max_tilt - tilt) / dt, (max_tilt - tilt) / dt);
        return rate;
    }
};

}  // namespace shearlab
