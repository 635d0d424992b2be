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
#include <optional>
#include <string>
#include <vector>

#include "cost/problem.h"
#include "tuner/eval/context.h"
#include "tuner/eval/progress.h"
#include "tuner/eval/search_space.h"

namespace ddtune {

struct TunerOptions {
  /// A name in tuner_registry(): "auto", "ceres", "multistart", or an NLopt
  /// algorithm name (GN_CRS2_LM, GN_DIRECT_L, GN_ISRES, GN_MLSL_LDS, LN_BOBYQA,
  /// LN_SBPLX, LN_COBYLA, LN_NELDERMEAD, LD_LBFGS, LD_SLSQP, LD_MMA).
  std::string method = "LN_BOBYQA";
  /// Maximum cost evaluations. A value-and-gradient evaluation (Jets through the
  /// rollout, about as costly as 1 + dim plain rollouts) is charged 1 + dim.
  long budget = 300;
  std::uint64_t seed = 1;   ///< for stochastic methods
  double xtol_rel = 1e-6;   ///< local convergence tolerance in search coordinates
  double initial_step = 0;  ///< NLopt's first step in search coordinates (0: NLopt's choice)
  /// multistart: run its local searches in lock step, their evaluations sharing
  /// batch lanes, threads and ranks (tuner/eval/lockstep.h); false: one after
  /// another. The same bits either way.
  bool parallel = true;
  long starts = 0;          ///< multistart: local searches (0: budget / 60, within [2, 16])
  /// multistart: racing. After race_after evaluations, only the race_keep
  /// starts with the best points so far (better_point; ties by start) go on,
  /// along the path they would have taken anyway; the others end there. So the
  /// answer is the unraced one whenever its best start is among them. 0: every
  /// start runs to its share (no race).
  long race_after = 0;
  long race_keep = 0;
  /// Iteration callbacks and stop requests (not owned; may be shared by runs in
  /// several threads); none if null. See tuner/eval/progress.h.
  SearchMonitor* monitor = nullptr;
  /// Where evaluations go: the journal, the MPI backends (tuner/eval/context.h;
  /// not owned). The default evaluates here and now. Never changes a result's bits.
  EvalContext context;

  /// True if tune() can run with these options; else false and, if `error` is
  /// not null, one line saying which option is wrong (as Ceres' Solver::Options).
  bool IsValid(std::string* error) const;
};

struct TuneSummary;
class GainEvaluator;  // tuner/eval/lockstep.h

/// What a tuning method is, for choosing one and for checking options: the one
/// place that knows the methods (tune() dispatches through it).
struct TunerMethod {
  enum class Kind { kLocal, kGlobal, kMultistart, kLeastSquares, kAuto };
  std::string name;
  Kind kind;
  bool handles_constraints;  ///< inequality constraints natively (else by the merit's penalty)
  bool needs_gradients;      ///< evaluates the cost's gradient (Jets), charged 1 + dim each
  long default_budget;       ///< the budget when none is given
  /// The smallest budget with which the method can do anything for `dim` free
  /// gains; below it tune() would return the start.
  long (*minimum_budget)(int dim);
  const char* description;   ///< a few words for --help
  TuneSummary (*run)(const TuningProblem&, const SearchSpace&, const TunerOptions&);
};
const char* to_string(TunerMethod::Kind kind);

/// Every method tune() accepts, in the order --help lists them.
const std::vector<TunerMethod>& tuner_registry();
/// The method of that name, or null.
const TunerMethod* find_tuner_method(const std::string& name);

/// Shorthands for the registry's fields (an unknown name: 300, 2 dim + 2, false).
long default_budget(const std::string& method);
long minimum_budget(const std::string& method, int dim);

/// A point is better when it is feasible (max violation <= 0) and the other is
/// not, or both are alike and its merit is lower: the search prefers feasible points.
bool better_point(double merit, double violation, double other_merit, double other_violation);

/// The names in tuner_registry(), in its order.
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
  /// multistart: each start's best gains, best first (better_point, ties by
  /// start); auto: its answer, then its multistart's. Starts for a search on a
  /// costlier model (tuner/search/auto_tuner.h, refine).
  std::vector<Gains> local_optima;
  /// The search was stopped by a callback (SIGINT in the tool) before it was
  /// done: the gains are the best point evaluated until then.
  bool interrupted = false;

