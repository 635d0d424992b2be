#include "cost/problem.h"

#include <array>
#include <cstdio>
#include <utility>

namespace ddtune {
const char* metric_name(MetricId id) {
  if (id == MetricId::kScenarioCost) return "scenario_cost";
  const char* name = "invalid";
  for_each_metric([&](const auto& row) {
    if (row.id == id) name = row.name;
  });
  return name;
}

MetricId metric_from_name(const std::string& name) {
  MetricId id = MetricId::kInvalid;
  for_each_metric([&](const auto& row) {
    if (name == row.name) id = row.id;
  });
  return id;
}

std::vector<std::string> metric_names() {
  std::vector<std::string> out;
  for_each_metric([&](const auto& row) { out.emplace_back(row.name); });
  return out;
}

std::string describe(const RobustObjective& r) {
  switch (r.kind) {
    case RobustObjective::kCvar: {
      char buf[48];
      std::snprintf(buf, sizeof buf, "CVaR(%g)", r.alpha);
      return buf;
    }
    case RobustObjective::kWorst: return "worst case";
    default: return "mean";
  }
}

Evaluation<double> evaluate(const TuningProblem& p, const Gains& g, ChunkRunner* runner) {
  std::vector<RolloutJob> jobs;
  for (const CostScenario& cs : p.scenarios) jobs.push_back({&cs.scenario, g});
  std::vector<Metrics> metrics(jobs.size());
  std::vector<RolloutStatus> status(jobs.size());
  // On threads or ranks where the caller is not parallel already (run_chunks).
  run_chunks(jobs, plan_batches(jobs), metrics.data(), status.data(), runner);
  return evaluation_from(p, std::move(metrics), std::move(status));
}

std::size_t constraint_count(const TuningProblem& p) {
  std::size_t n = 0;
  for (const Constraint& c : p.constraints) n += c.scenario >= 0 ? 1 : p.scenarios.size();
  return n;
}

std::size_t residual_count(const TuningProblem& p) {
  std::size_t n = 0;
  for (const CostScenario& cs : p.scenarios)
    n += 2 * static_cast<std::size_t>(detail::residual_samples(p, cs.scenario)) + detail::penalty_terms(cs);
  return n;
}

template Evaluation<double> evaluate<double>(const TuningProblem&, const GainsT<double>&);
template void residuals<double>(const TuningProblem&, const GainsT<double>&, std::vector<double>&, double*);

}  // namespace ddtune
