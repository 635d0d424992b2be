// Tuners: Options -> tune() -> Summary (the Ceres shape). Every method sees the
// same problem through the same Objective, which counts evaluations and records
// the best cost found so far against evaluations and wall time, so methods are
// compared on equal terms.
//
// Constraints: COBYLA, ISRES, SLSQP and MMA handle them natively; every other
// method minimises the merit cost + rho sum max(0, g_i)^2 (rho = 1e3), and the
// best point is chosen by that merit for all methods alike.
#pragma once

#include <chrono>
#include <cstdint>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "cost/problem.h"
#include "tuner/search_space.h"

namespace ddtune {

struct TunerOptions {
  /// "ceres", "multistart", or an NLopt algorithm name (GN_CRS2_LM, GN_DIRECT_L,
  /// GN_ISRES, GN_MLSL_LDS, LN_BOBYQA, LN_SBPLX, LN_COBYLA, LN_NELDERMEAD,
  /// LD_LBFGS, LD_SLSQP, LD_MMA).
  std::string method = "LN_BOBYQA";
  /// Maximum cost evaluations. A value-and-gradient evaluation (Jets through the
  /// rollout, about as costly as 1 + dim plain rollouts) is charged 1 + dim.
  long budget = 300;
  std::uint64_t seed = 1;   ///< for stochastic methods
  double xtol_rel = 1e-6;   ///< local convergence tolerance in search coordinates
  bool parallel = true;     ///< multistart: run its local searches through batch_map
};

/// The methods tune() accepts.
const std::vector<std::string>& tuner_methods();
bool is_gradient_method(const std::string& method);

struct HistoryPoint {
  long evaluations;   ///< evaluations so far when this best was found
  double best_merit;  ///< best merit so far
  double wall_s;      ///< wall time since the start of the method
};

struct TuneSummary {
  std::string method;
  Gains gains;
  double cost = 0;            ///< J at the best gains
  double merit = 0;           ///< cost + constraint penalty
  double max_violation = 0;   ///< max(0, max_i g_i) at the best gains
  long evaluations = 0;       ///< all evaluations used
  long evaluations_to_best = 0;
  double wall_time_s = 0;
  double wall_to_best_s = 0;
  std::vector<HistoryPoint> history;
  Evaluation<double> evaluation;  ///< per-scenario metrics at the best gains
  nlohmann::json details;         ///< method-specific (NLopt result, Ceres report, ...)
};

/// Counts evaluations and tracks the best point; one per tuner run, single-threaded
/// unless a method evaluates a batch (then it records results in index order).
class Objective {
 public:
  static constexpr double kPenaltyWeight = 1e3;

  Objective(const TuningProblem& p, const SearchSpace& s);

  /// Merit at search coordinates x; records it.
  double merit(const double* x);
  /// Merit and its gradient (Jets), recorded as one evaluation.
  double merit_and_gradient(const double* x, double* grad);
  /// Evaluation<double> at x without recording (for constraint callbacks: cached).
  const Evaluation<double>& evaluation_at(const double* x);
  /// Records an evaluation done elsewhere (batches, Ceres).
  void record(const double* x, const Evaluation<double>& e);
  void record(const double* x, double cost, double violation_sq, double max_violation, long charge = 1);

  double merit_of(const Evaluation<double>& e) const;
  long evaluations() const { return evaluations_; }
  const TuningProblem& problem() const { return problem_; }
  const SearchSpace& space() const { return space_; }
  TuneSummary summary(const std::string& method) const;
  double elapsed() const;

 private:
  const TuningProblem& problem_;
  const SearchSpace& space_;
  std::chrono::steady_clock::time_point t0_;
  long evaluations_ = 0;
  std::vector<double> best_x_;
  double best_merit_ = INFINITY, best_cost_ = INFINITY, best_violation_ = 0;
  long best_at_ = 0;
  double best_wall_ = 0;
  std::vector<HistoryPoint> history_;
  std::vector<double> cache_x_;
  Evaluation<double> cache_;
};

/// Runs one method from space.start. Never throws for a valid problem and space.
TuneSummary tune(const TuningProblem& problem, const SearchSpace& space, const TunerOptions& options);

/// Summary of evaluating fixed gains (the "paper" entry of a comparison).
TuneSummary evaluate_fixed(const TuningProblem& problem, const Gains& gains, const std::string& label);

}  // namespace ddtune
