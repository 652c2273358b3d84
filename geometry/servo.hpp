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

}  // namespace shearlab
