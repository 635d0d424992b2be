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
#include "tuner/progress.h"
#include "tuner/search_space.h"

namespace ddtune {

struct TunerOptions {
  /// "auto", "ceres", "multistart", or an NLopt algorithm name (GN_CRS2_LM, GN_DIRECT_L,
  /// GN_ISRES, GN_MLSL_LDS, LN_BOBYQA, LN_SBPLX, LN_COBYLA, LN_NELDERMEAD,
  /// LD_LBFGS, LD_SLSQP, LD_MMA).
  std::string method = "LN_BOBYQA";
  /// Maximum cost evaluations. A value-and-gradient evaluation (Jets through the
  /// rollout, about as costly as 1 + dim plain rollouts) is charged 1 + dim.
  long budget = 300;
  std::uint64_t seed = 1;   ///< for stochastic methods
  double xtol_rel = 1e-6;   ///< local convergence tolerance in search coordinates
  double initial_step = 0;  ///< NLopt's first step in search coordinates (0: NLopt's choice)
  bool parallel = true;     ///< multistart: run its local searches through batch_map
  long starts = 0;          ///< multistart: local searches (0: budget / 60, within [2, 16])
  Progress* progress = nullptr;  ///< progress lines (not owned); none if null
};

/// The budget a method gets when none is given: 1500 for auto, 300 otherwise.
long default_budget(const std::string& method);
/// The smallest budget with which a method can do anything for `dim` free gains
/// (a local method needs 2 dim + 2 evaluations to build its first model, a
/// multistart two such runs, auto eight); below it tune() would return the start.
long minimum_budget(const std::string& method, int dim);

/// A point is better when it is feasible (max violation <= 0) and the other is
/// not, or both are alike and its merit is lower: the search prefers feasible points.
bool better_point(double merit, double violation, double other_merit, double other_violation);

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
  std::vector<std::string> warnings;  ///< gains at a search bound, ... (one line each)
  SearchSpace space;              ///< the space searched (auto changes the given one)
};

/// Counts evaluations and tracks the best point; one per tuner run, single-threaded
/// unless a method evaluates a batch (then it records results in index order).
class Objective {
 public:
  static constexpr double kPenaltyWeight = 1e3;

  Objective(const TuningProblem& p, const SearchSpace& s, Progress* progress = nullptr);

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
  Progress* progress_;
};

/// Runs one method from space.start. Never throws for a valid problem and space
/// (a budget below minimum_budget() is the caller's to refuse).
TuneSummary tune(const TuningProblem& problem, const SearchSpace& space, const TunerOptions& options);

/// Summary of evaluating fixed gains (the "paper" entry of a comparison).
TuneSummary evaluate_fixed(const TuningProblem& problem, const Gains& gains, const std::string& label);

}  // namespace ddtune
