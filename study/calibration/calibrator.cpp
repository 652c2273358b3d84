#include "study/calibration/calibrator.hpp"

#include <algorithm>
#include <cmath>
#include <functional>
#include <limits>
#include <numeric>
#include <stdexcept>

#include "study/calibration/gaussian_process.hpp"
#include "study/calibration/strength_envelope.hpp"

namespace shearlab {
namespace {

// ln S + 1e-12: a perfect fit (S = 0, a deterministic synthetic test) stays finite.
constexpr double k_misfit_floor = 1e-12;
// The wide cloud of the local model's check: at least this many of the
// surrogate's length scales along every parameter (at most half the cube).
constexpr double k_wide_cloud_length_scales = 1.0;
constexpr double k_z95 = 1.6448536269514722;  // standard normal 0.95 quantile
double to_log(double s) { return std::log(s + k_misfit_floor); }

Eigen::VectorXd to_eigen(const std::vector<double>& x) {
    return Eigen::Map<const Eigen::VectorXd>(x.data(), static_cast<Eigen::Index>(x.size()));
}
std::vector<double> to_std(const Eigen::VectorXd& x) { return {x.data(), x.data() + x.size()}; }

class Loop {
public:
    Loop(const std::vector<CalibrationParameter>& p, const BatchEvaluator& e, const CalibrationOptions& o)
        : params_(p), evaluate_(e), opt_(o) {}

    // The packing seed of evaluation `index` at unit point u (see
    // CalibrationOptions::seed_pool); points within 1e-6 of the cube on every
    // axis are one point.
    [[nodiscard]] std::uint64_t seed_for(const std::vector<double>& u, std::size_t index) const {
        const std::uint64_t first = opt_.first_seed, n = opt_.seed_pool;
        if (n == 0) return first + index;
        std::vector<std::uint64_t> used;
        for (const Evaluation& e : res_.history) {
            bool same = e.unit.size() == u.size();
            for (std::size_t a = 0; same && a < u.size(); ++a) same = std::abs(e.unit[a] - u[a]) <= 1e-6;
            if (same && e.attempts <= 1) used.push_back(e.seed);
        }
        for (std::uint64_t j = 0; j < n; ++j) {
            const std::uint64_t s = first + (index + j) % n;
            if (std::find(used.begin(), used.end(), s) == used.end()) return s;
        }
        return first + n + index;
    }

    // Runs one batch (with the retries of its failures); returns the residuals of the successes.
    std::vector<std::vector<double>> run(const std::vector<std::vector<double>>& units, const std::string& kind,
                                         std::size_t round) {
        std::vector<EvaluationRequest> req;
        const std::size_t first = res_.history.size();
        for (const std::vector<double>& u : units) {
            Evaluation ev;
            ev.index = res_.history.size();
            ev.kind = kind;
            ev.round = round;
            ev.unit = u;
            ev.values = from_unit(params_, u);
            ev.seed = seed_for(u, ev.index);
            res_.history.push_back(ev);
            req.push_back({ev.index, ev.values, ev.seed, 1});
        }
        std::vector<std::vector<double>> residuals(units.size());
        residuals_.resize(first + units.size());
        std::vector<EvaluationResult> out = call(req);
        std::vector<EvaluationRequest> retry;
        for (std::size_t i = 0; i < out.size(); ++i) {
            Evaluation& ev = res_.history[first + i];
            ev.attempts = 1;
            if (accept(ev, out[i])) {
                residuals[i] = std::move(out[i].residual);
                n_eff_reported_.push_back(out[i].n_eff);
            } else if (res_.points_used + retry.size() < opt_.budget) {
                retry.push_back({ev.index, ev.values, ev.seed + opt_.retry_seed_offset, 2});
            }
        }
        if (!retry.empty()) {
            std::vector<EvaluationResult> again = call(retry);
            for (std::size_t i = 0; i < again.size(); ++i) {
                Evaluation& ev = res_.history[retry[i].index];
                ev.attempts = 2;
                ev.seed = retry[i].seed;
                if (accept(ev, again[i])) {
                    residuals[retry[i].index - first] = std::move(again[i].residual);
                    n_eff_reported_.push_back(again[i].n_eff);
                }
            }
        }
        for (std::size_t i = first; i < res_.history.size(); ++i) {
            if (!res_.history[i].ok) ++res_.failed;
            residuals_[i] = residuals[i - first];
        }
        return residuals;
    }

