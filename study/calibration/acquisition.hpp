// Where to evaluate next: an acquisition function on the surrogate, maximised
// over the unit cube with NLopt, and batches of q points for parallel runs.
//
// For minimising an objective whose surrogate posterior at x is N(mu, s^2):
//   expected improvement (Jones, Schonlau & Welch 1998)
//       EI(x) = (b - mu) Phi(t) + s phi(t),  t = (b - mu) / s,
//     with the incumbent b the smallest posterior mean at the evaluated
//     points (the "plug-in" of noisy EI, Picheny et al. 2013: an observed
//     minimum would chase a lucky seed);
//   lower confidence bound (Srinivas et al. 2010): LCB(x) = mu - kappa s,
//     maximised as -LCB.
// Maximisation: NLopt's DIRECT-L over the cube (deterministic, global), then
// BOBYQA from its best point and from the best evaluated point.
// A batch of q: after each point the surrogate "believes" its own mean there
// (kriging believer, Ginsbourger, Le Riche & Carraro 2010), which removes the
// variance at that point and sends the next one elsewhere, without refitting.
#pragma once

#include <cstddef>
#include <vector>

#include "core/eigen_dense.hpp"

#include "study/calibration/gaussian_process.hpp"

namespace shearlab {

enum class AcquisitionKind { expected_improvement, lower_confidence_bound };

struct AcquisitionOptions {
    AcquisitionKind kind = AcquisitionKind::expected_improvement;
    double kappa = 2.0;
    int global_evaluations_per_dim = 300;
    int local_evaluations = 200;
};

[[nodiscard]] double expected_improvement(const GpPrediction& p, double incumbent);
// Smallest posterior mean over the evaluated inputs of gp.
[[nodiscard]] double plug_in_incumbent(const GaussianProcess& gp);

struct BatchProposal {
    std::vector<Eigen::VectorXd> points;
    std::vector<double> expected_improvement;  // EI of each point on the surrogate it was chosen from
};

[[nodiscard]] BatchProposal propose_batch(const GaussianProcess& gp, std::size_t q, const AcquisitionOptions& opt);

// The minimum of the posterior mean over the cube (same search as above),
// compared with the evaluated inputs.
[[nodiscard]] Eigen::VectorXd minimise_posterior_mean(const GaussianProcess& gp, const AcquisitionOptions& opt);

}  // namespace shearlab
