// Multi-objective tuning (docs/PARETO.md): the non-dominated set of gains for
// several objectives at once, searched with pagmo2's NSGA-II or NSPSO, every
// population evaluated through batch_map (tuner/eval/batch.h), so that the result is
// the same bits for a seed whatever the thread count.
//
// Objective i of gains k aggregates one metric over the scenarios s:
// @f[ f_i(k) = \sum_s w_s m_{s,i}(k) / \sum_s w_s @f]   (aggregate "mean")
// @f[ f_i(k) = \max_s m_{s,i}(k) @f]                    (aggregate "max")
// with the metric values of cost/problem.h (metric_value: null times count as
// the duration; a metric null for a scenario is left out of that scenario's
// term). A run that diverges gives every objective kDivergedObjective (2 - f),
// f the fraction of steps completed: worse than any finite value a run can
// reach. With `constraints`, every objective gets the tuner's penalty
// kPenaltyWeight sum_j max(0, g_j)^2 of the problem's constraints (the
// requirements, at the margin) added.
//
// The front is an archive: after the initial population and after every
// generation, the population joins the archive and only the non-dominated
// points (minimisation in every objective; equal objective vectors kept once)
// stay. Its hypervolume with respect to a fixed reference point therefore never
// decreases. The reference point is given, or taken from the initial
// population: per objective the largest value of a run that did not diverge
// plus 10 % of that objective's range (1 if the range and value are 0).
//
// Knee: with each objective normalised over the front to [0, 1] (ideal 0,
// nadir 1), the point with the smallest sum of normalised objectives, which is
// the point farthest from the hyperplane through the front's extreme points
// (Das 1999; in two objectives the line through the two ends). Weighted: the
// point with the smallest sum w_i of normalised objectives for the user's
// weights. Ties go to the lower index of the front (sorted by f_1, f_2, ...).
#pragma once

#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "cost/problem.h"
#include "tuner/eval/context.h"
#include "tuner/eval/search_space.h"

namespace ddtune {

struct ParetoObjective {
  std::string name;  ///< column name in the outputs ("tracking", ...)
  MetricId metric = MetricId::kInvalid;
  enum Aggregate { kMean, kMax } aggregate = kMean;
};

/// The default objectives: tracking (mean rms_error), effort (mean
/// control_effort), saturation (mean saturation_fraction).
std::vector<ParetoObjective> default_pareto_objectives();

struct ParetoOptions {
  std::vector<ParetoObjective> objectives = default_pareto_objectives();
  std::string algorithm = "nsga2";  ///< "nsga2" or "nspso" (pagmo2)
  long population = 32;             ///< nsga2: a multiple of 4, at least 8
  long generations = 30;
  std::uint64_t seed = 1;
  bool constraints = false;     ///< penalise the problem's constraints (see the file comment)
  std::vector<double> weights;  ///< per objective, for the weighted point; empty: all 1
  std::vector<double> reference;  ///< hypervolume reference point; empty: automatic
  EvalContext context;            ///< where the populations are evaluated (tuner/eval/context.h)
};

/// The algorithms pareto_search accepts.
const std::vector<std::string>& pareto_algorithms();

inline constexpr double kDivergedObjective = 1e9;

struct ParetoPoint {
  std::vector<double> x;  ///< search coordinates
  std::vector<double> f;  ///< objectives
};

struct ParetoGeneration {
  long generation;   ///< 0: the initial population
  long evaluations;  ///< evaluations so far
  double hypervolume;
  std::size_t front_size;
};

struct ParetoResult {
  std::vector<ParetoPoint> front;  ///< non-dominated, sorted by f_1, f_2, ...
  std::vector<ParetoGeneration> history;
  std::vector<double> reference;
  std::size_t knee = 0, weighted = 0;  ///< indices into front
  long evaluations = 0;
};

/// True if a is no worse than b in every objective and better in one.
bool dominates(const std::vector<double>& a, const std::vector<double>& b);
/// Indices of the non-dominated vectors of f (an equal vector kept once, the first).
std::vector<std::size_t> non_dominated(const std::vector<std::vector<double>>& f);
/// Hypervolume dominated by the points (minimisation) up to `ref`; points not
/// strictly below ref in every objective add nothing.
double hypervolume(const std::vector<std::vector<double>>& points, const std::vector<double>& ref);
/// Knee and weighted point of a front (see the file comment).
std::size_t knee_point(const std::vector<std::vector<double>>& front);
std::size_t weighted_point(const std::vector<std::vector<double>>& front, const std::vector<double>& weights);

/// Objectives of one evaluation (see the file comment).
std::vector<double> pareto_objectives(const TuningProblem& p, const ParetoOptions& o, const Evaluation<double>& e);

/// Objectives at search coordinates x; must be safe to call concurrently.
using PointObjectives = std::function<std::vector<double>(const std::vector<double>& x)>;

/// Objectives of many points at once (one population); for the tuning problem
/// this is evaluate_many, which batches the rollouts into SIMD lanes.
using BatchObjectives = std::function<std::vector<std::vector<double>>(const std::vector<std::vector<double>>& xs)>;

/// The generic search over the box [lower, upper] with `nobj` objectives; each
/// population is evaluated with `fb` if given, else with f through batch_map.
/// Throws std::invalid_argument for options pagmo refuses (checked first: a
/// population that is not a multiple of 4, fewer than two objectives).
ParetoResult pareto_search(const PointObjectives& f, const std::vector<double>& lower,
                           const std::vector<double>& upper, std::size_t nobj, const ParetoOptions& o,
                           const BatchObjectives& fb = {});

/// The tuning problem's search: gains from `space`, objectives from `o`.
ParetoResult pareto_search(const TuningProblem& p, const SearchSpace& space, const ParetoOptions& o);

}  // namespace ddtune