    GaussianProcess surrogate(std::size_t round) const {
        const std::size_t d = params_.size();
        double worst = 0.0;
        bool any = false;
        for (const Evaluation& e : res_.history)
            if (e.ok) {
                worst = std::max(worst, e.misfit);
                any = true;
            }
        if (!any)
            throw std::runtime_error("calibrate: all " + std::to_string(res_.history.size()) +
                                     " evaluations failed (the first: " + res_.history.front().error + ")");
        Eigen::MatrixXd X(static_cast<Eigen::Index>(res_.history.size()), static_cast<Eigen::Index>(d));
        Eigen::VectorXd y(X.rows());
        for (std::size_t i = 0; i < res_.history.size(); ++i) {
            const Evaluation& e = res_.history[i];
            for (std::size_t k = 0; k < d; ++k) X(static_cast<Eigen::Index>(i), static_cast<Eigen::Index>(k)) = e.unit[k];
            y(static_cast<Eigen::Index>(i)) = to_log(e.ok ? e.misfit : opt_.penalty_factor * worst);
        }
        GpOptions g;
        g.seed = opt_.design_seed + 7919 * round;
        return GaussianProcess::fit(X, y, g);
    }

    // The evaluations made before (CalibrationOptions::prior): in the
    // history first, ok, with their residual vectors, no budget.
    void add_prior(const std::vector<PriorEvaluation>& prior) {
        for (const PriorEvaluation& p : prior) {
            if (p.unit.size() != params_.size())
                throw std::invalid_argument("calibrate: a prior evaluation has " + std::to_string(p.unit.size()) +
                                            " coordinates for " + std::to_string(params_.size()) + " parameters");
            for (double u : p.unit)
                if (!(u >= 0.0 && u <= 1.0)) throw std::invalid_argument("calibrate: a prior evaluation lies outside the bounds");
            if (!(std::isfinite(p.misfit) && p.misfit >= 0.0))
                throw std::invalid_argument("calibrate: a prior evaluation's misfit must be finite and >= 0");
            Evaluation ev;
            ev.index = res_.history.size();
            ev.kind = "prior";
            ev.unit = p.unit;
            ev.values = from_unit(params_, p.unit);
            ev.seed = p.seed;
            ev.attempts = p.attempts;
            ev.ok = true;
            ev.misfit = p.misfit;
            res_.history.push_back(ev);
            residuals_.push_back(p.residual);
        }
    }

    CalibrationResult& result() { return res_; }
    const std::vector<double>& reported_n_eff() const { return n_eff_reported_; }
    const std::vector<std::vector<double>>& residuals() const { return residuals_; }

private:
    std::vector<EvaluationResult> call(const std::vector<EvaluationRequest>& req) {
        std::vector<EvaluationResult> out = evaluate_(req);
        if (out.size() != req.size())
            throw std::runtime_error("calibrate: the evaluator returned " + std::to_string(out.size()) +
                                     " results for " + std::to_string(req.size()) + " requests");
        res_.points_used += req.size();
        return out;
    }

    static bool accept(Evaluation& ev, const EvaluationResult& r) {
        ev.ok = r.ok && std::isfinite(r.misfit) && r.misfit >= 0.0;
        ev.misfit = ev.ok ? r.misfit : 0.0;
        ev.error = r.ok && !ev.ok ? "misfit not finite and >= 0" : r.error;
        return ev.ok;
    }

