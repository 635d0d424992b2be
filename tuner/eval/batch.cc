#include "tuner/eval/batch.h"

#include <algorithm>
#include <utility>

#include "core/batch_rollout.h"
#include "tuner/eval/journal.h"

namespace ddtune {

namespace {
/// Gain sets per journaled block (journaled_evaluate_many).
constexpr std::size_t kJournalBlock = 512;
}  // namespace

std::vector<Evaluation<double>> evaluate_many(const EvalContext& ctx, const std::vector<const TuningProblem*>& problems,
                                              const std::vector<Gains>& gains) {
  std::vector<RolloutJob> jobs;
  std::vector<std::size_t> first(gains.size() + 1, 0);  // jobs of pair i: [first[i], first[i + 1])
  for (std::size_t i = 0; i < gains.size(); ++i) {
    for (const CostScenario& cs : problems[i]->scenarios) jobs.push_back({&cs.scenario, gains[i]});
    first[i + 1] = jobs.size();
  }
  std::vector<Metrics> metrics(jobs.size());
  std::vector<RolloutStatus> status(jobs.size());
  run_chunks(jobs, plan_batches(jobs), metrics.data(), status.data(), ctx.chunks);
  std::vector<Evaluation<double>> out;
  out.reserve(gains.size());
  for (std::size_t i = 0; i < gains.size(); ++i) {
    const auto a = static_cast<long>(first[i]), b = static_cast<long>(first[i + 1]);
    out.push_back(evaluation_from(*problems[i], std::vector<Metrics>(metrics.begin() + a, metrics.begin() + b),
                                  std::vector<RolloutStatus>(status.begin() + a, status.begin() + b)));
  }
  return out;
}

std::vector<Metrics> simulate_many(const EvalContext& ctx, const Scenario& sc, const std::vector<Gains>& gains) {
  std::vector<RolloutJob> jobs;
  for (const Gains& g : gains) jobs.push_back({&sc, g});
  std::vector<Metrics> metrics(jobs.size());
  std::vector<RolloutStatus> status(jobs.size());
  run_chunks(jobs, plan_batches(jobs), metrics.data(), status.data(), ctx.chunks);
  return metrics;
}

std::vector<Evaluation<double>> evaluate_many(const EvalContext& ctx, const TuningProblem& p,
                                              const std::vector<Gains>& gains) {
  return evaluate_many(ctx, std::vector<const TuningProblem*>(gains.size(), &p), gains);
}

std::vector<Evaluation<double>> journaled_evaluate_many(const EvalContext& ctx, const TuningProblem& p,
                                                        std::uint64_t fingerprint, const std::vector<Gains>& gains) {
  if (!ctx.journal) return evaluate_many(ctx, p, gains);
  std::vector<Evaluation<double>> out(gains.size());
  std::vector<Gains> todo;
  std::vector<std::size_t> where;
  for (std::size_t i = 0; i < gains.size(); ++i) {
    if (auto hit = journal_lookup_evaluation(ctx, p, fingerprint, gains[i])) {
      out[i] = std::move(*hit);
    } else {
      todo.push_back(gains[i]);
      where.push_back(i);
    }
  }
  // In blocks, each recorded as soon as it is done, so that a run killed in a
  // long batch (a Sobol stage, say) resumes from its last completed block. A
  // gain set's evaluation does not depend on its neighbours: the same bits.
  for (std::size_t a = 0; a < todo.size(); a += kJournalBlock) {
    const std::size_t b = std::min(todo.size(), a + kJournalBlock);
    std::vector<Evaluation<double>> fresh =
        evaluate_many(ctx, p, std::vector<Gains>(todo.begin() + static_cast<long>(a), todo.begin() + static_cast<long>(b)));
    for (std::size_t k = a; k < b; ++k) {
      journal_insert_evaluation(ctx.journal, fingerprint, todo[k], fresh[k - a]);
      out[where[k]] = std::move(fresh[k - a]);
    }
  }
  return out;
}

}  // namespace ddtune
