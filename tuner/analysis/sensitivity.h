// Sensitivity and robustness of a tuning problem's cost at given gains
// (`ddtune sensitivity`, sensitivity.json; schema in docs/sensitivity.schema.json).
//
// - Local: dJ/dk and the elasticities d ln J / d ln k = (k / J) dJ/dk from Jets
//   through the rollouts, for the cost and for every scenario term; the
//   Gauss-Newton matrix H = J_r^T J_r of the tracking residuals r (cost/problem.h)
//   in log10-gain coordinates, the covariance s^2 H^-1 with s^2 = |r|^2 / (m - p),
//   standard errors, correlations, the condition number of H and a warning for
//   every pair of gains with |correlation| > 0.9 or an eigen-direction of H whose
//   eigenvalue is below 1e-8 of the largest (a combination the fit cannot see).
// - One-at-a-time sweeps: each gain times 10^t, t log-spaced in [-decades, decades].
// - Robustness: Monte Carlo over robot and motor parameters (relative spread,
//   normal or uniform), seeded and portable (core/base/rng.h); cost quantiles, worst
//   case, CVaR_alpha (mean of the worst (1 - alpha) fraction), the fractions that
//   diverge or never arrive, and the Spearman rank correlation of each
//   parameter with the cost (which parameter drives the spread).
// - Global: Sobol first and total indices (Saltelli sampling, Jansen estimator,
//   bootstrap intervals) and Morris mu*, sigma of ln J over the search
//   space's bounds (uniform in the search coordinates, log10 by default); ln J
//   because over the whole box J spans orders of magnitude.
// Every sample goes through batch_map: bit-identical for 1 or 2 threads.
#pragma once

#include <array>
#include <cmath>
#include <cstdint>
#include <utility>
#include <string>
#include <vector>

#include "cost/problem.h"
#include "tuner/analysis/global_sensitivity.h"
#include "tuner/eval/context.h"
#include "tuner/eval/search_space.h"