    const std::vector<CalibrationParameter>& params_;
    const BatchEvaluator& evaluate_;
    const CalibrationOptions& opt_;
    CalibrationResult res_;
    std::vector<double> n_eff_reported_;
    std::vector<std::vector<double>> residuals_;  // per history index; empty for a failure or none given
};

// The residuals' local linear model r(u) = c + J (u - centre), fitted by least
// squares to the evaluations nearest the centre (see the header comment).
struct LocalModel {
    bool ok = false;
    Eigen::VectorXd c;       // n
    Eigen::MatrixXd J;       // n x d, each column shrunk by its noise
    Eigen::VectorXd spread;  // largest |u_k - centre_k| of the points used
    std::vector<double> shrink;
    std::size_t points = 0;
};

LocalModel fit_local_model(const std::vector<Evaluation>& hist, const std::vector<std::vector<double>>& res,
                           const Eigen::VectorXd& centre, const std::vector<double>& length_scales,
                           double min_spread_scale = 0.0) {
    const std::size_t d = static_cast<std::size_t>(centre.size());
    LocalModel m;
    std::size_t n = 0;
    std::vector<std::pair<double, std::size_t>> near;
    for (std::size_t i = 0; i < hist.size() && i < res.size(); ++i) {
        if (!hist[i].ok || res[i].empty()) continue;
        if (n == 0) n = res[i].size();
        if (res[i].size() != n) return m;  // residual vectors of different lengths: no common model
        double dist = 0.0;
        for (std::size_t k = 0; k < d; ++k)
            dist += std::pow((hist[i].unit[k] - centre(static_cast<Eigen::Index>(k))) / length_scales[k], 2);
        near.emplace_back(dist, i);
    }
    // The nearest 4 d points (at least 2 d + 4), more while they do not span
    // every direction: replicates and a search that returns to one point
    // leave the nearest points on top of each other.
    std::sort(near.begin(), near.end());
    std::size_t K = std::min(near.size(), std::max<std::size_t>(4 * d, 2 * d + 4));
    if (n == 0 || K < 2 * d + 3) return m;
    if (min_spread_scale > 0.0) {
        // Per axis: the spread wanted, at most half the cube and at most what
        // the evaluations reach at all; the nearest points are taken until
        // every axis has it.
        const auto off = [&](std::size_t r, std::size_t k) {
            return std::abs(hist[near[r].second].unit[k] - centre(static_cast<Eigen::Index>(k)));
        };
        std::vector<double> want(d), got(d, 0.0);
        for (std::size_t k = 0; k < d; ++k) {
            double reach = 0.0;
            for (std::size_t r = 0; r < near.size(); ++r) reach = std::max(reach, off(r, k));
            want[k] = std::min({min_spread_scale * length_scales[k], 0.5, reach});
        }
        const auto take = [&](std::size_t r) {
            for (std::size_t k = 0; k < d; ++k) got[k] = std::max(got[k], off(r, k));
        };
        const auto spans = [&] {
            for (std::size_t k = 0; k < d; ++k)
                if (got[k] < want[k]) return false;
            return true;
        };
        for (std::size_t r = 0; r < K; ++r) take(r);
        while (K < near.size() && !spans()) take(K++);
    }
    const Eigen::Index di = static_cast<Eigen::Index>(d), ni = static_cast<Eigen::Index>(n);
    Eigen::MatrixXd A, B;
    Eigen::LDLT<Eigen::MatrixXd> ldlt;
    for (;; K = std::min(near.size(), K + d)) {
        const Eigen::Index Ki = static_cast<Eigen::Index>(K);
        A.resize(Ki, 2 * di + 1);
        B.resize(Ki, ni);
        m.spread = Eigen::VectorXd::Zero(di);
        for (Eigen::Index r = 0; r < Ki; ++r) {
            const std::size_t i = near[static_cast<std::size_t>(r)].second;
            A(r, 0) = 1.0;
            for (Eigen::Index k = 0; k < di; ++k) {
                A(r, k + 1) = hist[i].unit[static_cast<std::size_t>(k)] - centre(k);
                A(r, di + 1 + k) = A(r, k + 1) * A(r, k + 1);  // the curvature along each axis
                m.spread(k) = std::max(m.spread(k), std::abs(A(r, k + 1)));
            }
            B.row(r) = Eigen::Map<const Eigen::RowVectorXd>(res[i].data(), ni);
        }
        ldlt.compute(A.transpose() * A);
        if (ldlt.info() == Eigen::Success && ldlt.rcond() > 1e-8) break;
        if (K == near.size()) return m;
    }
    const Eigen::MatrixXd C = ldlt.solve(A.transpose() * B);  // (2 d + 1) x n
    const Eigen::MatrixXd E = B - A * C;
    const double s2 = E.squaredNorm() / (static_cast<double>(K - 2 * d - 1) * static_cast<double>(n));
    const Eigen::MatrixXd inv = ldlt.solve(Eigen::MatrixXd::Identity(2 * di + 1, 2 * di + 1));
    m.c = C.row(0).transpose();
    m.J = C.middleRows(1, di).transpose();
    for (Eigen::Index k = 0; k < di; ++k) {
        // Positive-part James-Stein: a column no larger than its noise is no
        // information (an inert parameter's column is pure noise, and over n
        // components its squared norm would add up to a false sensitivity).
        // The noise norm is chi^2 with n degrees of freedom (relative sd
        // sqrt(2 / n)); the column must exceed it by 3 of those sd to count.
        const double noise = static_cast<double>(n) * s2 * inv(k + 1, k + 1) *
                             (1.0 + 3.0 * std::sqrt(2.0 / static_cast<double>(n)));
        const double norm2 = m.J.col(k).squaredNorm();
        const double f = norm2 > 0.0 ? std::max(0.0, 1.0 - noise / norm2) : 0.0;
        m.J.col(k) *= f;
        m.shrink.push_back(f);
    }
    m.points = K;
    m.ok = true;
    return m;
}

}  // namespace

double effective_observations(const std::vector<double>& r) {
    const std::size_t n = r.size();
    if (n == 0) return 1.0;
    double c0 = 0.0;
    for (double v : r) c0 += v * v;
    if (!(c0 > 0.0)) return static_cast<double>(n);
    double tau = 1.0;
    for (std::size_t k = 1; k < n; ++k) {
        double ck = 0.0;
        for (std::size_t i = 0; i + k < n; ++i) ck += r[i] * r[i + k];
        const double rho = ck / c0;
        if (!(rho > 0.0)) break;
        tau += 2.0 * rho;
    }
    return std::clamp(static_cast<double>(n) / tau, 1.0, static_cast<double>(n));
}

CalibrationResult calibrate(const std::vector<CalibrationParameter>& params, const BatchEvaluator& evaluate,
                            const CalibrationOptions& opt) {
    if (params.empty()) throw std::invalid_argument("calibrate: no parameter to fit");
    for (const CalibrationParameter& p : params) p.validate();
    if (opt.batch_size == 0) throw std::invalid_argument("calibrate: batch_size must be >= 1");
    const std::size_t d = params.size();
    // the default design, less what the prior evaluations already cover, and
    // at least d + 1 points of its own (the priors may all lie in a plane of
    // the space, as a refit's do)
    const std::size_t n_auto = std::max(4 * d, d + 3), n_prior = opt.prior.size();
    const std::size_t n0 = opt.initial_points > 0 ? opt.initial_points
                                                  : std::max(d + 1, n_auto > n_prior ? n_auto - n_prior : 0);
    if (n0 < 2 || n0 + opt.replicates + opt.refine_steps > opt.budget)
        throw std::invalid_argument("calibrate: a budget of " + std::to_string(opt.budget) + " points cannot hold " +
                                    std::to_string(n0) + " initial points, " + std::to_string(opt.refine_steps) +
                                    " refinement steps and " + std::to_string(opt.replicates) + " replicates");
    Loop loop(params, evaluate, opt);
    CalibrationResult& res = loop.result();
    loop.add_prior(opt.prior);
    (void)loop.run(latin_hypercube(n0, d, opt.design_seed), "design", 0);

    std::size_t quiet_rounds = 0;
    res.stop_reason = "budget spent: another round of " + std::to_string(opt.batch_size) +
                      " acquisition(s) would leave no room in the " + std::to_string(opt.budget) + " points for " +
                      std::to_string(opt.refine_steps) + " refinement step(s) and " + std::to_string(opt.replicates) +
                      " replicate(s)";
    while (res.points_used + opt.batch_size + opt.replicates + opt.refine_steps <= opt.budget) {
        ++res.rounds;
        const GaussianProcess gp = loop.surrogate(res.rounds);
        const BatchProposal b = propose_batch(gp, opt.batch_size, opt.acquisition);
        const double ei = *std::max_element(b.expected_improvement.begin(), b.expected_improvement.end());
        quiet_rounds = ei < opt.stop_ei ? quiet_rounds + 1 : 0;
        if (quiet_rounds >= opt.stop_patience) {
            res.stop_reason = "expected improvement of ln S below " + std::to_string(opt.stop_ei) + " for " +
                              std::to_string(opt.stop_patience) + " rounds";
            break;
        }
        std::vector<std::vector<double>> units;
        for (const Eigen::VectorXd& x : b.points) units.push_back(to_std(x));
        (void)loop.run(units, "acquisition", res.rounds);
    }

    GaussianProcess gp = loop.surrogate(res.rounds + 1);
    Eigen::VectorXd ustar = minimise_posterior_mean(gp, opt.acquisition);
    // Gauss-Newton refinement on the residuals' local model: the surrogate
    // locates the basin, the residual vectors locate its bottom far better
    // than a noisy scalar can. Each step is kept inside the cloud of points
    // its model was fitted to, and evaluated, so the next model is centred on
    // a point it has seen.
    for (std::size_t s = 0; s < opt.refine_steps && res.points_used + 1 + opt.replicates <= opt.budget; ++s) {
        const LocalModel lm = fit_local_model(res.history, loop.residuals(), ustar, gp.hyperparameters().length_scales);
        if (!lm.ok) {
            res.stop_reason += "; the refinement stopped after " + std::to_string(s) + " of " +
                               std::to_string(opt.refine_steps) +
                               " step(s): too few points near the estimate for a local model of the residuals";
            break;
        }
        Eigen::VectorXd step = lm.J.completeOrthogonalDecomposition().solve(-lm.c);
        for (Eigen::Index k = 0; k < step.size(); ++k) step(k) = std::clamp(step(k), -lm.spread(k), lm.spread(k));
        ustar = (ustar + step).cwiseMax(0.0).cwiseMin(1.0);
        (void)loop.run({to_std(ustar)}, "refine", res.rounds + 1);
        gp = loop.surrogate(res.rounds + 2 + s);
    }
    res.best_unit = to_std(ustar);
    res.best_values = from_unit(params, res.best_unit);

    const std::size_t nrep = std::min(opt.replicates, opt.budget - std::min(opt.budget, res.points_used));
    std::vector<std::vector<double>> rep_res;
    if (nrep > 0) {
        const std::size_t first = res.history.size();
        rep_res = loop.run(std::vector<std::vector<double>>(nrep, res.best_unit), "replicate", res.rounds + 1);
        for (std::size_t i = first; i < res.history.size(); ++i)
            if (res.history[i].ok) res.replicate_misfits.push_back(res.history[i].misfit);
        gp = loop.surrogate(res.rounds + 2);
    }
    if (res.points_used < opt.budget)
        res.stop_reason += "; " + std::to_string(opt.budget - res.points_used) + " of the " +
                           std::to_string(opt.budget) + " points unused";
    res.predicted_misfit = std::max(0.0, std::exp(gp.predict_mean(ustar)) - k_misfit_floor);
    res.gp_noise_sd_log = std::sqrt(gp.noise_variance());
    if (res.replicate_misfits.size() >= 2) {
        double m = 0.0, v = 0.0;
        for (double s : res.replicate_misfits) m += to_log(s) / static_cast<double>(res.replicate_misfits.size());
        for (double s : res.replicate_misfits) v += (to_log(s) - m) * (to_log(s) - m);
        res.seed_noise_sd_log = std::sqrt(v / static_cast<double>(res.replicate_misfits.size() - 1));
    }

    const LocalModel lm = fit_local_model(res.history, loop.residuals(), ustar, gp.hyperparameters().length_scales);
    // The same model on a cloud that reaches one GP length scale from u* along
    // every axis (at most half the cube, at most what the evaluations reach):
    // the check on a narrow cloud's slopes.
    const LocalModel wide = fit_local_model(res.history, loop.residuals(), ustar, gp.hyperparameters().length_scales,
                                            k_wide_cloud_length_scales);
    std::vector<std::vector<double>> rr;
    if (lm.ok)
        for (std::vector<double>& r : rep_res)
            if (static_cast<Eigen::Index>(r.size()) == lm.c.size()) rr.push_back(std::move(r));
    // The likelihood of a local model (the header comment); `report` writes
    // its sigma^2, n_eff, packing sd and method into the result.
    const auto local_density = [&](const LocalModel& m, bool report) -> std::function<double(const Eigen::VectorXd&)> {
        // The residual at the estimate: the replicates' mean, else the model's value there.
        const Eigen::Index n = m.c.size();
        Eigen::VectorXd rbar = Eigen::VectorXd::Zero(n);
        double var_sim = 0.0;
        const double R = static_cast<double>(rr.size());
        if (rr.empty()) {
            rbar = m.c;
        } else {
            for (const std::vector<double>& r : rr) rbar += Eigen::Map<const Eigen::VectorXd>(r.data(), n) / R;
            if (rr.size() >= 2)
                for (const std::vector<double>& r : rr)
                    var_sim += (Eigen::Map<const Eigen::VectorXd>(r.data(), n) - rbar).squaredNorm() /
                               ((R - 1.0) * static_cast<double>(n));
        }
        // What the parameters cannot explain: rbar without its part along J's columns.
        const Eigen::ColPivHouseholderQR<Eigen::MatrixXd> qr(m.J);
        const Eigen::Index rank = qr.rank();
        const Eigen::MatrixXd Q = qr.householderQ() * Eigen::MatrixXd::Identity(n, rank);
        const Eigen::VectorXd perp = rbar - Q * (Q.transpose() * rbar);
        const double dof = static_cast<double>(std::max<Eigen::Index>(n - rank, 1));
        if (report) res.sigma2_sim = var_sim;
        // rbar carries the measured curve's scatter and var_sim / R of the
        // replicates' own: both move the centre of the likelihood, both count.
        const double sigma2 = std::max(perp.squaredNorm() / dof, k_misfit_floor);
        const double n_eff = effective_observations(to_std(perp));
        if (report) {
            res.sigma2 = sigma2;
            res.n_eff = n_eff;
        }
        // The likelihood is the Gaussian one of the linearised residuals, in
        // the parameters J resolves (columns not shrunk to zero; the others
        // stay flat, "not identified" as the bounds allow). Its covariance
        // has two parts:
        //  - white: s_w (J^T J)^-1, s_w = sigma^2 n / n_eff;
        //  - packing: a packing changes the whole curve at once, mostly along
        //    the parameters' directions, where perp cannot see it, and the
        //    measured sample is one more packing. Each replicate's deviation
        //    from their mean maps to the parameter shift least squares gives
        //    it, delta_i = (J^T J)^-1 J^T (r_i - rbar), with covariance Cs on
        //    R - 1 degrees of freedom: a simulated curve's whole scatter
        //    along the parameters, white part included. The packing part is
        //    what Cs holds beyond the white part, (Cs - Cw)_+ (its positive
        //    semidefinite part), scaled by (t_{0.95, R-1} / z_{0.95})^2 for the
        //    few degrees of freedom it is estimated on, so that the 90 %
        //    interval keeps its nominal coverage; rbar, a mean of R
        //    simulated curves, adds Cs / R.
        //    C = Cw + (t / z)^2 (Cs - Cw)_+ + Cs / R.
        const Eigen::Index d_all = m.J.cols();
        std::vector<Eigen::Index> act;
        for (Eigen::Index k = 0; k < d_all; ++k)
            if (m.J.col(k).squaredNorm() > 0.0) act.push_back(k);
        const Eigen::Index da = static_cast<Eigen::Index>(act.size());
        Eigen::MatrixXd P = Eigen::MatrixXd::Zero(d_all, d_all);  // precision
        Eigen::VectorXd mode = Eigen::VectorXd::Zero(d_all);      // offset of the likelihood's centre from u*
        if (report) res.seed_parameter_sd.assign(static_cast<std::size_t>(d_all), 0.0);
        if (da > 0) {
            Eigen::MatrixXd Ja(n, da);
            for (Eigen::Index k = 0; k < da; ++k) Ja.col(k) = m.J.col(act[static_cast<std::size_t>(k)]);
            const Eigen::LDLT<Eigen::MatrixXd> ga(Ja.transpose() * Ja);
            const double s_w = sigma2 * static_cast<double>(n) / n_eff;
            Eigen::MatrixXd C = s_w * ga.solve(Eigen::MatrixXd::Identity(da, da));
            if (rr.size() >= 2) {
                Eigen::MatrixXd Cs = Eigen::MatrixXd::Zero(da, da);
                for (const std::vector<double>& r : rr) {
                    const Eigen::VectorXd di =
                        ga.solve(Ja.transpose() * (Eigen::Map<const Eigen::VectorXd>(r.data(), n) - rbar));
                    Cs += di * di.transpose();
                }
                Cs /= R - 1.0;
                const double t = student_t_95(rr.size() - 1) / k_z95;
                const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(Cs - C);
                const Eigen::MatrixXd pack = es.eigenvectors() * es.eigenvalues().cwiseMax(0.0).asDiagonal() *
                                             es.eigenvectors().transpose();
                for (Eigen::Index k = 0; k < da && report; ++k)
                    res.seed_parameter_sd[static_cast<std::size_t>(act[static_cast<std::size_t>(k)])] =
                        std::sqrt(pack(k, k));
                C += t * t * pack + Cs / R;
            }
            const Eigen::MatrixXd Pa = C.ldlt().solve(Eigen::MatrixXd::Identity(da, da));
            const Eigen::VectorXd ma = -ga.solve(Ja.transpose() * rbar);
            for (Eigen::Index i = 0; i < da; ++i) {
                // kept inside the cloud the local model was fitted to, as the
                // refinement steps are: beyond it the linear model is a guess
                const Eigen::Index k = act[static_cast<std::size_t>(i)];
                mode(k) = std::clamp(ma(i), -m.spread(k), m.spread(k));
                for (Eigen::Index j = 0; j < da; ++j)
                    P(k, act[static_cast<std::size_t>(j)]) = Pa(i, j);
            }
        }
        std::function<double(const Eigen::VectorXd&)> density = [P, mode, ustar](const Eigen::VectorXd& u) {
            const Eigen::VectorXd e = u - ustar - mode;
            return -0.5 * e.dot(P * e);
        };
        if (report)
            res.uncertainty_method =
            "Gaussian likelihood of the residuals' local linear model (least squares on the " +
            std::to_string(m.points) + " evaluations nearest the estimate, columns shrunk by their noise), sigma^2 "
            "and n_eff from the residual left unexplained by the parameters" +
            (rr.size() >= 2 ? std::string(", plus the parameter covariance of a packing from ") +
                                  std::to_string(rr.size()) + " seed replicates (t-scaled)"
                            : rr.empty() ? std::string() : std::string(" and 1 seed replicate")) +
            ", flat prior on the bounds, adaptive importance sampling";
        return density;
    };
    std::function<double(const Eigen::VectorXd&)> log_density;
    if (lm.ok) log_density = local_density(lm, true);
    // The surrogate's view: -n_eff (Sbar(u) - Sbar(u*)) / (2 sigma^2) on the
    // GP's mean misfit, sigma^2 = Sbar(u*), n_eff the local model's (else
    // the evaluations' own, 1 when they report none). It sees every
    // evaluation, the far ones included, through their scalar misfits only,
    // so a local model that reads a packing's shift as a slope does not
    // fool it.
    const double n_eff_surrogate = [&] {
        if (lm.ok) return res.n_eff;  // the local model's estimate of the independent observations
        std::vector<double> ne = loop.reported_n_eff();
        std::sort(ne.begin(), ne.end());
        return ne.empty() || !(ne[ne.size() / 2] >= 1.0) ? 1.0 : ne[ne.size() / 2];
    }();
    const double sref = std::max(res.predicted_misfit, k_misfit_floor);
    const double kk = n_eff_surrogate / (2.0 * sref);
    const std::function<double(const Eigen::VectorXd&)> surrogate_density = [&gp, kk, sref](const Eigen::VectorXd& u) {
        return -kk * (std::exp(gp.predict_mean(u)) - k_misfit_floor - sref);
    };
    const std::string surrogate_method =
        std::string("Gaussian likelihood on the surrogate with sigma^2 = the misfit at the estimate and ") +
        (lm.ok ? "the local model's n_eff" : "the evaluations' n_eff");
    PosteriorOptions po = opt.posterior;
    po.seed = opt.posterior.seed + opt.design_seed;
    PosteriorSummary post;
    if (!lm.ok) {
        res.sigma2 = sref;
        res.n_eff = n_eff_surrogate;
        res.uncertainty_method = surrogate_method + " (no residual vectors), flat prior on the bounds, adaptive "
                                                    "importance sampling";
        post = sample_posterior(surrogate_density, d, po);
        for (std::size_t i = 0; i < d; ++i) res.surrogate_identified.push_back(post.intervals[i].identified);
    } else {
        // The local model's posterior, checked below against the wide
        // cloud's and the surrogate's (the header comment, "Check").
        post = sample_posterior(log_density, d, po);
    }
    // The densities the reported posterior mixes when the checks disagree
    // with the local model (the header comment).
    std::vector<std::function<double(const Eigen::VectorXd&)>> mix{log_density};
    if (lm.ok && opt.wide_cloud_check && wide.ok && wide.points > lm.points) {
        const std::function<double(const Eigen::VectorXd&)> wide_density = local_density(wide, false);
        PosteriorOptions pw = po;
        pw.seed = po.seed + 3333;
        const PosteriorSummary wp = sample_posterior(wide_density, d, pw);
        std::string apart;
        // Only disjoint intervals: an equal mixture spans both of them then,
        // while a mixture with a sharp posterior inside a broad one can have
        // a narrower central interval than the broad one alone.
        for (std::size_t i = 0; i < d; ++i)
            if (post.intervals[i].upper < wp.intervals[i].lower || wp.intervals[i].upper < post.intervals[i].lower) {
                if (!apart.empty()) apart += ", ";
                apart += params[i].name;
            }
        res.uncertainty_method += "; checked against the same model on the " + std::to_string(wide.points) +
                                  " nearest evaluations that reach a length scale of the surrogate (at most half the "
                                  "bounds) along every parameter";
        if (!apart.empty()) {
            res.uncertainty_method += ", whose interval of " + apart +
                                      " does not overlap the narrow cloud's: the two posteriors are mixed";
            mix.push_back(wide_density);
            post = sample_posterior_mixture(mix, d, po);
            res.mixed_with_wide_cloud = true;
        }
    }
    if (lm.ok && opt.surrogate_check) {
        PosteriorOptions ps = po;
        ps.seed = po.seed + 7777;
        const PosteriorSummary sur = sample_posterior(surrogate_density, d, ps);
        std::string disputed;
        for (std::size_t i = 0; i < d; ++i) {
            res.surrogate_identified.push_back(sur.intervals[i].identified);
            if (post.intervals[i].identified && !sur.intervals[i].identified) {
                if (!disputed.empty()) disputed += ", ";
                disputed += params[i].name;
            }
        }
        res.uncertainty_method += "; checked against the surrogate's posterior (" + surrogate_method + ")";
        if (!disputed.empty()) {
            res.uncertainty_method += ", which does not resolve " + disputed + ": the reported posterior mixes it in";
            mix.push_back(surrogate_density);
            post = sample_posterior_mixture(mix, d, po);
            res.mixed_with_surrogate = true;
        }
    }
    res.posterior_ess = post.ess;
    res.correlation = post.correlation;
    for (std::size_t i = 0; i < d; ++i) {
        const ParameterInterval& pi = post.intervals[i];
        ParameterEstimate e;
        e.name = params[i].name;
        e.value = res.best_values[i];
        e.median = params[i].from_unit(pi.median);
        e.lower = params[i].from_unit(pi.lower);
        e.upper = params[i].from_unit(pi.upper);
        e.unit = pi;
        res.parameters.push_back(e);
    }
    for (const Eigen::VectorXd& u : post.draws) res.posterior_draws.push_back(to_eigen(from_unit(params, to_std(u))));
    res.residuals = loop.residuals();
    return res;
}

}  // namespace shearlab
