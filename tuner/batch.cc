#include "tuner/batch.h"

#include <utility>

#include "core/batch_rollout.h"
#include "tuner/journal.h"

namespace ddtune {

std::vector<Evaluation<double>> evaluate_many(const std::vector<const TuningProblem*>& problems,
                                              const std::vector<Gains>& gains) {
  std::vector<RolloutJob> jobs;
  std::vector<std::size_t> first(gains.size() + 1, 0);  // jobs of pair i: [first[i], first[i + 1])
  for (std::size_t i = 0; i < gains.size(); ++i) {
    for (const CostScenario& cs : problems[i]->scenarios) jobs.push_back({&cs.scenario, gains[i]});
    first[i + 1] = jobs.size();
  }
  const auto chunks = plan_batches(jobs);
  std::vector<Metrics> metrics(jobs.size());
  std::vector<RolloutStatus> status(jobs.size());
  // Chunks write disjoint entries, so they run in any order on any thread.
  batch_map(chunks.size(), [&](std::size_t c) {
    run_chunk(jobs, chunks[c], metrics.data(), status.data());
    return 0;
  });
  std::vector<Evaluation<double>> out;
  out.reserve(gains.size());
  for (std::size_t i = 0; i < gains.size(); ++i) {
    const auto a = static_cast<long>(first[i]), b = static_cast<long>(first[i + 1]);
    out.push_back(evaluation_from(*problems[i], std::vector<Metrics>(metrics.begin() + a, metrics.begin() + b),
                                  std::vector<RolloutStatus>(status.begin() + a, status.begin() + b)));
  }
  return out;
}

std::vector<Metrics> simulate_many(const Scenario& sc, const std::vector<Gains>& gains) {
  std::vector<RolloutJob> jobs;
  for (const Gains& g : gains) jobs.push_back({&sc, g});
  const auto chunks = plan_batches(jobs);
  std::vector<Metrics> metrics(jobs.size());
  std::vector<RolloutStatus> status(jobs.size());
  batch_map(chunks.size(), [&](std::size_t c) {
    run_chunk(jobs, chunks[c], metrics.data(), status.data());
    return 0;
  });
  return metrics;
}

std::vector<Evaluation<double>> evaluate_many(const TuningProblem& p, const std::vector<Gains>& gains) {
  return evaluate_many(std::vector<const TuningProblem*>(gains.size(), &p), gains);
}

std::vector<Evaluation<double>> journaled_evaluate_many(const TuningProblem& p, std::uint64_t fingerprint,
                                                        const std::vector<Gains>& gains) {
  if (!current_journal()) return evaluate_many(p, gains);
  std::vector<Evaluation<double>> out(gains.size());
  std::vector<Gains> todo;
  std::vector<std::size_t> where;
  for (std::size_t i = 0; i < gains.size(); ++i) {
    if (auto hit = journal_lookup_evaluation(p, fingerprint, gains[i])) {
      out[i] = std::move(*hit);
    } else {
      todo.push_back(gains[i]);
      where.push_back(i);
    }
  }
  std::vector<Evaluation<double>> fresh = evaluate_many(p, todo);
  for (std::size_t k = 0; k < todo.size(); ++k) {
    journal_insert_evaluation(fingerprint, todo[k], fresh[k]);
    out[where[k]] = std::move(fresh[k]);
  }
  return out;
}

}  // namespace ddtune