namespace ddtune {

enum class Distribution { kInvalid, kNormal, kUniform };
template <>
struct EnumNames<Distribution> {
  static constexpr std::array<std::pair<Distribution, const char*>, 2> kEntries = {
      {{Distribution::kNormal, "normal"}, {Distribution::kUniform, "uniform"}}};
};

/// A robot or motor parameter known to a relative spread: factor 1 + spread z,
/// z standard normal (truncated at |z| <= 3) or uniform in [-1, 1].
struct UncertainParameter {
  std::string name;  ///< one of uncertain_parameter_names()
  double spread = 0.1;
  Distribution distribution = Distribution::kNormal;
};

/// The names UncertainParameter accepts: the robot and motor fields marked
/// uncertain in their tables (core/params.cc), in table order.
const std::vector<std::string>& uncertain_parameter_names();

/// Multiplies the named parameter of `sc` by `factor`.
void scale_parameter(Scenario& sc, const std::string& name, double factor);

struct SensitivityOptions {
  std::vector<UncertainParameter> uncertain;  ///< default: see default_uncertainty()
  long samples = 200;                         ///< Monte Carlo samples
  double cvar_alpha = 0.9;
  std::uint64_t seed = 1;
  int sweep_points = 21;
  double sweep_decades = 1.0;
  SobolOptions sobol;                         ///< base_samples etc.
  MorrisOptions morris;
  int global_scenario = -1;                   ///< Sobol/Morris on this scenario only (-1: the whole problem)
  EvalContext context;                        ///< where the evaluations go (tuner/eval/context.h)
};

/// 10 % normal on masses, inertias, wheel radius, half track, R_a, K_t, K_b; 5 % on V_max.
std::vector<UncertainParameter> default_uncertainty();

/// The factors (one row per sample, one column per parameter) drawn serially from the seed.
std::vector<std::vector<double>> draw_factors(const std::vector<UncertainParameter>& u, long samples,
                                              std::uint64_t seed);

/// `problem` with every scenario replicated for each sample of the robot and
/// motor parameters, weights divided by the sample count: its cost is the mean,
/// CVaR or worst cost over the samples (robust tuning, `tune --robust`); each
/// constraint holds on every sample. Its least-squares residuals (Ceres) always
/// stand for the mean.
TuningProblem robust_problem(const TuningProblem& problem, const std::vector<UncertainParameter>& u, long samples,
                             std::uint64_t seed, const RobustObjective& objective = {});

struct LocalSensitivity {
  double cost = 0;
  std::vector<double> gradient;    ///< dJ/dk, gain units, six entries
  std::vector<double> elasticity;  ///< d ln J / d ln k
  struct Term {
    std::string scenario, metric;
    double value = 0;
    std::vector<double> gradient, elasticity;
  };
  std::vector<Term> terms;
  // Gauss-Newton of the tracking fit, over the search space's free gains (log10 coordinates).
  std::vector<std::string> fit_gains;
  std::vector<double> standard_error_log10;  ///< of log10 k
  std::vector<double> relative_standard_error;  ///< of k, ln(10) * se_log10
  std::vector<std::vector<double>> correlation;
  std::vector<double> eigenvalues;             ///< of H, ascending
  std::vector<std::vector<double>> eigenvectors;  ///< columns as rows, same order
  double condition_number = 0;
  double residual_variance = 0;
  /// False when the fit cannot be trusted (fit_not_available says why); the
  /// vectors above are then empty. Standard errors and correlations are NaN
  /// for the gains the fit cannot see (JSON null).
  bool fit_available = false;
  std::string fit_not_available;
  std::vector<std::string> warnings;
};

LocalSensitivity local_sensitivity(const TuningProblem& problem, const SearchSpace& space, const Gains& g);

/// A check of the forward-mode gradient of J against central differences,
/// per gain: step h_i = rel_step |k_i| (rel_step where k_i = 0). Where the runs
/// saturate and chatter, J is not smooth at the scale of one RK4 step and the
/// forward-mode tangent can grow without bound (1e120 and more) while J
/// itself barely moves; a gain whose two estimates disagree (relative
/// difference > 0.5, or a forward-mode elasticity above 1e6) is flagged.
struct DerivativeCheck {
  double rel_step = 1e-4;
  std::vector<double> finite_difference;  ///< dJ/dk_i by central differences
  std::vector<bool> agrees;
  std::vector<std::string> warnings;
  bool all_agree() const;
};
DerivativeCheck check_derivatives(const TuningProblem& problem, const Gains& g, const LocalSensitivity& L,
                                  double rel_step = 1e-4, const EvalContext& ctx = {});

/// Gauss-Newton covariance from a residual Jacobian (m x p, row-major) and the
/// residuals: s^2 (J^T J)^+ with s^2 = |r|^2 / (m - p), from the SVD of J (the
/// pseudo-inverse drops directions below 1e-12 of the largest eigenvalue).
/// Exposed for testing.
std::vector<std::vector<double>> gauss_newton_covariance(const std::vector<double>& jac, const std::vector<double>& r,
                                                         int p, double* s2 = nullptr);

/// The Gauss-Newton report of a least-squares fit with residuals r and Jacobian
/// jac (m x p, row-major; parameter j named names[j]), from the SVD of J, not
/// an eigen-solve of J^T J. Not available (with the reason, also as the first
/// warning) when the residuals or the Jacobian are not finite, when a tangent
/// is implausibly large (over 1e8 times the largest residual, at least 1: a run
/// that saturates or chatters, where forward-mode derivatives grow without
/// bound), when J is zero, or when m <= p. Otherwise: the eigenvalues
/// sigma_i^2 of H = J^T J (ascending, never negative) and eigenvectors, the
/// condition number (infinite when H is singular), standard errors
/// sqrt(s^2 H^+_ii) and correlations, except for the parameters of a direction
/// with eigenvalue below 1e-8 of the largest, whose standard errors are NaN
/// (not identifiable; a warning names the combination).
struct GaussNewtonFit {
  bool available = false;
  std::string not_available;
  double residual_variance = NAN;
  std::vector<double> standard_error;
  std::vector<std::vector<double>> correlation;
  std::vector<double> eigenvalues;
  std::vector<std::vector<double>> eigenvectors;
  double condition_number = NAN;
  std::vector<bool> identifiable;
  std::vector<std::string> warnings;
};
GaussNewtonFit analyse_gauss_newton(const std::vector<double>& jac, const std::vector<double>& r, int p,
                                    const std::vector<std::string>& names);

struct Sweep {
  std::string gain;
  std::vector<double> factor, value, cost;
  std::vector<Evaluation<double>> evaluations;
};
std::vector<Sweep> one_at_a_time(const TuningProblem& problem, const Gains& g, const SensitivityOptions& o);

struct Robustness {
  std::vector<std::vector<double>> factors;  ///< samples x parameters
  std::vector<double> cost;                  ///< per sample
  double mean = 0, stddev = 0, worst = 0, cvar = 0, nominal = 0;
  std::vector<std::pair<double, double>> quantiles;  ///< (p, value) for p = 0.05, 0.25, 0.5, 0.75, 0.95
  double diverged_fraction = 0, missed_arrival_fraction = 0;
  std::vector<double> spearman;  ///< per parameter, with the cost
};
Robustness robustness(const TuningProblem& problem, const Gains& g, const SensitivityOptions& o);

struct GlobalSensitivity {
  std::vector<std::string> gains;
  SobolResult sobol;
  MorrisResult morris;
};
GlobalSensitivity global_sensitivity(const TuningProblem& problem, const SearchSpace& space,
                                     const SensitivityOptions& o);

/// Spearman rank correlation (average ranks for ties).
double spearman(const std::vector<double>& a, const std::vector<double>& b);

}  // namespace ddtune
