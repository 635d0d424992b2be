// Tuning problems: weighted scenarios, weighted cost terms over the metrics of
// docs/MODEL.md section 9, inequality constraints, and tracking residuals for least
// squares.
//
// The cost of gains k is
// @f[ J(k) = \sum_s w_s \sum_t w_{s,t}\, m_{s,t}(k) / c_{s,t} @f]
// over scenarios s and terms t (metric m, weight w, scale c). A metric that is
// null for a scenario (e.g. overshoot on a moving target) contributes 0; a
// time metric that is null (never arrived, never settled) counts as the
// scenario's duration. A diverged scenario costs the divergence penalty P
// times (2 - f), f the fraction of steps completed: finite, always above any
// cost of a run that completes with cost below P, and larger the earlier it
// diverges, so derivative-free searches are pushed back towards stable gains.
//
// Smoothness: RMS errors, effort, energy and the penalty residuals are
// differentiable almost everywhere; peaks and max_error are Lipschitz but
// kinked; arrival/settling times and saturation_fraction are piecewise constant
// (zero gradient), and the V_max limiter, the heading gate and the clamp switch
// make every metric non-smooth where they switch. Gradient-based methods see
// the gradient of the smooth pieces only (tuner/README in docs/TUNING.md).
#pragma once

#include <omp.h>

#include <algorithm>
#include <cmath>
#include <optional>
#include <string>
#include <type_traits>
#include <utility>
#include <vector>

#include "core/base/detmath.h"
#include "core/base/scalar.h"
#include "core/batch_rollout.h"
#include "core/metrics.h"
#include "core/rollout.h"
#include "core/scenario.h"
#include "cost/metric_table.h"