  /// One line: method, cost, feasibility, evaluations, wall time, interrupted.
  std::string BriefReport() const;
  /// Several lines: BriefReport(), the gains, evaluations to the best, the
  /// per-scenario costs, the method's details and the warnings.
  std::string FullReport() const;
};

/// tuning.json's `best` and comparison.json's method entries: method, gains,
/// cost, merit, constraints, evaluations, wall times, history, per_scenario
/// (by `p`'s scenario names), details. Keys with "wall" in their names are the
/// measured times, the only values that differ between two runs.
nlohmann::ordered_json to_json(const TuneSummary& s, const TuningProblem& p);

/// Counts evaluations and tracks the best point; one per tuner run, single-threaded
/// unless a method evaluates a batch (then it records results in index order).
class Objective {
 public:
  static constexpr double kPenaltyWeight = 1e3;

  /// `evaluator`: where plain evaluations go (not owned; null: journaled_evaluate
  /// here and now). The lock-step multistart passes one that shares batches
  /// with other searches (tuner/eval/lockstep.h); gradient evaluations stay here.
  /// `ctx`: the journal and chunk runner of the plain and gradient evaluations here.
  Objective(const TuningProblem& p, const SearchSpace& s, const EvalContext& ctx = {},
            SearchMonitor* monitor = nullptr, GainEvaluator* evaluator = nullptr);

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
  /// The next n evaluations were reported to the monitor by an earlier run (a
  /// racing multistart replays them): record them without reporting again
  /// (each is charged 1: no gradient method replays).
  void replaying(long n) { unreported_ = n; }
  long evaluations() const { return evaluations_; }
  const TuningProblem& problem() const { return problem_; }
  const SearchSpace& space() const { return space_; }
  const EvalContext& context() const { return ctx_; }
  TuneSummary summary(const std::string& method) const;
  double elapsed() const;
  /// A callback asked to stop: the method should return what it has. Not while
  /// replaying: replayed evaluations cost nothing, so a replay runs to its end
  /// and the run keeps what an earlier run already evaluated.
  bool stopped() const { return unreported_ == 0 && monitor_ && monitor_->stopped(); }

 private:
  const TuningProblem& problem_;
  const SearchSpace& space_;
  EvalContext ctx_;
  std::chrono::steady_clock::time_point t0_;
  long evaluations_ = 0;
  std::vector<double> best_x_;
  double best_merit_ = INFINITY, best_cost_ = INFINITY, best_violation_ = 0;
  long best_at_ = 0;
  double best_wall_ = 0;
  std::vector<HistoryPoint> history_;
  std::vector<double> cache_x_;
  Evaluation<double> cache_;
  // The best point's evaluation when it came with every metric (not from a
  // journal record): summary() reports it instead of evaluating again.
  std::optional<Evaluation<double>> best_evaluation_;
  bool record_point(const double* x, double cost, double violation_sq, double max_violation, long charge);
  SearchMonitor* monitor_;
  GainEvaluator* evaluator_;
  long unreported_ = 0;
};

/// Runs one method from space.start. Never throws for a valid problem, space and
/// options (options.IsValid(); a budget below minimum_budget() is the caller's
/// to refuse); throws std::invalid_argument for invalid options.
TuneSummary tune(const TuningProblem& problem, const SearchSpace& space, const TunerOptions& options);

/// Summary of evaluating fixed gains (the "paper" entry of a comparison).
TuneSummary evaluate_fixed(const TuningProblem& problem, const Gains& gains, const std::string& label);

}  // namespace ddtune