namespace ddtune {

/// The JSON name of a metric, and back (kInvalid for an unknown name).
const char* metric_name(MetricId id);
MetricId metric_from_name(const std::string& name);
/// All valid metric names, for error messages and docs.
std::vector<std::string> metric_names();

/// One weighted term of a scenario's cost.
struct CostTerm {
  MetricId metric = MetricId::kInvalid;
  double weight = 1;  ///< w
  double scale = 1;   ///< c: the metric is divided by it (its "acceptable" size)
};

/// An inequality constraint metric <= max, on one scenario or all (-1).
struct Constraint {
  MetricId metric = MetricId::kInvalid;
  double max = 0;
  int scenario = -1;
};

struct CostScenario {
  std::string name;
  Scenario scenario;
  double weight = 1;
  std::vector<CostTerm> terms;
};

/// How the samples of a robust problem combine (tune --robust): the mean cost,
/// CVaR_alpha (the mean of the worst ceil((1 - alpha) N) of N samples), or the
/// worst sample. CVaR and worst are Lipschitz, not smooth, in the gains.
struct RobustObjective {
  enum Kind { kMean, kCvar, kWorst } kind = kMean;
  double alpha = 0.9;
};
/// "mean", "CVaR(0.9)", "worst case"
std::string describe(const RobustObjective& r);

struct TuningProblem {
  std::vector<CostScenario> scenarios;
  std::vector<Constraint> constraints;
  double divergence_penalty = 100;  ///< P
  double residual_period = 0.1;     ///< spacing of tracking residual samples [s]
  /// A robust problem: scenario s is a run of robot sample sample_of[s] (0 ..
  /// samples - 1), weights already divided by `samples`; empty for one robot.
  /// The cost is the sum of the weighted scenario costs for kMean, and samples
  /// times the CVaR or the maximum of the per-sample sums otherwise.
  std::vector<int> sample_of;
  int samples = 1;
  RobustObjective robust;
};

/// The value of a metric as used in costs: null times (never arrived, never
/// settled) become the duration, times 1 + log10(final_error / radius) when an
/// arrival radius is given (final_error >= radius whenever such a time is
/// null), so that a search far from settling still sees which way is better
/// rather than a plateau; other nulls are absent.
template <typename T>
std::optional<T> metric_value(const MetricsT<T>& m, MetricId id, double duration, double radius = 0) {
  auto time = [&](const auto& t) -> std::optional<T> {
    if constexpr (std::is_same_v<std::decay_t<decltype(t)>, std::optional<double>>) {
      if (t) return T(*t);
      if (radius > 0 && m.final_error && value_of(*m.final_error) > radius) {
        return T(duration) * (T(1.0) + det::log10(*m.final_error / radius));
      }
      return T(duration);
    } else {
      return metric_as<T>(t);  // not reached: the table's times are optional<double>
    }
  };
  std::optional<T> out;
  for_each_metric([&](const auto& row) {
    if (row.id == id) out = row.is_time ? time(row.get(m)) : metric_as<T>(row.get(m));
  });
  return out;
}

/// Everything one evaluation of a problem yields.
template <typename T>
struct Evaluation {
  T cost{0};
  std::vector<T> scenario_cost;
  std::vector<MetricsT<T>> metrics;
  std::vector<RolloutStatus> status;
  /// g_i = metric / max - 1 <= 0 when satisfied (+1 when the scenario diverged).
  std::vector<T> constraints;
  bool diverged = false;
};

namespace detail {
template <typename T>
T scenario_cost(const CostScenario& cs, const MetricsT<T>& m, const RolloutStatus& st, double penalty) {
  const long n = cs.scenario.sim.steps();
  if (st.diverged) return T(penalty * (2.0 - static_cast<double>(st.steps_done) / static_cast<double>(n)));
  T c(0.0);
  for (const CostTerm& t : cs.terms)
    if (auto v = metric_value(m, t.metric, cs.scenario.sim.duration, cs.scenario.sim.arrival_radius))
      c += (t.weight / t.scale) * *v;
  return c;
}

/// CVaR or worst of the per-sample costs (see TuningProblem::sample_of).
template <typename T>
T robust_cost(const TuningProblem& p, const std::vector<T>& scenario_cost) {
  std::vector<T> sample(static_cast<std::size_t>(p.samples), T(0.0));
  for (std::size_t s = 0; s < scenario_cost.size(); ++s)
    sample[static_cast<std::size_t>(p.sample_of[s])] += p.scenarios[s].weight * scenario_cost[s];
  // Largest first; ties by index, so the order (and the Jet picked) is deterministic.
  std::vector<std::size_t> order(sample.size());
  for (std::size_t k = 0; k < order.size(); ++k) order[k] = k;
  std::stable_sort(order.begin(), order.end(),
                   [&](std::size_t a, std::size_t b) { return value_of(sample[a]) > value_of(sample[b]); });
  const double n = static_cast<double>(p.samples);
  std::size_t tail = 1;
  if (p.robust.kind == RobustObjective::kCvar)
    tail = std::max<std::size_t>(1, static_cast<std::size_t>(std::ceil((1.0 - p.robust.alpha) * n - 1e-9)));
  T sum(0.0);
  for (std::size_t k = 0; k < tail; ++k) sum += sample[order[k]];
  return sum * (n / static_cast<double>(tail));
}
}  // namespace detail

/// The evaluation of gains from the runs of every scenario: metrics[s] and
/// status[s] of scenario s. evaluate() and evaluate_many() both end here.
template <typename T>
Evaluation<T> evaluation_from(const TuningProblem& p, std::vector<MetricsT<T>> metrics,
                              std::vector<RolloutStatus> status) {
  Evaluation<T> e;
  e.metrics = std::move(metrics);
  e.status = std::move(status);
  for (std::size_t s = 0; s < p.scenarios.size(); ++s) {
    const CostScenario& cs = p.scenarios[s];
    e.scenario_cost.push_back(detail::scenario_cost(cs, e.metrics[s], e.status[s], p.divergence_penalty));
    e.cost += cs.weight * e.scenario_cost.back();
    e.diverged = e.diverged || e.status[s].diverged;
  }
  if (!p.sample_of.empty() && p.robust.kind != RobustObjective::kMean) e.cost = detail::robust_cost(p, e.scenario_cost);
  for (const Constraint& c : p.constraints) {
    for (std::size_t s = 0; s < p.scenarios.size(); ++s) {
      if (c.scenario >= 0 && static_cast<std::size_t>(c.scenario) != s) continue;
      if (e.status[s].diverged) {
        e.constraints.push_back(T(1.0));
        continue;
      }
      const SimOptions& sim = p.scenarios[s].scenario.sim;
      const auto v = c.metric == MetricId::kScenarioCost
                         ? std::optional<T>(e.scenario_cost[s])
                         : metric_value(e.metrics[s], c.metric, sim.duration, sim.arrival_radius);
      e.constraints.push_back(v ? T(*v / c.max - 1.0) : T(-1.0));
    }
  }
  return e;
}

/// Simulates every scenario with gains g. Never throws for any finite gains.
/// For double gains the non-template overload below is chosen, which gives the
/// same bits faster.
/// The scenarios run on OpenMP threads unless the caller is parallel already
/// (each writes its own entry: the same bits for any thread count).
template <typename T>
Evaluation<T> evaluate(const TuningProblem& p, const GainsT<T>& g) {
  const long n = static_cast<long>(p.scenarios.size());
  std::vector<MetricsT<T>> metrics(p.scenarios.size());
  std::vector<RolloutStatus> status(p.scenarios.size());
#pragma omp parallel for schedule(dynamic, 1) if (n > 1 && !omp_in_parallel())
  for (long s = 0; s < n; ++s) {
    const auto k = static_cast<std::size_t>(s);
    metrics[k] = simulate_metrics(p.scenarios[k].scenario, g, &status[k]);  // one instantiation of the rollout per T
  }
  return evaluation_from(p, std::move(metrics), std::move(status));
}

/// evaluate<double>(p, g), with the scenarios that can share a batch (the robot
/// samples of a robust problem) run as lanes of batched rollouts
/// (core/batch_rollout.h) and the batches on OpenMP threads unless the caller
/// is parallel already, or on `runner` (core/batch_rollout.h; an evaluation
/// context's MPI backend, tuner/eval/context.h) if one is given: the same
/// bits. Many gain sets at once go through evaluate_many (tuner/eval/batch.h).
Evaluation<double> evaluate(const TuningProblem& p, const Gains& g, ChunkRunner* runner = nullptr);

/// Number of constraint values evaluate() produces.
std::size_t constraint_count(const TuningProblem& p);

/// Number of residuals residuals() produces.
std::size_t residual_count(const TuningProblem& p);

/// Least-squares residuals: for each scenario, e_x and e_y sampled every
/// residual_period from metrics.from on, scaled by sqrt(w_s dt_r / (T - t0)) so
/// that their sum of squares approximates sum_s w_s rms_error_s^2; then one
/// penalty residual sqrt(w_s w_t m / c) per other (non-rms_error) term. A
/// diverged scenario's samples after divergence hold the last error values and
/// its penalty residuals the divergence penalty. out.size() == residual_count(p).
/// If `cost` is given, the problem's cost J at g is stored there (same rollouts).
/// The scenarios run on OpenMP threads as in evaluate(); the same bits.
template <typename T>
void residuals(const TuningProblem& p, const GainsT<T>& g, std::vector<T>& out, double* cost = nullptr);

}  // namespace ddtune

#include "cost/residuals_impl.h"

namespace ddtune {

// Instantiated once, in cost/problem.cc (build time); the Jet instantiations
// are in tuner/eval/jet.cc.
extern template Evaluation<double> evaluate<double>(const TuningProblem&, const GainsT<double>&);
extern template void residuals<double>(const TuningProblem&, const GainsT<double>&, std::vector<double>&, double*);

}  // namespace ddtune
